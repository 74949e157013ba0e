"""No stale or mixed outputs, no silently wrong scores, exit codes CI can trust.

Each test reproduces one defect of the issue on a tiny seeded run (3 rooms, 96x72) and asserts the
documented outcome: exit 0 success, 1 a regression or failed quality gate, 2 bad input with a
message that names it (never a traceback), 3 an internal error.
"""

import json
import os
import shutil
from dataclasses import replace

import pytest

from scenes import generate
from scenes.io import write_scene
from scenes.spec import preset
from sg_pipeline.llm.port import ChatRequest, Message
from sg_pipeline.objects import OBJECTS_PRESETS
from simharness.cli import main
from simharness.llm.mock_server import FaultConfig, MockLLMServer
from simharness.llm.mocks import PriorLLM
from simharness import configs
from simharness.run import STAGES, RunConfig, _stage_keys
from tests.simharness.helpers import error_of, held_lock

pytestmark = pytest.mark.heavy  # scheduled first (tests/conftest.py): workers finish together

ARGS = ["--seed", "3", "--preset", "tiny", "--size", "96x72", "--quiet"]


@pytest.fixture(scope="module")
def base(tmp_path_factory):
    """One finished run with the prior mock; tests copy it before changing it."""
    out = tmp_path_factory.mktemp("reliability") / "run"
    assert main(["run", *ARGS, "--out", str(out)]) == 0
    return out


@pytest.fixture
def copy(base, tmp_path):
    out = tmp_path / "run"
    shutil.copytree(base, out)
    return out


def metrics(out):
    return json.loads((out / "metrics.json").read_text())



# Defect 1 and the acceptance rule: every stage is keyed on every setting that changes its output.

#: The first stage each setting of RunConfig changes, by its dotted path or the path of the config
#: holding it (None: no stage, as no output depends on it); a new field fails
#: test_every_setting_reruns_exactly_the_stages_it_affects until it is placed here.
FIRST_STAGE = {"threads": None, "seed": "generate", "scene": "generate", "camera": "render", "size": "render", "render": "render",
               "build": "build", "llm": "build", "llm_options": "build", "max_llm_failures": "report",
               "queries": "score", "tasks": "score", "frames": "render", "explore": "render"}
#: A valid value other than the default, by path, where the type's rule (`_other`) does not give one.
OTHER = {"seed": 4, "scene.spec.floors": 2, "scene.spec.rooms": 8, "scene.spec.program": ("kitchen", "bedroom"),
         "scene.spec.footprint": (12.0, 9.0), "scene.spec.floor_height": 3.0, "scene.spec.door_width": 1.0,
         "size": (160, 120), "camera": "realsense-d435", "render.renderer": "tiny",
         "render.noise": "realistic", "render.robot.height": 2.0, "llm": "oracle", "build.segmenter": "detector", "build.descriptor": "onnx:x.onnx",
         "build.objects": OBJECTS_PRESETS["gt"], "build.places.resolution": 0.1,
         "build.annotation.polling.agreement": 3, "build.rooms.rule": "plateau", "build.annotation.method": "direct",
         "build.poses.mode": "corrected", "build.annotation.typical": ("bathroom", "kitchen"), "max_llm_failures": 0.5,
         "llm_options.base_url": "http://127.0.0.1:8000/v1", "llm_options.model": "other-model",
         "llm_options.api_key_env": "OTHER_KEY", "build.annotation.cues": "objects",
         "build.annotation.typical_structure": ("bathroom", "kitchen"), "llm_options.hallucination_rate": 0.1,
         "llm_options.malformed_rate": 0.1, "llm_options.hedge_rate": 0.5, "frames": "explore:random"}


def _other(name: str, value):
    if name in OTHER:
        return OTHER[name]
    if isinstance(value, bool):
        return not value
    if isinstance(value, (int, float)):
        return value * 2 + 1 if isinstance(value, int) else value / 2
    if isinstance(value, tuple) and value and isinstance(value[0], str):
        return (*value, "attic")
    if isinstance(value, tuple):
        return tuple(v / 2 for v in value)
    raise AssertionError(f"give test_reliability.OTHER a value for {name}")


