"""`benchmark`: a suite of apartments with their rendered datasets and ground truth, one folder per seed.

Each item ``seed-NNNN/`` holds ``scene/`` (scene.json, scene.glb: what `generate` writes, the ground
truth), ``dataset/`` (what `render` writes) and ``SHA256SUMS``. An item is built by one worker, in
a hidden folder beside its place that is renamed into it when whole, so a folder under its own name
is always complete. The suite folder holds ``suite.json`` (the settings every item shares, and the
seeds of the items it holds: ``benchmark --config suite.json`` builds the same suite again),
``manifest.jsonl`` (`simharness.suites.manifest`) and ``timings.json``.

A suite resumes (``--resume``): an item that the manifest records as done, and whose files still
hash to what it records, is skipped; a failed, missing, partial or altered one is built again.
Items take every random number from their seed, so a suite's items and manifest are the same bytes
on any executor and with any number of workers.
"""

from __future__ import annotations

import json
import os
import shutil
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

from scenes.io import atomic_write
from scenes.spec import ApartmentSpec
from sensors.camera import Intrinsics
from sensors.threads import DEFAULT_THREADS
from simharness.errors import UsageError, check_range
from simharness.outdir import locked, prepare, publish_folder
from simharness.sim.render_dataset import RenderConfig
from simharness.suites.executors import Executor
from simharness.suites.manifest import (ItemRecord, TreeDigest, item_name, read_manifest, read_timings, seal, verify,
                                        write_manifest, write_timings)

#: Tries more for a failing item, at most: each is a whole run.
MAX_RETRIES = 100

SUITE_NAME = "suite.json"
SCHEMA = "simharness.benchmark/1"


def _json(value: Any) -> Any:
    """A dataclass as JSON holds it (tuples as lists), to compare with one read back."""
    return json.loads(json.dumps(asdict(value)))


@dataclass(frozen=True)
class SuiteConfig:
    """What a suite is made of.

    Attributes
    ----------
    spec : ApartmentSpec
        The apartment spec of every item; its seed is replaced by each item's.
    seeds : tuple
        The seeds of the items, one item each.
    intrinsics : Intrinsics
        The camera every dataset is rendered with.
    render : RenderConfig
        Renderer, noise preset and robot; its seed is replaced by each item's.
    frames : str
        How each dataset's frames are made: ``tour`` (the render's tours) or ``explore:POLICY`` (a
        policy explores on the map the pipeline builds as it goes; the item also holds its
        curves.json and exploration.json).
    """

    spec: ApartmentSpec
    seeds: tuple[int, ...]
    intrinsics: Intrinsics
    render: RenderConfig
    frames: str = "tour"

    def settings(self) -> dict[str, Any]:
        """The render settings every item shares (the manifest's ``settings``)."""
        explored = {"frames": self.frames} if self.frames != "tour" else {}
        return {"camera": _json(self.intrinsics), "renderer": self.render.renderer, "noise": self.render.noise,
                "robot": _json(self.render.robot), **explored}

    def suite_json(self) -> dict[str, Any]:
        """``suite.json`` but its ``seeds``: what a resumed suite must share with the one in the folder."""
        spec = _json(self.spec)
        spec.pop("seed")
        return {"schema": SCHEMA, "spec": spec, "settings": self.settings()}

    def item(self, seed: int, out: Path) -> SuiteItem:
        return SuiteItem(seed, replace(self.spec, seed=seed), self.intrinsics, replace(self.render, seed=seed),
                         str((out / item_name(seed)).absolute()), self.frames)


