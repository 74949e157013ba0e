"""The pytest plugin as a user's test suite meets it: inner test files run through `pytester`.

Every inner session shares one ``--simharness-cache`` folder, so the tiny apartment's dataset
(64x48, half a frame a second) is rendered once for the whole module.
"""

from __future__ import annotations

import json
import re

import pytest

# Imported here, before any inner run, so that pytester's sys.modules snapshot keeps them: the inner
# sessions then reuse these modules instead of importing the pipeline afresh each time.
import scenes
import scenes.spec
import sensors.camera
import sensors.dataset  # noqa: F401
import sg_pipeline.build  # noqa: F401
import simharness.evaluation.check
import simharness.sim.render_dataset
import simharness.sim.robot
import simharness.evaluation.scoring  # noqa: F401
from simharness.evaluation.check import METRICS_SCHEMA

pytest_plugins = ["pytester"]

MARK = '@pytest.mark.simharness(seed=2, preset="tiny", size=(64, 48), fps=0.5)'


@pytest.fixture(scope="module")
def sim_cache(tmp_path_factory):
    """The --simharness-cache folder every inner session of this module shares."""
    return tmp_path_factory.mktemp("simharness-cache")


@pytest.fixture(scope="module")
def tiny_rooms():
    """Rooms of the apartment the inner tests' marker asks for, generated here independently."""
    return len(scenes.generate(scenes.spec.preset("tiny", seed=2)).rooms)


def run(pytester, cache, *args):
    # -p no:dash as the project's own addopts (open3d's dash plugin only warns).
    return pytester.runpytest_inprocess("-p", "no:dash", "-p", "no:cacheprovider",
                                        f"--simharness-cache={cache}", *args)


def render_json(cache):
    """The render.json of the seed-2 tiny dataset in `cache` (exactly one such folder)."""
    found = sorted(cache.glob("seed2-tiny-*/render.json"))
    assert len(found) == 1, found
    return found[0]


def test_marker_gives_scene_and_dataset(pytester, sim_cache, tiny_rooms):
    pytester.makepyfile(f"""
        import json
        import pytest

        {MARK}
        def test_it(sim_config, sim_scene, sim_dataset):
            assert (sim_config.seed, sim_config.scene.describe(), sim_config.size) == (2, "preset tiny", (64, 48))
            assert sim_config.render.robot.fps == 0.5 and sim_config.render.seed == 2
            assert len(sim_scene.rooms) == {tiny_rooms}
            assert (sim_dataset / "poses.txt").is_file()
            for name in ("rgb", "depth"):
                assert (sim_dataset / name).is_dir() and any((sim_dataset / name).iterdir()), name
            intrinsics = json.loads((sim_dataset / "intrinsics.json").read_text())
            assert (intrinsics["width"], intrinsics["height"]) == (64, 48)
    """)
    result = run(pytester, sim_cache)
    result.assert_outcomes(passed=1)
    assert render_json(sim_cache).is_file()


PIPELINE_TEST = f"""
    from pathlib import Path

    import pytest

    from sg_pipeline.build import BuildConfig, build

    BASELINE = Path(__file__).parent / "baseline.json"

    {MARK}
    def test_pipeline(sim_dataset, sim_scorer, tmp_path):
        result = build(sim_dataset, tmp_path / "g", BuildConfig(segmenter="gt"))
        metrics = sim_scorer(result.graph_path)
        assert metrics["rooms"] is not None
        assert (tmp_path / "g" / "metrics.json").is_file()
        checked = sim_scorer.check(metrics, BASELINE)
        print("CHECKED:", "none" if checked is None else checked.summary())
"""


def test_build_score_and_baseline_loop(pytester, sim_cache):
    pytester.makepyfile(PIPELINE_TEST)
    baseline = pytester.path / "baseline.json"

    # 1. Writing the baseline: no comparison is made.
    result = run(pytester, sim_cache, "-s", "--simharness-update-baselines")
    result.assert_outcomes(passed=1)
    result.stdout.fnmatch_lines(["*CHECKED: none*"])
    doc = json.loads(baseline.read_text())
    assert doc["schema"] == METRICS_SCHEMA
    assert doc["rooms"] is not None and doc["objects"] is not None

    # 2. Checking against it: the same pipeline is within tolerance.
    result = run(pytester, sim_cache, "-s")
    result.assert_outcomes(passed=1)
    result.stdout.fnmatch_lines(["*CHECKED: ok: * metrics within tolerance of the baseline*"])
    assert json.loads(baseline.read_text()) == doc  # checking leaves the baseline alone

    # 3. A baseline with better room precision than the pipeline reaches: the check fails naming it.
    # A precision stays in [0, 1] (check refuses a baseline beyond it as damaged), and the raised value
    # must exceed the current one by more than the 0.02 tolerance.
    raised = min(1.0, doc["rooms"]["precision"] + 0.2)
    assert raised - doc["rooms"]["precision"] > 0.05
    doc["rooms"]["precision"] = raised
    baseline.write_text(json.dumps(doc))
    result = run(pytester, sim_cache, "-s")
    result.assert_outcomes(failed=1)
    result.stdout.fnmatch_lines(["*FAILED: 1 of * metrics regressed: rooms.precision"])
    assert re.search(r"^rooms\.precision\s.*\sregressed$", result.stdout.str(), re.MULTILINE)
    assert "CHECKED:" not in result.stdout.str()