def _first_stage(path: str) -> str:
    while path not in FIRST_STAGE:
        assert "." in path, f"place {path} in FIRST_STAGE"
        path = path.rpartition(".")[0]
    return FIRST_STAGE[path]


def test_every_setting_reruns_exactly_the_stages_it_affects(base):
    scene_folder = str(base / "scene")  # a scene folder: the generate stage is keyed on its files
    base = RunConfig()
    keys = _stage_keys(base)
    leaves = [(p, v) for p, v in configs.leaves(base) if p not in RunConfig.DERIVED]
    assert len(leaves) > 100  # every field of the composed configs, nested ones walked
    explored = replace(base, frames="explore:frontier")
    explored_keys = _stage_keys(explored)
    for path, value in leaves:
        other = scene_folder if path == "scene.folder" else _other(path, value)
        if path.startswith("explore."):
            # The exploration's settings key the render where frames are explored, and nothing of a tour run.
            assert _stage_keys(configs.replace_at(base, path, other)) == keys, path
            changed, before = configs.replace_at(explored, path, other), explored_keys
        else:
            changed, before = configs.replace_at(base, path, other), keys
        redone = [s for s, k in _stage_keys(changed).items() if k != before[s]]
        first = _first_stage(path)
        assert redone == ([] if first is None else list(STAGES[STAGES.index(first):])), path
    # A value that does not change what a stage is handed changes no key: "gt" is what the auto
    # segmenter means without a detector preset.
    assert _stage_keys(configs.replace_at(base, "build.segmenter", "gt")) == keys


def test_resume_with_another_llm_setting_rebuilds(copy, capsys):
    before = metrics(copy)["rooms"]
    assert before["direct_label_coverage"] > 0
    capsys.readouterr()
    # Every answer names a room type outside the allowed set: no room can get a label.
    assert main(["run", *ARGS, "--out", str(copy), "--resume", "--hallucination-rate", "1"]) == 0
    out = capsys.readouterr().out
    assert "generate: done before" in out and "render: done before" in out
    assert "build: done before" not in out and "score: done before" not in out
    after = metrics(copy)["rooms"]
    assert after["label_coverage"] == 0.0 and after["direct_label_coverage"] == 0.0
    state = json.loads((copy / "run.json").read_text())
    assert state["config"]["llm_options"]["hallucination_rate"] == 1.0


# Defect 2: reused folders keep nothing stale; two writers are kept apart.

def test_a_rerender_leaves_no_noisy_frames_of_an_earlier_noise(copy):
    assert main(["run", *ARGS, "--out", str(copy), "--resume", "--noise", "realistic"]) == 0
    data = copy / "dataset"
    assert (data / "rgb_noisy").is_dir() and (data / "detections").is_dir()
    assert main(["run", *ARGS, "--out", str(copy), "--resume", "--noise", "drift"]) == 0
    assert (data / "poses_noisy.txt").exists()
    assert not (data / "rgb_noisy").exists() and not (data / "depth_noisy").exists()
    assert not (data / "detections").exists()


def test_frames_of_a_longer_render_do_not_survive_a_shorter_one(copy):
    frames = len(list((copy / "dataset" / "rgb").iterdir()))
    assert main(["run", *ARGS, "--out", str(copy), "--resume", "--fps", "0.5"]) == 0
    left = len(list((copy / "dataset" / "rgb").iterdir()))
    poses = len((copy / "dataset" / "poses.txt").read_text().splitlines())
    assert left == poses < frames


