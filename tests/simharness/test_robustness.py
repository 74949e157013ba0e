"""Bad inputs, reruns, faults and unbounded work: what a new user tries, each with its documented outcome.

Exit code 0 success, 1 a failed quality gate, 2 bad input with a message naming it (never a
traceback). The inputs are the session's tiny run (`run64`: 3 rooms at 64x48) or copies of it.
"""

import json
import os
import shutil
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from PIL import Image

from simharness.cli import main
from simharness.llm.mock_server import MockLLMServer
from simharness.llm.mocks import PriorLLM
from tests.simharness.helpers import error_of, held_lock

pytestmark = pytest.mark.heavy  # scheduled first (tests/conftest.py): workers finish together


def build_args(run64, out) -> list[str]:
    return ["build", str(run64 / "dataset"), "--segmenter", "gt", "--quiet", "--out", str(out)]


# A second build into one folder: refused, resumed with the same settings, or cleared; never mixed.

def test_a_second_build_into_a_folder_is_refused_resumed_or_cleared(run64, tmp_path, capsys):
    out = tmp_path / "g"
    assert main(build_args(run64, out)) == 0
    objects = sorted(p.name for p in (out / "objects").iterdir())
    assert main(build_args(run64, out) + ["--objects.min-detection-rate", "0.9"]) == 2
    assert "holds an earlier build (build.json); give --resume" in error_of(capsys)
    assert main(build_args(run64, out) + ["--objects.min-detection-rate", "0.9", "--resume"]) == 2
    assert "holds an earlier output with other settings (build.json)" in error_of(capsys)
    (out / "objects" / "O999.ply").write_text("stale")
    (out / "cache").mkdir(exist_ok=True)  # the prior's answers (a build's LLM is a run's, unless --llm none)
    (out / "cache" / "kept.json").write_text("{}")
    assert main(build_args(run64, out) + ["--resume"]) == 0  # same settings: built again, the answers kept
    assert sorted(p.name for p in (out / "objects").iterdir()) == objects
    assert (out / "cache" / "kept.json").exists()
    assert main(build_args(run64, out) + ["--objects.min-detection-rate", "0.9", "--force"]) == 0
    graph = json.loads((out / "graph.json").read_text())
    nodes = sorted(f"{n['id']}.ply" for n in graph["nodes"] if n["layer"] == 2)
    assert sorted(p.name for p in (out / "objects").iterdir()) == nodes and len(nodes) < len(objects)
    assert not (out / "cache" / "kept.json").exists() and (out / "free_space.npz").exists()
    other = tmp_path / "notes"
    other.mkdir()
    (other / "mine.txt").write_text("mine")
    assert main(build_args(run64, other)) == 2
    assert "not empty and holds no build.json" in error_of(capsys)


def test_a_build_is_refused_while_another_process_writes_into_its_folder(run64, tmp_path, capsys):
    out = tmp_path / "g"
    with held_lock(out):
        assert main(build_args(run64, out)) == 2
        assert "another simharness process is writing into it" in error_of(capsys)
    assert not (out / "graph.json").exists()


# Every LLM gate: build and eval-queries exit 1 when their calls fail, as run and eval-polling do.

@pytest.fixture
def key_server(monkeypatch):
    """A prior mock behind an endpoint that wants a key nobody is given: every call is a 401."""
    monkeypatch.setenv("SIMHARNESS_TEST_SERVER_KEY", "right-key")
    monkeypatch.setenv("SIMHARNESS_TEST_WRONG_KEY", "wrong-key")
    with MockLLMServer(PriorLLM(), api_key_env="SIMHARNESS_TEST_SERVER_KEY") as server:
        yield ["--llm", server.url, "--llm-model", "m", "--llm-api-key-env", "SIMHARNESS_TEST_WRONG_KEY",
               "--llm-max-retries", "0"]


def test_build_and_eval_queries_exit_1_when_their_llm_calls_fail(run64, tmp_path, key_server, capsys):
    assert main(build_args(run64, tmp_path / "g") + key_server) == 1
    captured = capsys.readouterr()
    assert "quality gate failed" in captured.err and "failed after retries (100%)" in captured.err
    assert (tmp_path / "g" / "graph.json").exists()  # the outputs are written all the same
    assert main(build_args(run64, tmp_path / "g") + key_server + ["--resume", "--max-llm-failures", "1"]) == 0
    argv = ["eval-queries", "--scene", str(run64 / "scene"), "--quiet", "--variants", "full", "--per-type", "1",
            "--out", str(tmp_path / "q"), *key_server]
    assert main(argv) == 1
    assert "eval-queries: quality gate failed" in capsys.readouterr().err
    doc = json.loads((tmp_path / "q" / "results.json").read_text())
    assert doc["llm"]["failed"] == doc["llm"]["calls"] > 0 and doc["llm"]["failed_share"] == 1.0
    assert main([*argv, "--max-llm-failures", "1"]) == 0