@dataclass(frozen=True)
class SuiteItem:
    """One item's work, as a worker gets it (picklable, the same on every executor).

    Attributes
    ----------
    seed : int
        The item's seed.
    spec : ApartmentSpec
        The apartment to generate.
    intrinsics : Intrinsics
        The camera.
    render : RenderConfig
        How to render it (seeded with the item's seed).
    folder : str
        Absolute path of the item's folder.
    frames : str
        ``tour`` or ``explore:POLICY`` (`SuiteConfig.frames`).
    threads : int
        Threads of each part of its render that runs several (the bake, the PNG writers, an
        exploration's objects layer); the executor sets it to the item's CPU share (`with_threads`).
        The files do not depend on it.
    """

    seed: int
    spec: ApartmentSpec
    intrinsics: Intrinsics
    render: RenderConfig
    folder: str
    frames: str = "tour"
    threads: int = DEFAULT_THREADS

    def with_threads(self, threads: int) -> SuiteItem:
        """This item on `threads` threads (`simharness.suites.executors.Threaded`)."""
        return replace(self, threads=threads)


@dataclass(frozen=True)
class ItemResult:
    """What a worker sends back: the folder's digest, and the seconds it took (timings.json only)."""

    digest: TreeDigest
    seconds: float


def build_item(item: SuiteItem) -> ItemResult:
    """Generate, write and render one item into a hidden folder, seal it, and rename it into place."""
    from scenes.apartment import generate
    from scenes.io import write_scene
    from simharness.sim.render_dataset import render_dataset, writer_threads_for

    t0 = time.perf_counter()
    final = Path(item.folder)
    partial = final.parent / f".{final.name}.partial-{os.getpid()}"
    shutil.rmtree(partial, ignore_errors=True)
    partial.mkdir()
    try:
        scene = generate(item.spec)
        write_scene(scene, partial / "scene")
        # A suite is parallel across items, one CPU each (as Ray is told, and so `item.threads`): writer
        # threads beside the render loop would only contend with the other workers. The bytes are the
        # same either way.
        if item.frames == "tour":
            render_dataset(scene, partial / "dataset", item.intrinsics, item.render,
                           writer_threads=writer_threads_for(item.threads), bake_threads=item.threads)
        else:
            _explore_item(scene, partial, item)
        digest = seal(partial)
        publish_folder(partial, final)
    except BaseException:
        shutil.rmtree(partial, ignore_errors=True)
        raise
    return ItemResult(digest, time.perf_counter() - t0)


def _explore_item(scene, folder: Path, item: SuiteItem) -> None:
    """The item's dataset made by its policy exploring on the pipeline's live map (the pipeline a run
    would build with: the detector where the noise simulates one, else the gt oracle; its poses as
    given), with curves.json and exploration.json beside it."""
    from sg_pipeline.build import BuildConfig
    from sg_pipeline.poses import PosesConfig
    from simharness.evaluation.exploration.loop import ExploreConfig
    from simharness.evaluation.exploration.stage import explore_run

    noise = item.render.noise_model
    build = BuildConfig(segmenter="detector" if noise.detector is not None else "gt", noisy=noise.noisy,
                        poses=PosesConfig(mode="given"))
    explore_run(scene, folder, item.intrinsics, item.render, build, item.frames.split(":", 1)[1], ExploreConfig(),
                graph=False, threads=item.threads)


@dataclass
class SuiteSummary:
    """What a benchmark run did.

    Attributes
    ----------
    out : Path
        The suite folder.
    built : list
        Seeds built by this run, in seed order.
    skipped : list
        Seeds already done (and verified) before it.
    failed : dict
        Seed -> error of the items that failed after every retry.
    """

    out: Path
    built: list[int]
    skipped: list[int]
    failed: dict[int, str]