def test_a_folder_is_fresh_resumed_or_refused(copy, tmp_path, capsys):
    assert main(["run", *ARGS, "--out", str(copy)]) == 2
    assert "holds an earlier run (run.json); give --resume" in error_of(capsys)
    other = tmp_path / "other"
    other.mkdir()
    (other / "notes.txt").write_text("mine")
    assert main(["run", *ARGS, "--out", str(other)]) == 2
    assert "not empty and holds no run.json" in error_of(capsys)
    assert (other / "notes.txt").read_text() == "mine"
    # A dataset folder of other settings is refused by render too.
    assert main(["render", "--scene", str(copy / "scene"), "--size", "96x72", "--noise", "drift", "--quiet",
                 "--out", str(copy / "dataset")]) == 2
    assert "holds an earlier output with other settings (render.json)" in error_of(capsys)
    # --force clears whatever is there.
    (copy / "stray.txt").write_text("left over")
    assert main(["run", *ARGS, "--out", str(copy), "--force"]) == 0
    assert not (copy / "stray.txt").exists() and metrics(copy)["schema"] == "simharness.metrics/1"


def test_a_second_writer_is_refused(tmp_path, capsys):
    out = tmp_path / "run"
    with held_lock(out):
        assert main(["run", *ARGS, "--out", str(out)]) == 2
        assert "another simharness process is writing into it" in error_of(capsys)
    assert not (out / "run.json").exists()


# Defect 3: an output path that cannot be written is exit 2 before any work, never 1.

@pytest.fixture
def blocker(tmp_path):
    path = tmp_path / "a-file"
    path.write_text("in the way")
    return path


def test_every_command_refuses_an_output_path_it_cannot_write(base, blocker, capsys, monkeypatch):
    scene, graph, data = base / "scene" / "scene.json", base / "graph" / "graph.json", base / "dataset"
    inside = str(blocker / "x.json")  # a path under a file: its folder cannot be created
    commands = {
        "generate": ["generate", "--seed", "1", "--preset", "tiny", "--out", str(blocker)],
        "render": ["render", "--scene", str(base / "scene"), "--size", "96x72", "--quiet", "--out", str(blocker)],
        "run": ["run", *ARGS, "--out", str(blocker)],
        "build": ["build", str(data), "--segmenter", "gt", "--quiet", "--out", str(blocker)],
        "score": ["score", "--gt", str(scene), "--pred", str(graph), "--out", inside],
        "export": ["export", str(graph), "--spark", inside],
        "check": ["check", str(base / "metrics.json"), "--baseline", str(base / "metrics.json"), "--out", inside],
        "eval-polling": ["eval-polling", "--seeds", "1", "--llm", "prior", "--quiet", "--out", str(blocker)],
    }
    import simharness.evaluation.scoring

    def no_scoring(*a, **k):
        raise AssertionError("score computed before it checked its output path")

    monkeypatch.setattr(simharness.evaluation.scoring, "score", no_scoring)
    for name, argv in commands.items():
        assert main(argv) == 2, name
        err = error_of(capsys)
        assert str(blocker) in err, (name, err)
    assert blocker.read_text() == "in the way"


def test_an_internal_error_exits_3_not_the_regression_code(base, capsys, monkeypatch):
    import simharness.evaluation.check

    def broken(*a, **k):
        raise RuntimeError("a bug")

    monkeypatch.setattr(simharness.evaluation.check, "check", broken)
    assert main(["check", str(base / "metrics.json"), "--baseline", str(base / "metrics.json")]) == 3
    err = capsys.readouterr().err
    assert "RuntimeError: a bug" in err and "internal error (a bug" in err


# Defect 4: score (and export) check graph.json before trusting it.

def _graph_variant(base, tmp_path, change) -> str:
    doc = json.loads((base / "graph" / "graph.json").read_text())
    doc = change(doc)
    folder = tmp_path / "graph"
    folder.mkdir(exist_ok=True)
    (folder / "graph.json").write_text(json.dumps(doc))
    return str(folder / "graph.json")


def _first(doc, layer):
    return next(n for n in doc["nodes"] if n["layer"] == layer)


def _set(doc, in_layer, **values):
    _first(doc, in_layer).update(values)
    return doc


