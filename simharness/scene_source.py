"""`SceneSource`: the apartment a run works on, generated from a spec or read from a scene folder.

One config piece for every command that runs the loop (`run`, `sweep`, `benchmark` and the studies
that start runs), so each takes the same apartment options under the same names
(`simharness.cli.common.add_scene_options`). A run's generate stage is keyed on what this hands it:
the spec (with the run's seed), or the sha256 of the scene folder's files, never its path.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path

from scenes.spec import PRESETS, ApartmentSpec
from simharness.errors import UsageError

#: The files of a scene folder (what `generate` writes; a dataset folder holds a copy of them).
SCENE_FILES = ("scene.json", "scene.glb")


def _default_spec() -> ApartmentSpec:
    return ApartmentSpec()


@dataclass(frozen=True)
class SceneSource:
    """Where the apartment comes from.

    Attributes
    ----------
    spec : ApartmentSpec
        The apartment to generate, every field `generate` takes (unset fields are drawn from the
        seed); its seed is always the run's.
    folder : str or None
        A scene folder made before (scene.json and scene.glb, as `generate` writes them, or a dataset
        folder, which holds a copy), used instead of generating `spec`.
    """

    spec: ApartmentSpec = field(default_factory=_default_spec)
    folder: str | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.spec, ApartmentSpec):
            raise UsageError(f"scene spec = {self.spec!r}: must be an ApartmentSpec")
        if self.folder is not None and (not isinstance(self.folder, str) or not self.folder):
            raise UsageError(f"scene folder = {self.folder!r}: must be the path of a scene folder")

    def seeded(self, seed: int) -> SceneSource:
        """This source with the spec's seed replaced by `seed`."""
        return self if self.spec.seed == seed else dataclasses.replace(self, spec=self.spec.with_seed(seed))

    def files(self) -> tuple[Path, Path]:
        """(scene.json, scene.glb) of `folder`; `UsageError` naming what is missing."""
        base = Path(self.folder)
        base = base.parent if base.name == "scene.json" else base
        paths = tuple(base / name for name in SCENE_FILES)
        for p in paths:
            if not p.is_file():
                raise UsageError(f"--scene {self.folder}: no {p.name} in {base} (give a folder written by "
                                 f"`simharness generate`, or a dataset folder)")
        return paths

    def folder_seed(self) -> int:
        """The seed scene.json of `folder` records (the seed it was generated from)."""
        path = self.files()[0]
        try:
            seed = json.loads(path.read_text()).get("seed")
        except (OSError, ValueError, AttributeError) as e:
            raise UsageError(f"--scene {self.folder}: {path} is not a scene.json ({e})") from None
        if isinstance(seed, bool) or not isinstance(seed, int):
            raise UsageError(f"--scene {self.folder}: {path} records no seed")
        return seed

    def stage_input(self) -> dict:
        """What the generate stage is handed, as plain data: the spec, or the scene files' sha256."""
        if self.folder is None:
            return {"spec": dataclasses.asdict(self.spec)}
        return {"scene_sha256": {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in self.files()}}

    def preset(self) -> str | None:
        """The name of the preset `spec` is (its seed aside), None for another spec or a folder."""
        if self.folder is not None:
            return None
        return next((name for name, spec in PRESETS.items() if spec.with_seed(self.spec.seed) == self.spec), None)

    def describe(self) -> str:
        """A few words for reports: the preset the spec is, its fields that differ from the default, or the folder."""
        if self.folder is not None:
            return f"scene {self.folder}"
        if self.preset() is not None:
            return f"preset {self.preset()}"
        default = ApartmentSpec(seed=self.spec.seed)
        changed = [f"{f.name} {getattr(self.spec, f.name)}" for f in dataclasses.fields(ApartmentSpec)
                   if getattr(self.spec, f.name) != getattr(default, f.name)]
        return "spec " + (", ".join(changed) if changed else "drawn from the seed")
