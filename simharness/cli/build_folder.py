"""The output folder of `build`: fresh, resumed or refused, under a lock, and the build's LLM gate.

A build writes into OUT: graph.json, mesh.ply, objects/, timing.json, trajectory.txt, cache/ (the
LLM's answers) and build.json, the settings it was started with (written first, so an interrupted
build is known by it too). OUT is fresh (absent or empty), resumed with ``--resume`` (it holds
build.json of the same settings: everything is built again but the LLM answers, which come from
cache/), or refused with a message; ``--force`` clears it whole first. So a graph.json never lies
beside the object files or answers of another build. `simharness.outdir.locked` keeps a second
process out while a build writes.
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import asdict
from pathlib import Path
from typing import Any

from scenes.io import atomic_write
from simharness.errors import UsageError
from simharness.outdir import clear, locked, prepare

#: The record of the settings a build folder was built with.
RECORD_NAME = "build.json"
SCHEMA = "simharness.build/1"
#: What a resumed build keeps: the LLM's answers (the record is rewritten).
KEPT = ("cache",)


def build_settings(dataset: str, config: Any, llm: str | None, llm_options: Any, classes) -> dict:
    """Everything a build's outputs depend on, as build.json holds it: the dataset (its resolved
    path), the pipeline's config, the LLM backend and its options, and the class names given."""
    doc = {"dataset": str(Path(dataset).resolve()), "build": asdict(config), "llm": llm,
           "llm_options": asdict(llm_options) if llm else None, "classes": list(classes) if classes else None}
    return json.loads(json.dumps(doc, default=str))


def _recorded(folder: Path) -> dict | None:
    try:
        doc = json.loads((folder / RECORD_NAME).read_text())
    except (OSError, ValueError):
        return None
    return doc.get("settings") if isinstance(doc, dict) and doc.get("schema") == SCHEMA else None


@contextmanager
def build_folder(out: str, settings: dict, *, resume: bool, force: bool) -> Iterator[Path]:
    """Hold OUT's lock, and make it a folder this build may write into (see the module docstring)."""
    with locked(out) as folder:
        recorded = _recorded(folder)
        if recorded is not None and not resume and not force:
            raise UsageError(f"--out {folder}: holds an earlier build ({RECORD_NAME}); give --resume to build it "
                             f"again with its LLM answers (same settings only) or --force to clear it")
        state = prepare(folder, records=RECORD_NAME, same=None if recorded is None else recorded == settings,
                        force=force, resume_hint="its build.json says which")
        if state == "same":
            clear(folder, keep=KEPT)
        atomic_write(folder / RECORD_NAME, (json.dumps({"schema": SCHEMA, "settings": settings}, indent=1)
                                            + "\n").encode())
        yield folder