GRAPH_FAULTS = {
    "no nodes": (lambda d: {k: v for k, v in d.items() if k != "nodes"}, "'nodes' is NoneType; expected a list"),
    "an array": (lambda d: d["nodes"], "holds a JSON list, not a graph object"),
    "NaN position": (lambda d: _set(d, 2, position=[float("nan"), 0.0, 0.0]), "expected 3 finite numbers"),
    "layer 'two'": (lambda d: _set(d, 2, layer="two"), "has layer 'two'; valid layers are 1 (places)"),
    "one-point polygon": (lambda d: _set(d, 3, polygon=[[0.0, 0.0]]), "expected 3 or more finite [x, y] points"),
    "duplicate ids": (lambda d: {**d, "nodes": d["nodes"] + [_first(d, 2)]}, "appears twice"),
    "mesh outside": (lambda d: {**d, "graph": {**d["graph"], "mesh": "../../../etc/passwd"}},
                     "graph.mesh '../../../etc/passwd' must be a path relative to the graph's folder, inside it"),
    "absolute cloud": (lambda d: _set(d, 2, pointcloud="/etc/passwd"), "pointcloud '/etc/passwd'"),
}


@pytest.mark.parametrize("fault", GRAPH_FAULTS)
def test_score_and_export_refuse_a_broken_graph(base, tmp_path, capsys, fault):
    change, message = GRAPH_FAULTS[fault]
    graph = _graph_variant(base, tmp_path, change)
    assert main(["score", "--gt", str(base / "scene" / "scene.json"), "--pred", graph]) == 2
    assert message in error_of(capsys)
    assert main(["export", graph, "--spark", str(tmp_path / "dsg.json")]) == 2
    assert message in error_of(capsys)
    assert not (tmp_path / "dsg.json").exists()


# Defect 5: a damaged baseline stops the check (exit 2) instead of letting metrics pass as "new".

@pytest.mark.parametrize("damage", ["missing", "null", "nan"])
def test_check_refuses_a_baseline_that_stopped_guarding_a_metric(base, tmp_path, capsys, damage):
    doc = json.loads((base / "metrics.json").read_text())
    if damage == "missing":
        del doc["objects"]["recall"]
    else:
        doc["objects"]["recall"] = None if damage == "null" else float("nan")
    (tmp_path / "baseline.json").write_text(json.dumps(doc))
    assert main(["check", str(base / "metrics.json"), "--baseline", str(tmp_path / "baseline.json")]) == 2
    assert "objects.recall" in error_of(capsys)


# Defect 6: LLM failures are counted once, gate the run, and never leak a key.

@pytest.fixture
def key_server(monkeypatch):
    """A prior mock behind an endpoint that wants a key nobody is given: every call is a 401."""
    monkeypatch.setenv("SIMHARNESS_TEST_SERVER_KEY", "right-key")
    monkeypatch.setenv("SIMHARNESS_TEST_WRONG_KEY", "wrong-key")
    with MockLLMServer(PriorLLM(), api_key_env="SIMHARNESS_TEST_SERVER_KEY") as server:
        yield server


def test_a_run_whose_llm_calls_all_fail_exits_1_and_says_so_once(copy, key_server, capsys):
    argv = ["run", *ARGS, "--out", str(copy), "--resume", "--llm", key_server.url, "--llm-model", "m",
            "--llm-api-key-env", "SIMHARNESS_TEST_WRONG_KEY"]
    assert main(argv) == 1
    assert "quality gate failed" in capsys.readouterr().err
    llm = metrics(copy)["llm"]
    assert llm["calls"] > 0 and llm["failed"] == llm["calls"] and llm["failed_share"] == 1.0
    report = (copy / "report.md").read_text()
    assert f"{llm['failed']} of {llm['calls']} LLM calls failed after retries" in report
    assert "**Quality gate failed**" in report
    # The same run with the gate opened passes: the outputs were written either way.
    assert main([*argv, "--max-llm-failures", "1"]) == 0


