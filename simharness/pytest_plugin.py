"""pytest plugin: a generated apartment, its rendered dataset and a scorer, as fixtures.

Installed with simharness (the ``pytest11`` entry point), so a pipeline's own test suite can say::

    import pytest

    @pytest.mark.simharness(seed=3, preset="small")
    def test_my_pipeline(sim_dataset, sim_scorer, tmp_path):
        graph_json = my_pipeline(sim_dataset, tmp_path)        # writes a graph.json
        metrics = sim_scorer(graph_json)
        assert metrics["rooms"]["precision"] >= 0.9
        sim_scorer.check(metrics, "tests/baselines/small.json")  # fails naming what regressed

Fixtures: `sim_config` (the marker's settings: the `simharness.run.RunConfig` whose generate and
render stages give the scene and dataset, so a dataset here is the one `simharness run` renders
with the same settings), `sim_scene` (the `scenes.model.Scene`),
`sim_dataset` (the dataset folder, a `pathlib.Path`), `sim_scorer` (`Scorer`). Scenes and datasets
are made once per session and settings; ``--simharness-cache DIR`` keeps datasets across sessions
(keyed by the settings and the simharness version). ``--simharness-update-baselines`` makes
`Scorer.check` write the baseline instead of comparing with it.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import tempfile
from dataclasses import fields
from pathlib import Path

import pytest


#: Marker names of a run's render settings, beside the `RunConfig` fields and dotted paths themselves.
SHORTHANDS = {"fps": "render.robot.fps", "noise": "render.noise", "renderer": "render.renderer"}


def default_config():
    """The run whose generate and render stages the fixtures give where a marker sets nothing: the tiny
    preset at 160x120 (small, so that a test suite stays fast), a run's defaults otherwise."""
    from scenes.spec import PRESETS
    from simharness.run import RunConfig
    from simharness.scene_source import SceneSource

    return RunConfig(scene=SceneSource(PRESETS["tiny"]), size=(160, 120))


def config_of(settings: dict):
    """`default_config` with a marker's settings: `RunConfig` fields, `SHORTHANDS`, ``preset`` (the
    apartment spec to start from, as `simharness run --preset`) or dotted paths
    (``**{"render.robot.speed": 0.3, "scene.spec.rooms": 4}``); `pytest.UsageError` naming an unknown one."""
    from dataclasses import replace

    from scenes.spec import PRESETS
    from simharness.configs import replace_at
    from simharness.run import RunConfig

    known = sorted([f.name for f in fields(RunConfig)] + list(SHORTHANDS) + ["preset"])
    unknown = sorted(k for k in settings if k.split(".")[0] not in known)
    if unknown:
        raise pytest.UsageError(f"@pytest.mark.simharness: unknown settings {unknown}; known: {known} "
                                f"(and dotted paths into them, e.g. render.robot.speed)")
    config = default_config()
    settings = dict(settings)
    if "preset" in settings:
        name = settings.pop("preset")
        if name not in PRESETS:
            raise pytest.UsageError(f"@pytest.mark.simharness: preset {name!r} is unknown; known: {sorted(PRESETS)}")
        config = replace(config, scene=replace(config.scene, spec=PRESETS[name]))
    for name, value in settings.items():
        config = replace_at(config, SHORTHANDS.get(name, name), value)
    return config


