"""Ground-truth exports for other tools' evaluators: one `GroundTruthFormat` per file, by name."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol, runtime_checkable

from scenes.io import atomic_write
from scenes.model import Scene
from simharness.errors import unknown_name_error
from simharness.interop.gt_hovsg import write_hovsg
from simharness.interop.gt_hydra_rooms import hydra_rooms_yaml


@runtime_checkable
class GroundTruthFormat(Protocol):
    """A ground-truth file another tool's evaluator reads."""

    name: str
    description: str

    def write(self, scene: Scene, path: Path) -> tuple[Path, ...]:
        """Write the file at `path` (and what lies beside it); returns every path written."""
        ...


@dataclass(frozen=True)
class HydraRooms:
    name: str = "hydra-rooms"
    description: str = "Hydra's room evaluation YAML (room index -> boxes)"

    def write(self, scene: Scene, path: Path) -> tuple[Path, ...]:
        atomic_write(path, hydra_rooms_yaml(scene))
        return (path,)


@dataclass(frozen=True)
class HovsgSceneInfo:
    name: str = "hovsg"
    description: str = "HOV-SG's scene_info.json (levels, regions, objects) with objects/<id>.ply beside it"

    def write(self, scene: Scene, path: Path) -> tuple[Path, ...]:
        return (path, write_hovsg(scene, path))


#: Format name -> its writer.
GT_FORMATS: dict[str, GroundTruthFormat] = {f.name: f for f in (HydraRooms(), HovsgSceneInfo())}


def export_gt(scene: Scene, name: str, path: str | os.PathLike) -> tuple[Path, ...]:
    """Write `scene`'s ground truth in format `name` at `path`."""
    if name not in GT_FORMATS:
        raise unknown_name_error("ground-truth format", name, GT_FORMATS)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    return GT_FORMATS[name].write(scene, path)
