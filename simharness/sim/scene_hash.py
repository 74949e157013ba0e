"""The identity of a scene: the sha256 that render.json records and `score --dataset` checks.

It hashes the scene's scene.json content in a canonical form (keys sorted, structure entries
sorted by node), not the file's bytes: a scene read back from its files lists its structure
meshes in scene.glb's order, and must still be the scene that was generated and rendered.
"""

from __future__ import annotations

import hashlib
import json

from scenes.io import dumps
from scenes.model import Scene


def scene_sha256(scene: Scene) -> str:
    """Hex sha256 of `scene`'s canonical scene.json content."""
    doc = json.loads(dumps(scene))
    doc["structure"] = sorted(doc.get("structure", []), key=lambda s: s["node"])
    return hashlib.sha256(json.dumps(doc, sort_keys=True, separators=(",", ":")).encode()).hexdigest()