def test_eval_polling_under_faults_writes_its_report_and_exits_1(key_server, tmp_path, capsys):
    out = tmp_path / "eval"
    assert main(["eval-polling", "--seeds", "1", "--llm", key_server.url, "--llm-model", "m", "--quiet",
                 "--llm-api-key-env", "SIMHARNESS_TEST_WRONG_KEY", "--llm-max-retries", "0", "--out", str(out)]) == 1
    doc = json.loads((out / "results.json").read_text())
    assert doc["failures"]["failed_calls"] == doc["llm"]["calls"] > 0
    assert doc["notes"] and "No room type reached direct accuracy 0.8" in doc["notes"][0]
    report = (out / "report.md").read_text()
    assert f"{doc['llm']['calls']} calls" in report and f"{doc['failures']['failed_calls']} failed" in report
    assert "quality gate failed" in capsys.readouterr().err


def test_an_empty_key_variable_name_means_no_key_and_the_backoff_cap_is_an_option(tmp_path):
    # Every request is rate-limited once with Retry-After 30 s; the cap of 0 s retries at once.
    faults = FaultConfig(p_429=1.0, retry_after_s=30.0, fault_attempts=1)
    with MockLLMServer(PriorLLM(), faults) as server:
        assert main(["eval-polling", "--seeds", "1", "--llm", server.url, "--llm-model", "m", "--quiet",
                     "--llm-api-key-env", "", "--llm-max-backoff-s", "0", "--out", str(tmp_path / "e")]) == 0
        stats = server.stats
    doc = json.loads((tmp_path / "e" / "results.json").read_text())
    assert doc["failures"]["failed_calls"] == 0 and doc["llm"]["calls"] > 0
    assert stats.faults["429"] == stats.ok == doc["llm"]["sent"] > 0


@pytest.mark.parametrize("argv, secret", [
    (["--llm", "openai:gpt-4o-mini", "--llm-api-key-env", "sk-proj-Secret123abc"], "Secret123abc"),
    (["--llm", "http://127.0.0.1:9/v1?api_key=Secret456", "--llm-model", "m", "--llm-api-key-env", ""], "Secret456"),
    (["--llm", "http://127.0.0.1:9/v1?api_key=Secret789"], "Secret789"),
])
def test_a_key_given_by_mistake_is_never_echoed(tmp_path, capsys, argv, secret):
    assert main(["eval-polling", "--seeds", "1", "--quiet", "--out", str(tmp_path / "e"), *argv]) == 2
    err = error_of(capsys)
    assert secret not in err and ("not shown" in err or "needs --llm-model" in err), err


# Defect 7: the smaller ones.

def test_score_refuses_the_dataset_of_another_scene(base, tmp_path, capsys):
    write_scene(generate(preset("tiny", seed=4)), tmp_path / "seed4")
    assert main(["score", "--gt", str(tmp_path / "seed4" / "scene.json"), "--pred", str(base / "graph" / "graph.json"),
                 "--dataset", str(base / "dataset")]) == 2
    assert "was rendered from another scene" in error_of(capsys)
    # Its own scene, read from the dataset's copy, is the one it was rendered from.
    assert main(["score", "--gt", str(base / "dataset" / "scene.json"), "--pred", str(base / "graph" / "graph.json"),
                 "--dataset", str(base / "dataset")]) == 0


def test_an_empty_room_type_in_the_program_is_refused(tmp_path, capsys):
    assert main(["generate", "--program", ",,kitchen,,", "--out", str(tmp_path / "g")]) == 2
    assert "entry 1 is empty" in error_of(capsys)
    assert not (tmp_path / "g").exists()


def test_a_bad_run_setting_is_refused_before_anything_is_written(tmp_path, capsys):
    assert main(["run", *ARGS, "--fps", "-1", "--out", str(tmp_path / "r")]) == 2
    assert "robot fps = -1.0: must be > 0" in error_of(capsys)  # RobotConfig, the field's home, says so
    assert not (tmp_path / "r").exists()


