"""A run's composed config read back from files: run.json (an older one with ``preset`` too), a TOML
table under the command line's options, and config files that cannot be used (exit 2, naming the key
path and the file); the apartment's `SceneSource` and its options on every command that takes them."""

import json
from dataclasses import asdict, replace
from pathlib import Path

import pytest

from scenes.spec import PRESETS, ApartmentSpec
from simharness.cli import build_parser, main
from simharness.cli.common import base_config, run_config_from
from simharness.errors import UsageError
from simharness.run import RunConfig, _stage_keys
from simharness.scene_source import SceneSource

pytestmark = pytest.mark.heavy  # scheduled first (tests/conftest.py): workers finish together

#: The run.json that `simharness run --seed 3 --preset small --size 160x120 --llm prior` wrote before
#: runs had a `scene` (their apartment was a ``preset`` name), stage keys and all.
OLD_RUN_JSON = Path(__file__).parent / "data" / "run-with-preset.json"


def composed(argv: list[str]) -> RunConfig:
    args = build_parser().parse_args([*argv, "--out", "unused"])
    return run_config_from(args, base_config(args))


def test_an_older_run_json_with_a_preset_loads_to_its_run_and_keeps_its_scene_and_frames():
    doc = json.loads(OLD_RUN_JSON.read_text())
    assert "preset" in doc["config"] and "scene" not in doc["config"]
    config = RunConfig.from_dict(doc, str(OLD_RUN_JSON))
    scene = RunConfig(seed=3, scene=SceneSource(PRESETS["small"])).scene  # the run's seed drawn into the spec
    assert (config.seed, config.scene, config.size, config.llm) == (3, scene, (160, 120), "prior")
    # Every other setting is the one the file recorded, not today's default (the typical rooms and the
    # mock's error rates have changed since): the preset's translation touches only the scene.
    translated = {k: v for k, v in doc["config"].items() if k != "preset"}
    translated["scene"] = json.loads(json.dumps(asdict(scene)))
    assert config == RunConfig.from_dict({**doc, "config": translated}, str(OLD_RUN_JSON))
    assert config.build.annotation.typical == tuple(doc["config"]["build"]["annotation"]["typical"])
    # The scene and render keys it recorded: `run --resume` on such a folder keeps its scene and frames.
    # The build has gained settings since this file was written (the structure cues of room labelling),
    # which change what it makes, so the build and the stages after it are redone.
    keys, recorded = _stage_keys(config), {stage: record["key"] for stage, record in doc["stages"].items()}
    assert [s for s in keys if keys[s] == recorded[s]] == ["generate", "render"]


def test_a_run_json_written_now_reads_back_to_its_config(tmp_path):
    config = composed(["run", "--seed", "4", "--floors", "2", "--rooms", "7", "--fps", "0.5", "--noise", "detector-good",
                       "--objects.min-observations", "3", "--llm", "none"])
    doc = {"schema": "simharness.run/1", "config": json.loads(json.dumps(asdict(config))), "stages": {}}
    assert RunConfig.from_dict(doc, "run.json") == config
    assert config.build.objects.min_observations == 3 and config.llm is None


def test_a_toml_table_composes_under_the_command_line(tmp_path):
    path = tmp_path / "big.toml"
    path.write_text('seed = 5\npreset = "small"\nsize = [64, 48]\n\n[scene.spec]\nfloors = 3\nrooms = 24\n\n'
                    '[render.robot]\nfps = 1\n\n[build.objects]\nmin_observations = 4\n')
    config = composed(["run", "--config", str(path), "--fps", "0.5"])
    assert (config.seed, config.spec().floors, config.spec().rooms, config.size) == (5, 3, 24, (64, 48))
    assert config.spec() == replace(PRESETS["small"], seed=5, floors=3, rooms=24)
    assert config.render.robot.fps == 0.5  # the command line over the file
    # A partial objects table starts from the preset of the segmenter the run uses, as its options do.
    from sg_pipeline.objects import OBJECTS_PRESETS

    assert config.build.objects == replace(OBJECTS_PRESETS["gt"], min_observations=4)
    # The apartment options of the command line start from the file's spec; --program drops its rooms.
    config = composed(["run", "--config", str(path), "--program", "kitchen,bedroom"])
    assert (config.spec().floors, config.spec().rooms, config.spec().program) == (3, None, ("kitchen", "bedroom"))


