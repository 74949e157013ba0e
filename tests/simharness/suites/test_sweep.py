"""`simharness sweep`: a 2x2 grid of depth noise and drift on the tiny preset, its files, resuming it
on two workers, its summary under `check`, and the errors of bad axes and noise specs."""

from __future__ import annotations

import json
import shutil

import pytest

from scenes.spec import PRESETS
from sensors.noise import NoiseError, noise_preset
from simharness.cli import main
from simharness.scene_source import SceneSource

pytestmark = pytest.mark.heavy  # scheduled first (tests/conftest.py): workers finish together

RUN_ARGS = ["--preset", "tiny", "--size", "64x48", "--fps", "0.25", "--renderer", "egl", "--poses", "given", "--seeds", "1",
            "--quiet"]
GRID = ["--vary", "depth_sigma=0,0.03", "--vary", "drift=0,0.1"]
CELLS = ["depth_sigma=0+drift=0", "depth_sigma=0+drift=0.1", "depth_sigma=0.03+drift=0", "depth_sigma=0.03+drift=0.1"]
RATES = ("rooms.precision", "rooms.recall", "objects.precision", "objects.recall", "mesh.accuracy",
         "mesh.completeness", "places.in_free_space")


@pytest.fixture(scope="module")
def swept(tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep") / "grid"
    assert main(["sweep", *GRID, *RUN_ARGS, "--out", str(out)]) == 0
    return out


def _read(path):
    return json.loads(path.read_text())


def test_the_grid_gives_its_cells_metrics_report_and_plot(swept):
    results = _read(swept / "results.json")
    assert results["schema"] == "simharness.sweep-results/1"
    assert [r["cell"] for r in results["runs"]] == CELLS
    assert [r["conditions"] for r in results["runs"]] == [
        {"depth_sigma": d, "drift": t} for d in (0.0, 0.03) for t in (0.0, 0.1)]
    assert all(r["status"] == "ok" and r["seed"] == 1 for r in results["runs"])
    assert results["runs"][3]["noise"] == ("none:depth.kind=tof,depth.sigma_m=0.03,depth.sigma_per_m=0.015,"
                                           "depth.edge_px=0,odometry.sigma_translation=0.1,odometry.sigma_yaw=0.1,"
                                           "odometry.sigma_yaw_per_m=0.025")
    for r in results["runs"]:
        assert all(0.0 <= r["metrics"][k] <= 1.0 for k in RATES), r["metrics"]
        assert r["metrics"]["objects.ground_truth"] > 0 and r["metrics"]["rooms.ground_truth"] == 3
        assert (swept / "cells" / r["cell"] / "seed-1" / "run.json").is_file()
    by_cell = {r["cell"]: r["metrics"] for r in results["runs"]}
    # Drift of 10 cm per metre smears the map: the noise really reached the pipeline.
    for d in ("0", "0.03"):
        clean, drifted = by_cell[f"depth_sigma={d}+drift=0"], by_cell[f"depth_sigma={d}+drift=0.1"]
        assert drifted["objects.recall"] < clean["objects.recall"] - 0.3
        assert drifted["mesh.accuracy"] < clean["mesh.accuracy"] - 0.3
        # The build trusts its poses here, so the trajectory it used is the drifted odometry.
        assert clean["trajectory.used.ate_rmse_m"] < 0.01 < 0.05 < drifted["trajectory.used.ate_rmse_m"]
    summary = _read(swept / "summary.json")
    assert summary["schema"] == "simharness.sweep-summary/1"
    assert [c["cell"] for c in summary["cells"]] == CELLS
    one = summary["cells"][0]
    assert one["seeds"] == [1] and one["mean"]["rooms"]["precision"] == by_cell[CELLS[0]]["rooms.precision"]
    assert one["std"]["rooms"]["precision"] == 0.0
    report = (swept / "report.md").read_text()
    assert "4 cells (product grid) x 1 seeds (1) on preset tiny at 64x48" in report
    assert sum(line.startswith("| depth_sigma=") for line in report.splitlines()) == 4
    png = (swept / "sweep.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000


def test_resumed_on_two_workers_gives_the_same_bytes(swept, tmp_path, capsys):
    """Two runs dropped and redone by two worker processes: results.json and summary.json unchanged."""
    out = tmp_path / "grid"
    shutil.copytree(swept, out)
    for cell in CELLS[2:]:
        shutil.rmtree(out / "cells" / cell)
    (out / "results.json").unlink()
    capsys.readouterr()
    assert main(["sweep", *GRID, *RUN_ARGS[:-1], "--out", str(out), "--resume", "--workers", "2"]) == 0
    assert "4 runs, 2 finished before, 2 to run on local" in capsys.readouterr().out
    for name in ("results.json", "summary.json"):
        assert (out / name).read_bytes() == (swept / name).read_bytes(), name


def test_a_sweep_runs_again_from_what_it_recorded(tmp_path, capsys):
    """One cell, run, then run again from its sweep.json (and from its results.json) into new folders."""
    first = tmp_path / "first"
    assert main(["sweep", "--grid", "each", "--vary", "drift=0.05", *RUN_ARGS, "--out", str(first)]) == 0
    recorded = _read(first / "sweep.json")
    assert recorded["seeds"] == [1] and recorded["axes"] == [{"name": "drift", "values": [0.05]}]
    assert recorded["base"]["scene"]["spec"]["rooms"] == 3 and recorded["base"]["size"] == [64, 48]
    again = tmp_path / "again"
    assert main(["sweep", "--config", str(first / "sweep.json"), "--quiet", "--out", str(again)]) == 0
    for name in ("sweep.json", "results.json", "summary.json", "cells/drift=0.05/seed-1/graph/graph.json",
                 "cells/drift=0.05/seed-1/metrics.json"):
        assert (again / name).read_bytes() == (first / name).read_bytes(), name
    # Its results.json records the same sweep; options given apply on top (a second seed here).
    from simharness.cli import build_parser
    from simharness.cli.commands_sweep import sweep_config_from

    args = build_parser().parse_args(["sweep", "--config", str(first / "results.json"), "--seeds", "1,2",
                                      "--out", "unused"])
    config = sweep_config_from(args)
    recorded.pop("schema")
    assert config.seeds == (1, 2) and config.to_dict() == {**recorded, "seeds": [1, 2]}
    (tmp_path / "bad.json").write_text(json.dumps({**_read(first / "sweep.json"), "axes": [{"name": "drift", "values": [-1]}]}))
    assert main(["sweep", "--config", str(tmp_path / "bad.json"), "--out", str(tmp_path / "x")]) == 2
    assert "bad.json: axes: sweep axis drift: value '-1' must be a number in [0, 1]" in capsys.readouterr().err


def test_a_sweep_folder_is_not_overwritten_without_resume(swept, capsys):
    assert main(["sweep", *GRID, *RUN_ARGS, "--out", str(swept)]) == 2
    assert "holds an earlier sweep (sweep.json); give --resume" in capsys.readouterr().err


def test_check_on_the_summary_fails_when_a_cell_regresses(swept, tmp_path, capsys):
    summary = _read(swept / "summary.json")
    assert main(["check", str(swept / "summary.json"), "--baseline", str(swept / "summary.json")]) == 0
    worse = json.loads(json.dumps(summary))
    worse["cells"][2]["mean"]["rooms"]["precision"] -= 0.1
    (tmp_path / "worse.json").write_text(json.dumps(worse))
    capsys.readouterr()
    assert main(["check", str(tmp_path / "worse.json"), "--baseline", str(swept / "summary.json")]) == 1
    out = capsys.readouterr().out
    assert "FAILED: 1 of" in out and "regressed: depth_sigma=0.03+drift=0: rooms.precision" in out
    fewer = json.loads(json.dumps(summary))
    del fewer["cells"][0]
    (tmp_path / "fewer.json").write_text(json.dumps(fewer))
    assert main(["check", str(tmp_path / "fewer.json"), "--baseline", str(swept / "summary.json")]) == 1
    assert "depth_sigma=0+drift=0: objects.precision" in capsys.readouterr().out
    metrics = swept / "cells" / CELLS[0] / "seed-1" / "metrics.json"
    assert main(["check", str(metrics), "--baseline", str(swept / "summary.json")]) == 2
    assert "a sweep summary is checked against a sweep summary" in capsys.readouterr().err


@pytest.mark.parametrize("vary, message", [
    ("deph_sigma=0,0.01", "unknown sweep axis 'deph_sigma'. Did you mean 'depth_sigma'? Valid axes: depth_sigma, "
                          "drift, miss_rate, confusion_rate, detector, size, fps, frames, poses"),
    ("depth_sigma=0,x", "sweep axis depth_sigma: value 'x' is not a number; depth_sigma takes a depth noise level"),
    ("drift=-0.5", "sweep axis drift: value '-0.5' must be a number in [0, 1]; drift takes odometry drift"),
    ("miss_rate=1.5", "sweep axis miss_rate: value '1.5' must be a number in [0, 1]"),
    ("detector=pooor", "sweep axis detector: value 'pooor' is unknown. Did you mean 'poor'? detector takes a "
                       "detector preset: perfect, good, yolov8-like, poor"),
    ("size=64", "sweep axis size: value '64' is not WIDTHxHEIGHT in whole pixels > 0"),
    ("fps=0", "sweep axis fps: value '0' must be a number in (0, inf]"),
    ("drift=0.1,0.1", "sweep axis drift: values [0.1, 0.1] must be one or more, none repeated"),
    ("poses=given,corect", "sweep axis poses: value 'corect' is unknown. Did you mean 'corrected'? poses takes"),
    ("frames=tour,explore:frontlier", "sweep axis frames: value 'explore:frontlier' is no frames setting (unknown "
                                      "exploration policy 'frontlier'. Did you mean 'frontier'?"),
    ("drift", "--vary 'drift': give NAME=V1,V2,..."),
])
def test_bad_axes_are_named_with_what_is_valid(tmp_path, capsys, vary, message):
    assert main(["sweep", "--vary", vary, *RUN_ARGS, "--out", str(tmp_path / "s")]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert not (tmp_path / "s").exists()


def test_a_bad_base_noise_is_named(tmp_path, capsys):
    assert main(["sweep", "--vary", "drift=0", "--noise", "none:depth.sigmaa=1", *RUN_ARGS,
                 "--out", str(tmp_path / "s")]) == 2
    err = capsys.readouterr().err
    assert "noise 'none:depth.sigmaa=1': depth has no field 'sigmaa'. Did you mean 'sigma_m'?" in err


def test_noise_specs_override_a_preset_field_by_field():
    spec = noise_preset("realistic:detector=poor,odometry.sigma_translation=0.1,rgb=none,depth.edge_px=3")
    assert spec.detector == noise_preset("detector-poor").detector
    assert spec.odometry.sigma_translation == 0.1 and spec.odometry.sigma_yaw == 0.02
    assert spec.rgb is None and spec.depth.edge_px == 3 and spec.depth.kind == "tof"
    assert noise_preset("none:depth.sigma_m=0.01").depth.kind == "structured_light"  # the model's defaults
    for bad, message in [("none:", "nothing after ':'"),
                         ("none:dept.sigma_m=1", "unknown channel 'dept'. Did you mean 'depth'?"),
                         ("none:depth.edge_px=0.5", "depth.edge_px = '0.5' is not an integer"),
                         ("none:depth.sigma_m=-1", "DepthNoise sigma_m = -1.0: must be a number in [0.0, inf]"),
                         ("none:detector=best", "unknown detector preset 'best'"),
                         ("none:depth", "item 'depth' is not CHANNEL.FIELD=VALUE or CHANNEL=NAME")]:
        with pytest.raises(NoiseError) as info:
            noise_preset(bad)
        assert message in str(info.value), bad


def test_every_axis_changes_its_setting_of_the_base_run():
    from simharness.run import RunConfig
    from simharness.suites.sweep import SweepConfig
    from simharness.suites.sweep_axes import AXES
    from simharness.cli.commands_sweep import parse_vary

    samples = {"depth_sigma": "0.01", "drift": "0.04", "miss_rate": "0.2", "confusion_rate": "0.1", "detector": "poor",
               "size": "80x60", "fps": "0.5", "poses": "corrected", "frames": "explore:random"}
    assert set(samples) == set(AXES)  # a new axis needs its sample here
    from simharness.configs import replace_at

    base = replace_at(RunConfig(scene=SceneSource(PRESETS["tiny"]), size=(64, 48)), "render.noise", "femto-bolt")
    runs = {}
    for name, value in samples.items():
        config = SweepConfig((parse_vary(f"{name}={value}"),), (5,), "each", base)
        (cell,) = config.cells()
        runs[name] = config.run_config(cell, 5)
        assert cell.id == f"{name}={value}" and runs[name].seed == 5
    depth = noise_preset(runs["depth_sigma"].render.noise).depth
    # On the base's femto-bolt model: its edge effects stay, only the level changes.
    assert (depth.kind, depth.sigma_m, depth.sigma_per_m, depth.flying_pixels) == ("tof", 0.01, 0.005, 0.3)
    drift = noise_preset(runs["drift"].render.noise).odometry
    assert (drift.sigma_translation, drift.sigma_yaw, drift.sigma_yaw_per_m) == (0.04, 0.04, 0.01)
    assert noise_preset(runs["miss_rate"].render.noise).detector.miss_rate == 0.2
    assert noise_preset(runs["confusion_rate"].render.noise).detector.confusion_rate == 0.1
    assert noise_preset(runs["detector"].render.noise).detector == noise_preset("detector-poor").detector
    assert runs["size"].size == (80, 60) and runs["fps"].render.robot.fps == 0.5 and runs["poses"].build.poses.mode == "corrected"
    assert (runs["frames"].frames, runs["frames"].policy, runs["size"].frames) == ("explore:random", "random", "tour")
    assert runs["size"].render.noise == "femto-bolt" and noise_preset(runs["drift"].render.noise).depth == noise_preset("femto-bolt").depth


def test_a_detector_axis_crossed_with_a_rate_keeps_the_rate():
    from simharness.run import RunConfig
    from simharness.suites.sweep import Axis, SweepConfig

    config = SweepConfig((Axis("miss_rate", (0.5,)), Axis("detector", ("good", "poor"))), (1,),
                         base=RunConfig(scene=SceneSource(PRESETS["tiny"])))
    detectors = [noise_preset(config.run_config(c, 1).render.noise).detector for c in config.cells()]
    assert [d.miss_rate for d in detectors] == [0.5, 0.5]
    assert [d.confusion_rate for d in detectors] == [0.02, 0.2]