def _open_suite(folder: Path, config: SuiteConfig, *, resume: bool, force: bool) -> dict[int, ItemRecord]:
    """Check the folder against this suite and return the records it holds ({} when fresh)."""
    doc = config.suite_json()
    try:
        recorded = json.loads((folder / SUITE_NAME).read_text())
    except (OSError, ValueError):
        recorded = None
    same = None if not isinstance(recorded, dict) else {k: v for k, v in recorded.items() if k != "seeds"} == doc
    state = prepare(folder, records=SUITE_NAME, same=same, force=force, resume_hint="its suite.json says which")
    if state == "same" and not resume:
        raise UsageError(f"--out {folder}: holds a suite of these settings; give --resume to finish it (done items "
                         f"are kept), or --force to build it again from scratch")
    records = {} if state == "fresh" else read_manifest(folder)
    # The seeds of every item the folder holds: an earlier run's and this one's.
    earlier = recorded.get("seeds") if state != "fresh" else None
    seeds = sorted({*config.seeds, *records, *(earlier if isinstance(earlier, list) else [])})
    atomic_write(folder / SUITE_NAME, (json.dumps({**doc, "seeds": seeds}, indent=1) + "\n").encode())
    for stale in folder.glob(".seed-*.partial-*"):
        shutil.rmtree(stale, ignore_errors=True)  # left by a killed worker: never renamed into place
    return records


def _is_done(folder: Path, record: ItemRecord | None, spec: ApartmentSpec) -> bool:
    return (record is not None and record.status == "done" and record.digest is not None
            and record.spec == _json(spec) and verify(folder / record.item, record.digest))


def run_benchmark(config: SuiteConfig, out: str | os.PathLike, executor: Executor, *, resume: bool = False,
                  force: bool = False, retries: int = 1,
                  progress: Callable[[str, int], Callable[[int], None]] | None = None) -> SuiteSummary:
    """Build every item of `config` into the suite folder `out` on `executor`.

    Raises `UsageError` when `out` holds something other than this suite (unless `force`), or
    holds this suite without `resume`, or another process is writing into it. A failing item
    does not stop the others: it is tried ``1 + retries`` times and recorded as failed.
    """
    check_range("--retries", retries, 0, MAX_RETRIES, integer=True)
    with locked(out) as folder:
        records = _open_suite(folder, config, resume=resume, force=force)
        skipped = [s for s in config.seeds if _is_done(folder, records.get(s), replace(config.spec, seed=s))]
        todo = [s for s in config.seeds if s not in set(skipped)]
        old = read_timings(folder) if resume else {}
        timings = {item_name(s): old[item_name(s)] for s in skipped if item_name(s) in old}
        tick = progress("benchmark", len(todo)) if progress and todo else None
        failed = _build(folder, config, executor, todo, records, timings, retries, tick)
    return SuiteSummary(folder, [s for s in todo if s not in failed], skipped, failed)


def _build(folder: Path, config: SuiteConfig, executor: Executor, todo: list[int], records: dict[int, ItemRecord],
           timings: dict[str, Any], retries: int, tick) -> dict[int, str]:
    """Run the rounds of attempts; the manifest and timings are rewritten as each item finishes."""
    settings = config.settings()
    attempts = dict.fromkeys(todo, 0)
    failed: dict[int, str] = {}
    pending = list(todo)
    t0 = time.perf_counter()
    for attempt in range(retries + 1):
        if not pending:
            break
        items = [config.item(s, folder) for s in pending]
        again = []
        for outcome in executor.map(build_item, items, cpus=1.0):
            seed = pending[outcome.index]
            attempts[seed] += 1
            spec = _json(items[outcome.index].spec)
            if outcome.error is None:
                records[seed] = ItemRecord(item_name(seed), seed, "done", spec, settings, outcome.value.digest)
                failed.pop(seed, None)
                timings[item_name(seed)] = {"seconds": round(outcome.value.seconds, 3), "attempts": attempts[seed]}
            else:
                records[seed] = ItemRecord(item_name(seed), seed, "failed", spec, settings, error=outcome.error)
                failed[seed] = outcome.error
                timings[item_name(seed)] = {"seconds": None, "attempts": attempts[seed]}
                again.append(seed)
            # Timings first: a run killed between the two writes leaves an item timed but not yet done
            # (it is built again, and timed again), never done without its timing.
            write_timings(folder, {"executor": executor.name, "workers": getattr(executor, "workers", None),
                                   "wall_seconds": round(time.perf_counter() - t0, 3), "items": timings})
            write_manifest(folder, records)
            if tick and (outcome.error is None or attempt == retries):
                tick(1)
        pending = sorted(again)
    return failed