# Options: an empty output path, and flags that contradict each other.

@pytest.mark.parametrize("command", [
    ["build", "DATASET", "--segmenter", "gt"], ["run", "--seed", "3"], ["export-dataset", "DATASET", "--format", "tum"],
    ["render", "--seed", "3"], ["generate", "--seed", "3"], ["eval-polling", "--seeds", "1", "--llm", "prior"],
    ["eval-tasks", "--seeds", "1"]])
def test_an_empty_output_path_is_refused(run64, tmp_path, monkeypatch, capsys, command):
    monkeypatch.chdir(tmp_path)
    argv = [str(run64 / "dataset") if a == "DATASET" else a for a in command]
    with pytest.raises(SystemExit) as e:
        main([*argv, "--out", ""])
    assert e.value.code == 2
    assert "argument --out: '' is an empty path" in error_of(capsys)
    assert list(tmp_path.iterdir()) == []


def test_eval_tasks_refuses_a_bad_search_model_before_its_record(tmp_path, capsys):
    # A record written first would refuse the corrected rerun as one of other settings.
    out = tmp_path / "t"
    assert main(["eval-tasks", "--seeds", "1", "--llm", "bogus", "--out", str(out)]) == 2
    assert "unknown LLM backend 'bogus'" in error_of(capsys)
    assert not (out / "eval-tasks.json").exists()
    with pytest.raises(SystemExit) as e:
        main(["eval-tasks", "--seeds", "1", "--cache", "", "--out", str(out)])
    assert e.value.code == 2 and "argument --cache: '' is an empty path" in error_of(capsys)


def test_resume_with_force_is_refused(tmp_path, capsys):
    assert main(["run", "--seed", "3", "--out", str(tmp_path / "r"), "--resume", "--force"]) == 2
    assert "--resume and --force contradict each other" in error_of(capsys)
    assert not (tmp_path / "r").exists()


# Bounds: every option that scales work is checked before any work, the valid range in the message.