@pytest.mark.parametrize("text, message", [
    ('[render.robot]\nfsp = 2\n', "unknown key 'render.robot.fsp'. Did you mean 'fps'?"),
    ('size = "64x48"\n', 'size = "64x48": must be a list'),
    ('[render.robot]\nfps = "fast"\n', 'render.robot.fps = "fast": must be a number'),
    ('[build.mesh]\nintegrate_stride = 1.5\n', "build.mesh.integrate_stride = 1.5: must be a whole number"),
    ('[scene.spec]\nrooms = 99\nfloors = 1\n', "scene.spec: spec field 'rooms' = 99: must be in [1, 16]"),
    ('preset = "tny"\n', "preset = 'tny': unknown. Did you mean 'tiny'?"),
    ('camera = "kinect"\n', "camera = 'kinect': valid are azure-kinect, femto-bolt, realsense-d435"),
    ('seed = 3\nseed = 4\n', "is not TOML"),
])
def test_a_bad_config_file_exits_2_naming_the_file_and_the_key(tmp_path, capsys, text, message):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    out = tmp_path / "run"
    assert main(["run", "--config", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert str(path) in err and message in err and "Traceback" not in err, err
    assert not out.exists()


def test_a_json_config_of_another_command_is_named(tmp_path, capsys):
    path = tmp_path / "suite.json"
    path.write_text(json.dumps({"schema": "simharness.benchmark/1", "spec": {}, "settings": {}}))
    assert main(["run", "--config", str(path), "--out", str(tmp_path / "r")]) == 2
    assert "schema 'simharness.benchmark/1' is not a file this command reads" in capsys.readouterr().err
    assert main(["run", "--config", str(tmp_path / "missing.json"), "--out", str(tmp_path / "r")]) == 2
    assert "missing.json: cannot be read" in capsys.readouterr().err


def test_the_apartment_options_are_one_group_on_every_command_that_takes_one():
    parser = build_parser()
    commands = next(a for a in parser._actions if a.dest == "command").choices
    for name in ("generate", "render", "run", "benchmark", "sweep"):
        strings = commands[name]._option_string_actions
        assert {"--preset", "--floors", "--rooms", "--program", "--footprint", "--clutter"} <= set(strings), name
        assert ("--scene" in strings) == (name in ("render", "run", "sweep")), name
    spec = composed(["run", "--seed", "2", "--preset", "tiny", "--clutter", "0.9"]).spec()
    assert spec == replace(PRESETS["tiny"], seed=2, clutter=0.9)


def test_a_scene_folder_runs_with_its_seed_and_takes_no_spec_options(tmp_path, capsys, generated):
    from scenes.io import write_scene

    write_scene(generated.one(PRESETS["tiny"].with_seed(6)), tmp_path / "g6")
    config = composed(["run", "--scene", str(tmp_path / "g6")])
    assert (config.seed, config.scene.folder) == (6, str(tmp_path / "g6"))
    assert composed(["run", "--scene", str(tmp_path / "g6"), "--seed", "9"]).seed == 9
    keyed = config.scene.stage_input()["scene_sha256"]
    assert set(keyed) == {"scene.json", "scene.glb"} and all(len(h) == 64 for h in keyed.values())
    assert main(["run", "--scene", str(tmp_path / "g6"), "--rooms", "4", "--out", str(tmp_path / "r")]) == 2
    assert "--scene" in (err := capsys.readouterr().err) and "--rooms cannot change it" in err
    with pytest.raises(UsageError, match="no scene.json in"):
        SceneSource(folder=str(tmp_path)).stage_input()
    assert SceneSource(PRESETS["large"].with_seed(3)).describe() == "preset large"
    assert SceneSource(ApartmentSpec(seed=3, rooms=5)).describe() == "spec rooms 5"


def test_run_takes_the_apartments_floors_and_rooms_and_scores_every_room(tmp_path):
    # Tiny images and one frame per leg of the tour keep a three-floor, 24-room loop cheap.
    out = tmp_path / "big"
    assert main(["run", "--seed", "5", "--floors", "3", "--rooms", "24", "--size", "64x48", "--fps", "0.1",
                 "--robot-speed", "1.5", "--robot-turn-rate-deg", "120", "--renderer", "egl", "--llm", "none",
                 "--quiet", "--out", str(out)]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["rooms"]["ground_truth"] == 24 and metrics["floors"]["ground_truth"] == 3
    assert metrics["rooms"]["predicted"] >= 20 and metrics["rooms"]["precision"] > 0.8
    scene = json.loads((out / "scene" / "scene.json").read_text())
    assert (scene["spec"]["floors"], scene["spec"]["rooms"], len(scene["rooms"])) == (3, 24, 24)