def test_written_files_follow_the_umask(base):
    mask = os.umask(0o022)
    os.umask(mask)
    want = 0o666 & ~mask
    modes = {p.relative_to(base).as_posix(): p.stat().st_mode & 0o777 for p in base.rglob("*") if p.is_file()}
    for rel in ("run.json", "metrics.json", "report.md", "scene/scene.json", "dataset/poses.txt",
                "dataset/rgb/000000.png", "graph/graph.json", "graph/mesh.ply", "graph/timing.json"):
        assert modes[rel] == want, (rel, oct(modes[rel]))
    assert {m for rel, m in modes.items() if rel.startswith("cache/")} == {want}


def test_the_prior_floor_description_is_the_floor_not_the_instruction():
    import prompts

    p = prompts.render("floor_annotate", floor="F0", rooms="kitchen, bedroom")
    answer = PriorLLM().chat(ChatRequest((Message("system", p.system), Message("user", p.user)),
                                         template=p.template))
    assert answer.text == "A floor of the home with kitchen, bedroom."


# A run repeated from the folder it left, and the loop on a scene that `generate` wrote.


def test_a_run_repeats_from_its_run_json_byte_for_byte(base, tmp_path):
    again = tmp_path / "again"
    assert main(["run", "--config", str(base / "run.json"), "--out", str(again), "--quiet"]) == 0
    for name in ("graph/graph.json", "metrics.json", "scene/scene.json", "dataset/poses.txt"):
        assert (again / name).read_bytes() == (base / name).read_bytes(), name
    assert json.loads((again / "run.json").read_text())["config"] == json.loads((base / "run.json").read_text())["config"]


def test_the_loop_runs_on_a_scene_from_generate(base, tmp_path):
    scene = tmp_path / "generated"
    assert main(["generate", "--seed", "3", "--preset", "tiny", "--out", str(scene)]) == 0
    out = tmp_path / "on-scene"
    # No --seed: a scene folder's run takes the seed it was generated from, so this is the run `base` made.
    assert main(["run", "--scene", str(scene), "--size", "96x72", "--quiet", "--out", str(out)]) == 0
    for name in ("scene/scene.json", "scene/scene.glb", "graph/graph.json", "metrics.json"):
        assert (out / name).read_bytes() == (base / name).read_bytes(), name
    state = json.loads((out / "run.json").read_text())
    assert state["config"]["scene"]["folder"] == str(scene) and state["config"]["seed"] == 3
    # Keyed on the scene's files, not on where they are: the same scene elsewhere is the same stage.
    moved = tmp_path / "moved"
    scene.rename(moved)
    assert main(["run", "--scene", str(moved), "--size", "96x72", "--quiet", "--out", str(out), "--resume"]) == 0
    assert json.loads((out / "run.json").read_text())["stages"]["generate"] == state["stages"]["generate"]


def test_build_repeats_the_runs_build_from_its_run_json_or_graph_json(base, tmp_path, capsys):
    built = json.loads((base / "graph" / "graph.json").read_text())
    for record in (base / "run.json", base / "graph" / "graph.json"):
        out = tmp_path / record.name
        # No --segmenter: the file gives it (the run's auto, resolved by its noise: the gt oracle here).
        assert main(["build", str(base / "dataset"), "--config", str(record), "--quiet", "--out", str(out)]) == 0
        again = json.loads((out / "graph.json").read_text())
        # The same graph (the prior LLM's answers included) but where it says the dataset is, from its folder.
        assert again["graph"].pop("dataset") != built["graph"]["dataset"]
        assert again == {**built, "graph": {k: v for k, v in built["graph"].items() if k != "dataset"}}, record.name
    (tmp_path / "bad.json").write_text(json.dumps({"graph": {"schema": "sg_pipeline.graph/1",
                                                             "config": {"segmenter": "gt", "mesh": {"voxel": 1}}}}))
    assert main(["build", str(base / "dataset"), "--config", str(tmp_path / "bad.json"), "--out", str(tmp_path / "x")]) == 2
    assert "bad.json: unknown key 'graph.config.mesh.voxel'. Did you mean 'voxel_size'?" in error_of(capsys)