def dataset_key(config) -> str:
    """What a dataset's bytes depend on, hashed: the run's generate and render inputs, and the version."""
    from simharness import __version__
    from simharness.run import stage_inputs

    inputs = stage_inputs(config)
    text = json.dumps({"generate": inputs["generate"], "render": inputs["render"], "version": __version__},
                      sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def pytest_addoption(parser) -> None:
    g = parser.getgroup("simharness")
    g.addoption("--simharness-cache", metavar="DIR", default=None,
                help="keep rendered datasets here across sessions (default: this session's temp folder)")
    g.addoption("--simharness-update-baselines", action="store_true", default=False,
                help="sim_scorer.check writes each baseline instead of comparing with it")


def pytest_configure(config) -> None:
    config.addinivalue_line("markers", "simharness(seed=1, preset='tiny', size=(160, 120), camera='femto-bolt', "
                                       "fps=1.0, noise='none', renderer='auto', ...): the apartment and dataset "
                                       "that the sim_* fixtures give this test (any simharness.run.RunConfig "
                                       "field, or a dotted path into one)")


def _rendered_from(dataset: Path, scene) -> bool:
    """Whether the dataset's render.json records the sha256 of `scene`."""
    from simharness.sim.scene_hash import scene_sha256

    try:
        return json.loads((dataset / "render.json").read_text()).get("scene_sha256") == scene_sha256(scene)
    except (OSError, ValueError, AttributeError):
        return False


class _Store:
    """Scenes and datasets of the session, made once per settings."""

    def __init__(self, root: Path) -> None:
        self.root = root
        self.scenes: dict = {}

    def scene(self, c):
        from scenes import generate, read_scene

        k = (c.seed, c.scene)
        if k not in self.scenes:
            self.scenes[k] = read_scene(c.scene.folder) if c.scene.folder else generate(c.spec())
        return self.scenes[k]

    def dataset(self, c) -> Path:
        from simharness.outdir import publish_folder
        from simharness.sim.render_dataset import render_dataset

        label = c.scene.preset() or ("scene" if c.scene.folder else "spec")
        out = self.root / f"seed{c.seed}-{label}-{dataset_key(c)}"
        if (out / "render.json").exists():
            if _rendered_from(out, self.scene(c)):
                return out
            # A kept cache of another version of the generator: the scene of this seed has changed.
            shutil.rmtree(out, ignore_errors=True)
        # Rendered into a folder of its own, then renamed into place: an interrupted render leaves
        # no half dataset, and workers (pytest-xdist) sharing the cache never see one.
        tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=self.root))
        try:
            render_dataset(self.scene(c), tmp, c.intrinsics(), c.render)
            # Another worker's finished dataset is kept; a stale partial folder is replaced.
            publish_folder(tmp, out, keep=lambda folder: (folder / "render.json").exists())
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
        return out


@pytest.fixture(scope="session")
def _simharness_store(request, tmp_path_factory) -> _Store:
    opt = request.config.getoption("--simharness-cache")
    root = Path(opt) if opt else tmp_path_factory.mktemp("simharness")
    root.mkdir(parents=True, exist_ok=True)
    return _Store(root)


@pytest.fixture
def sim_config(request):
    """The run (`simharness.run.RunConfig`) of the test's ``simharness`` marker, defaults where it has none."""
    marker = request.node.get_closest_marker("simharness")
    if marker and marker.args:
        raise pytest.UsageError(f"@pytest.mark.simharness takes keyword settings only (seed=..., preset=...), "
                                f"not {marker.args!r}")
    return config_of(dict(marker.kwargs) if marker else {})


@pytest.fixture
def sim_scene(sim_config, _simharness_store):
    """The generated apartment (`scenes.model.Scene`, with its meshes)."""
    return _simharness_store.scene(sim_config)


@pytest.fixture
def sim_dataset(sim_config, _simharness_store) -> Path:
    """The dataset folder rendered from the apartment (docs/formats.md)."""
    return _simharness_store.dataset(sim_config)


class Scorer:
    """Scores graph.json files against the test's apartment and compares metrics with baselines."""

    def __init__(self, scene, dataset: Path, update: bool) -> None:
        self.scene, self.dataset, self.update = scene, dataset, update

    def __call__(self, graph_json: str | os.PathLike, **score_config) -> dict:
        """metrics.json's content for `graph_json` (also written beside it as metrics.json)."""
        from scenes.io import atomic_write
        from simharness.evaluation.scoring import ScoreConfig, score

        metrics = score(self.scene, graph_json, self.dataset, ScoreConfig(**score_config))
        atomic_write(Path(graph_json).parent / "metrics.json", (json.dumps(metrics, indent=1) + "\n").encode())
        return metrics

    def check(self, metrics: dict, baseline: str | os.PathLike, *tolerances: str):
        """Fail the test naming each metric worse than `baseline` beyond its tolerance.

        `tolerances` are ``"0.05"`` or ``"rooms.precision=0.05"`` strings, as for ``simharness check``.
        With ``--simharness-update-baselines`` the baseline is written from `metrics` instead.
        """
        from scenes.io import atomic_write
        from simharness.evaluation.check import check, config_from_tolerances, load_metrics

        path = Path(baseline)
        if self.update:
            path.parent.mkdir(parents=True, exist_ok=True)
            atomic_write(path, (json.dumps(metrics, indent=1) + "\n").encode())
            return None
        if not path.exists():
            pytest.fail(f"no baseline at {path}: run pytest with --simharness-update-baselines to write it")
        result = check(metrics, load_metrics(path), config_from_tolerances(list(tolerances)))
        if not result.ok:
            pytest.fail(f"{result.summary()}\n{result.format_table()}", pytrace=False)
        return result


@pytest.fixture
def sim_scorer(request, sim_scene, sim_dataset) -> Scorer:
    """A `Scorer` bound to the test's apartment and dataset."""
    return Scorer(sim_scene, sim_dataset, request.config.getoption("--simharness-update-baselines"))
