"""scenes: procedural apartments with exact ground truth.

Apartment specs, floorplans, the object catalog and its procedural meshes, placement, verification,
and scene IO (scene.json, scene.glb, a top-down map). Imports nothing else of this project.
"""

from scenes.errors import ScenesError, SpecError
from scenes.apartment import generate
from scenes.io import read_scene, write_scene
from scenes.model import Scene
from scenes.spec import PRESETS, ApartmentSpec, preset

__all__ = ["ApartmentSpec", "PRESETS", "Scene", "ScenesError", "SpecError", "generate", "preset", "read_scene",
           "write_scene"]