GRAPH, SCENE, DATASET = "RUN/graph/graph.json", "RUN/scene", "RUN/dataset"
BOUNDS = [
    (["score", "--gt", SCENE, "--pred", GRAPH, "--room-cell", "0"], "score room_cell = 0.0: must be a number in [0.01, 1] m"),
    (["score", "--gt", SCENE, "--pred", GRAPH, "--room-cell", "1e-5"], "score room_cell = 1e-05: must be a number in [0.01, 1]"),
    (["score", "--gt", SCENE, "--pred", GRAPH, "--match-radius", "-1"], "score match_radius = -1.0: must be a number in (0, 10] m"),
    (["score", "--gt", SCENE, "--pred", GRAPH, "--min-frames", "-1", "--dataset", DATASET],
     "score min_frames = -1: must be an integer in [1, 1000000]"),
    (["render", "--scene", SCENE, "--quiet", "--fps", "1e9", "--out", "OUT"],
     "robot fps = 1000000000.0: must be in [0.01, 60] frames per second"),
    (["render", "--scene", SCENE, "--quiet", "--robot-speed", "1e-9", "--out", "OUT"],
     "the robot must move at least 1 mm between frames"),
    (["eval-polling", "--seeds", "1", "--llm", "prior", "--concurrency", "0", "--out", "OUT"],
     "concurrency = 0: must be an integer in [1, 256]"),
    (["eval-polling", "--seeds", "1", "--llm", "prior", "--temperature", "-1", "--out", "OUT"],
     "temperature = -1.0: must be a number in [0, 2]"),
    (["eval-polling", "--seeds", "1", "--llm", "prior", "--llm-timeout-s", "-1", "--out", "OUT"],
     "llm timeout_s = -1.0: must be a number in (0, 3600] seconds"),
    (["eval-queries", "--scene", SCENE, "--llm", "prior", "--max-steps", "0", "--out", "OUT"],
     "max_steps = 0: must be an integer in [1, 100]"),
    (["build", DATASET, "--segmenter", "gt", "--annotation.polling.concurrency", "0", "--out", "OUT"],
     "polling concurrency = 0: must be in [1, 256]"),
    (["build", DATASET, "--segmenter", "gt", "--rooms.level-step", "1e-9", "--out", "OUT"],
     "RoomsConfig.level_step = 1e-09: must be in [0.005, 1] metres"),
    (["build", DATASET, "--segmenter", "gt", "--places.resolution", "1e9", "--out", "OUT"],
     "PlacesConfig.resolution = 1000000000.0: must be None or a number of metres in (0, 1]"),
    (["build", DATASET, "--segmenter", "gt", "--mesh.voxel-size", "1e-4", "--out", "OUT"],
     "MeshConfig.voxel_size = 0.0001: must be in [0.01, 1] m"),
    # A check across two configs runs before the TSDF stage, not after it.
    (["build", DATASET, "--segmenter", "gt", "--places.resolution", "0.07", "--out", "OUT"],
     "PlacesConfig.resolution = 0.07: must be an integer multiple of the voxel size 0.05"),
    (["run", "--seed", "3", "--preset", "tiny", "--places.resolution", "0.07", "--out", "OUT"],
     "PlacesConfig.resolution = 0.07: must be an integer multiple of the voxel size 0.05"),
    (["run", "--seed", "3", "--preset", "tiny", "--threads", "0", "--out", "OUT"],
     "threads = 0: must be an integer in [1, 64]"),
    (["run", "--seed", "3", "--preset", "tiny", "--threads", "999", "--out", "OUT"],
     "threads = 999: must be an integer in [1, 64]"),
    (["explore", "--seed", "3", "--preset", "tiny", "--threads", "65", "--out", "OUT"],
     "threads = 65: must be an integer in [1, 64]"),
    (["eval-tasks", "--seeds", "1", "--size", "100000x100000", "--out", "OUT"],
     "intrinsics width = 100000: must be an integer in [8, 8192]"),
    (["eval-tasks", "--seeds", "1", "--max-steps", "1000000000", "--out", "OUT"],
     "episodes max_steps = 1000000000: must be an integer in [1, 100000]"),
    (["eval-tasks", "--seeds", "1", "--per-type", "100000000", "--out", "OUT"],
     "episodes per_type = 100000000: must be an integer in [1, 1000]"),
    (["eval-tasks", "--seeds", "1", "--success-distance", "-1", "--out", "OUT"],
     "episodes success_distance = -1.0: must be a number in (0, 100] m"),
    (["eval-tasks", "--seeds", "1", "--temperature", "-1", "--out", "OUT"],
     "temperature = -1.0: must be a number in [0, 2]"),
    (["eval-tasks", "--seeds", "1", "--max-search-steps", "0", "--out", "OUT"],
     "max_search_steps = 0: must be an integer in [1, 100]"),
]


@pytest.mark.parametrize("argv, message", BOUNDS, ids=[f"{a[0]} {m.split(':')[0]}" for a, m in BOUNDS])
def test_an_option_out_of_bounds_is_refused_before_any_work(run64, tmp_path, capsys, argv, message):
    argv = [a.replace("RUN", str(run64)).replace("OUT", str(tmp_path / "out")) for a in argv]
    assert main(argv) == 2
    assert message in error_of(capsys)
    assert not (tmp_path / "out").exists()