MISSING_BASELINE_TEST = f"""
    from pathlib import Path

    import pytest

    {MARK}
    def test_check(sim_scorer):
        sim_scorer.check({{"schema": "simharness.metrics/1"}}, Path(__file__).parent / "missing.json")
"""


def test_missing_baseline_fails_telling_how_to_write_it(pytester, sim_cache):
    pytester.makepyfile(MISSING_BASELINE_TEST)
    result = run(pytester, sim_cache)
    result.assert_outcomes(failed=1)
    result.stdout.fnmatch_lines(["*no baseline at *missing.json: run pytest with --simharness-update-baselines*"])

    # The same test passes once the baseline is there.
    (pytester.path / "missing.json").write_text(json.dumps({"schema": METRICS_SCHEMA}))
    run(pytester, sim_cache).assert_outcomes(passed=1)


def test_update_baselines_creates_the_baseline_folder(pytester, sim_cache):
    # What the plugin's own docstring does: sim_scorer.check(metrics, "tests/baselines/small.json").
    pytester.makepyfile(f"""
        from pathlib import Path

        import pytest

        {MARK}
        def test_check(sim_scorer):
            sim_scorer.check({{"schema": "simharness.metrics/1"}}, Path(__file__).parent / "baselines" / "new.json")
    """)
    result = run(pytester, sim_cache, "--simharness-update-baselines")
    result.assert_outcomes(passed=1)
    assert json.loads((pytester.path / "baselines" / "new.json").read_text())["schema"] == METRICS_SCHEMA


def test_unknown_marker_setting_is_an_error_naming_it(pytester, sim_cache):
    pytester.makepyfile("""
        import pytest

        @pytest.mark.simharness(sead=2)
        def test_typo(sim_config):
            pass

        @pytest.mark.simharness(seed=2)
        def test_fine(sim_config):
            assert sim_config.seed == 2

        @pytest.mark.simharness(2)
        def test_positional(sim_config):
            pass
    """)
    result = run(pytester, sim_cache)
    result.assert_outcomes(passed=1, errors=2)
    result.stdout.fnmatch_lines(["*ERROR at setup of test_typo*", "*ERROR at setup of test_positional*"])
    result.stdout.re_match_lines([r".*takes keyword settings only \(seed=\.\.\., preset=\.\.\.\), not \(2,\)"])
    # (a regex: fnmatch would read ['sead'] as a character class)
    result.stdout.re_match_lines([r".*@pytest\.mark\.simharness: unknown settings \['sead'\]; known: .*'seed'"])


def test_sim_config_defaults_and_marker_forms(pytester, sim_cache):
    pytester.makepyfile("""
        import pytest
        from simharness.pytest_plugin import default_config

        def test_defaults(sim_config):
            assert sim_config == default_config()
            assert (sim_config.seed, sim_config.scene.describe(), sim_config.render.robot.fps) == (1, "preset tiny", 1.0)

        @pytest.mark.simharness(noise="drift", **{"render.robot.speed": 0.25})
        def test_shorthand_and_path(sim_config):
            assert (sim_config.render.noise, sim_config.render.robot.speed) == ("drift", 0.25)

        @pytest.mark.simharness(size=[64, 48])
        def test_list_size(sim_config):
            assert sim_config.size == (64, 48)

        @pytest.mark.simharness(seed=4)
        class TestClassMarker:
            def test_it(self, sim_config):
                assert (sim_config.seed, sim_config.scene.describe()) == (4, "preset tiny")
    """)
    run(pytester, sim_cache).assert_outcomes(passed=4)


def test_cache_folder_is_reused_across_sessions(pytester, sim_cache):
    pytester.makepyfile(f"""
        import pytest

        {MARK}
        def test_it(sim_dataset):
            assert (sim_dataset / "render.json").is_file()
    """)
    run(pytester, sim_cache).assert_outcomes(passed=1)
    marker = render_json(sim_cache)
    before = marker.stat().st_mtime_ns
    run(pytester, sim_cache).assert_outcomes(passed=1)
    assert render_json(sim_cache) == marker
    assert marker.stat().st_mtime_ns == before  # not rendered again

    # The guard can fail: a folder without render.json (an interrupted render) is rendered again.
    marker.unlink()
    run(pytester, sim_cache).assert_outcomes(passed=1)
    assert render_json(sim_cache) == marker
    assert marker.stat().st_mtime_ns != before

    # A dataset kept from another version of the generator (its scene's sha256 differs) is
    # rendered again, not scored against a scene it was not rendered from.
    doc = json.loads(marker.read_text())
    sha = doc["scene_sha256"]
    marker.write_text(json.dumps({**doc, "scene_sha256": "0" * 64}))
    run(pytester, sim_cache).assert_outcomes(passed=1)
    assert json.loads(render_json(sim_cache).read_text())["scene_sha256"] == sha