def test_a_damaged_metrics_file_a_render_record_and_depth_in_other_units_are_refused(run64, tmp_path, capsys):
    doc = json.loads((run64 / "metrics.json").read_text())
    doc["objects"]["recall"] = 5.0
    (tmp_path / "m.json").write_text(json.dumps(doc))
    assert main(["check", str(tmp_path / "m.json"), "--baseline", str(run64 / "metrics.json")]) == 2
    assert "metrics objects.recall = 5.0: out of its range [0, 1], so the file is damaged" in error_of(capsys)
    data = tmp_path / "dataset"
    shutil.copytree(run64 / "dataset", data)
    (data / "render.json").write_text("[1, 2]")
    score = ["score", "--gt", str(run64 / "scene"), "--pred", str(run64 / "graph" / "graph.json"), "--dataset", str(data)]
    assert main(score) == 2
    assert "render.json holds a JSON list, not the render record" in error_of(capsys)
    assert main(["render", "--scene", str(run64 / "scene"), "--size", "64x48", "--quiet", "--out", str(data)]) == 2
    assert "its render.json is damaged (not a render record)" in error_of(capsys)
    shutil.copy(run64 / "dataset" / "render.json", data / "render.json")
    for path in (data / "depth").iterdir():  # millimetres written as centimetres
        Image.fromarray((np.asarray(Image.open(path)) // 10).astype(np.uint16)).save(path)
    assert main(["build", str(data), "--segmenter", "gt", "--quiet", "--out", str(tmp_path / "g")]) == 2
    assert "of its valid depths lie nearer than the camera's minimum range 0.25 m" in error_of(capsys)


# Faults in files: a corrupt recording is named, a corrupt cache entry is a miss, unbounded reads are refused.

def test_a_corrupt_replay_line_is_named_and_a_corrupt_cache_entry_is_a_miss(tmp_path, capsys):
    study = ["eval-polling", "--seeds", "1", "--quiet"]
    assert main([*study, "--llm", "prior", "--record", str(tmp_path / "rec.jsonl"), "--out", str(tmp_path / "e")]) == 0
    before = json.loads((tmp_path / "e" / "results.json").read_text())
    lines = (tmp_path / "rec.jsonl").read_text().splitlines()
    (tmp_path / "bad.jsonl").write_text("\n".join([lines[0], "[1, 2]", *lines[2:]]) + "\n")
    assert main([*study, "--llm", f"replay:{tmp_path / 'bad.jsonl'}", "--no-cache", "--out", str(tmp_path / "r")]) == 2
    assert f"{tmp_path / 'bad.jsonl'}:2: not a recorded answer" in error_of(capsys)
    entries = sorted((tmp_path / "e" / "cache").rglob("*.json"))
    entries[0].write_text("[1]")
    entries[1].write_bytes(b"\xff\xfe")
    entries[2].unlink()
    entries[2].symlink_to("/dev/zero")
    capsys.readouterr()
    assert main([*study, "--llm", "prior", "--out", str(tmp_path / "e")]) == 0
    assert "sent: 3" in capsys.readouterr().out  # the three damaged entries were asked again
    after = json.loads((tmp_path / "e" / "results.json").read_text())
    assert after["table"] == before["table"] and json.loads(entries[0].read_text())["text"]


def test_a_file_that_is_a_device_is_refused_without_reading_it(run64, tmp_path, capsys):
    data = tmp_path / "dataset"
    shutil.copytree(run64 / "dataset", data)
    (data / "depth" / "000004.png").unlink()
    (data / "depth" / "000004.png").symlink_to("/dev/zero")  # read until MemoryError before
    assert main(["build", str(data), "--segmenter", "gt", "--quiet", "--out", str(tmp_path / "g")]) == 2
    assert "frame file depth/000004.png: is a device, pipe or socket, not a regular file" in error_of(capsys)
    (tmp_path / "graph.json").symlink_to("/dev/zero")
    assert main(["score", "--gt", str(run64 / "scene"), "--pred", str(tmp_path / "graph.json")]) == 2
    assert "is a device, pipe or socket, not a regular file" in error_of(capsys)


# Messages say what is wrong; no banner or warning leaks; a full disk names the file.

def test_messages_name_what_is_wrong(run64, tmp_path, capsys):
    score = ["score", "--gt", str(run64 / "scene"), "--pred"]
    assert main([*score, str(run64 / "graph")]) == 2
    assert "is a folder; give the prediction file (it holds graph.json: give that)" in error_of(capsys)
    text = (run64 / "graph" / "graph.json").read_bytes()
    (tmp_path / "cut.json").write_bytes(text[:len(text) // 2])
    assert main([*score, str(tmp_path / "cut.json")]) == 2
    err = error_of(capsys)
    assert "cut.json is not JSON" in err and "Spark-DSG" not in err
    doc = json.loads(text)
    next(n for n in doc["nodes"] if n["layer"] == 2)["position"] = [1e308, 1e308, 1e308]
    (tmp_path / "huge.json").write_text(json.dumps(doc))
    assert main([*score, str(tmp_path / "huge.json")]) == 2
    err = error_of(capsys)
    assert "expected 3 finite numbers [x, y, z] (m, within +-1e+06)" in err and "Warning" not in err
    doc = json.loads(text)  # a room's labels of one prompt variant that are no object (the fuzz found it)
    next(n for n in doc["nodes"] if n["layer"] == 3)["by_cues"] = {"objects": None}
    shutil.copytree(run64 / "graph", tmp_path / "g")  # with its objects/: the scoring gets that far
    (tmp_path / "g" / "cues.json").write_text(json.dumps(doc))
    assert main([*score, str(tmp_path / "g" / "cues.json")]) == 2
    assert "has by_cues.objects None; expected an object of polled_label, direct_label and votes" in error_of(capsys)


def test_a_full_disk_names_the_file_and_no_command_prints_the_pybullet_banner(tmp_path):
    # A file-size limit makes the kernel fail the write as a full disk does, in a real process.
    limited = textwrap.dedent("""
        import resource, signal, sys
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (100_000, 100_000))
        from simharness.cli import main
        sys.exit(main(sys.argv[1:]))
        """)
    out = tmp_path / "g"
    proc = subprocess.run([sys.executable, "-c", limited, "generate", "--seed", "1", "--preset", "tiny", "--out",
                           str(out)], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.strip().splitlines()[-1] == f"simharness generate: error: {out / 'scene.glb'}: File too large"
    assert "pybullet build time" not in proc.stdout + proc.stderr
    proc = subprocess.run([sys.executable, "-m", "simharness.cli", "render", "--scene", str(tmp_path / "none"),
                           "--renderer", "tiny", "--out", str(tmp_path / "d")], capture_output=True, text=True)
    assert proc.returncode == 2 and "pybullet build time" not in proc.stdout + proc.stderr
    from sensors.quiet import import_pybullet

    assert import_pybullet().__name__ == "pybullet"


# Partial and stale outputs: nothing a failed command leaves blocks its corrected rerun.

def test_a_failed_export_or_render_leaves_nothing_that_blocks_the_rerun(run64, tmp_path, capsys, monkeypatch):
    data = tmp_path / "dataset"
    shutil.copytree(run64 / "dataset", data)
    frame = data / "rgb" / "000010.png"
    frame.write_bytes(frame.read_bytes()[:100])
    out = tmp_path / "export"
    assert main(["export-dataset", str(data), "--format", "hydra", "--out", str(out)]) == 2
    assert "rgb/000010.png is not a readable PNG" in error_of(capsys)
    assert list(out.iterdir()) == []  # frames 0-9 were written before; they are gone
    assert main(["export-dataset", str(run64 / "dataset"), "--format", "hydra", "--out", str(out)]) == 0
    import simharness.sim.render_dataset as render_dataset
    from sensors.errors import RendererUnavailable

    def no_renderer(*args, **kwargs):
        raise RendererUnavailable("no GL here")

    render = ["render", "--scene", str(run64 / "scene"), "--size", "64x48", "--fps", "0.5", "--quiet",
              "--out", str(tmp_path / "render")]
    with monkeypatch.context() as m:
        m.setattr(render_dataset, "make_renderer", no_renderer)
        assert main(render) == 2  # fails before its first frame, its partial marker left
    assert "no GL here" in error_of(capsys)
    assert main([*render, "--noise", "drift"]) == 0  # corrected, with other settings: not refused
    assert json.loads((tmp_path / "render" / "render.json").read_text())["noise"] == "drift"


def test_generate_leaves_no_map_of_another_seed(tmp_path):
    assert main(["generate", "--seed", "1", "--preset", "tiny", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "map.png").exists()
    assert main(["generate", "--seed", "2", "--preset", "tiny", "--no-map", "--out", str(tmp_path)]) == 0
    assert not (tmp_path / "map.png").exists()
    assert json.loads((tmp_path / "scene.json").read_text())["seed"] == 2


def test_a_manifest_item_outside_its_suite_is_refused(tmp_path):
    from simharness.errors import UsageError
    from simharness.suites.manifest import ItemRecord, TreeDigest, read_manifest, write_manifest

    digest = TreeDigest("0" * 64, 1, 10, {"scene": 10})
    write_manifest(tmp_path, {7: ItemRecord("seed-0007", 7, "done", {}, {}, digest)})
    assert read_manifest(tmp_path)[7].item == "seed-0007"
    write_manifest(tmp_path, {7: ItemRecord("../elsewhere", 7, "done", {}, {}, digest)})
    with pytest.raises(UsageError, match=r"line 1 is no manifest record \(item '../elsewhere' is not the folder of "
                                         r"seed 7, 'seed-0007'\)"):
        read_manifest(tmp_path)


# Determinism: the same inputs give the same bytes.

def test_generate_stats_json_does_not_depend_on_the_hash_seed():
    code = ("from scenes.stats import total_variation; p = {f'type{i}': 1 / (i + 3) for i in range(40)}; "
            "q = {f'type{i}': 1 / (i + 7) for i in range(10, 45)}; print(repr(total_variation(p, q)))")
    runs = {subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                           env={**os.environ, "PYTHONHASHSEED": str(h)}).stdout for h in range(4)}
    assert len(runs) == 1, runs  # a set's order, and so the float sum over it, followed the hash seed


def test_eval_polling_results_hold_no_seconds(tmp_path):
    argv = ["eval-polling", "--seeds", "1", "--llm", "prior", "--no-cache", "--quiet", "--out"]
    assert main([*argv, str(tmp_path / "a")]) == 0 and main([*argv, str(tmp_path / "b")]) == 0
    a, b = ((tmp_path / k / "results.json").read_bytes() for k in "ab")
    assert a == b and b"seconds" not in a
    assert json.loads((tmp_path / "a" / "timing.json").read_text())["seconds"] > 0
