"""The task study in a run (`run --tasks`, guarded by `check`) and on a graph built before
(`eval-tasks --graph`), and the command's bad input."""

import json

import pytest

from simharness.cli import main

pytestmark = pytest.mark.heavy  # scheduled first (tests/conftest.py): workers finish together

TINY = ["--seed", "2", "--preset", "tiny", "--size", "96x72", "--fps", "0.5", "--quiet"]


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("trun")
    assert main(["run", *TINY, "--tasks", "--out", str(out)]) == 0
    return out


def test_a_run_with_tasks_scores_every_arm_and_check_guards_them(tiny_run, tmp_path, capsys):
    m = json.loads((tiny_run / "metrics.json").read_text())
    t = m["tasks"]
    assert t["arm"] == "built-graph/built-map/prior" and t["episodes"] >= 10
    assert set(t["arms"]) == {f"{a}/{llm}" for a in ("gt-graph/oracle-map", "gt-graph/built-map",
                                                     "built-graph/built-map") for llm in ("prior", "oracle")}
    assert 0.0 <= t["spl"] <= t["success"] <= 1.0 and t["success_oracle"] >= t["success"]
    assert (tiny_run / "graph" / "free_space.npz").exists()
    assert "## Tasks executed by the robot" in (tiny_run / "report.md").read_text()
    base = tmp_path / "base.json"
    better = json.loads(json.dumps(m))
    better["tasks"]["spl"] = min(1.0, t["spl"] + 0.1)
    base.write_text(json.dumps(better))
    capsys.readouterr()
    assert main(["check", str(tiny_run / "metrics.json"), "--baseline", str(base)]) == 1
    assert "tasks.spl" in capsys.readouterr().out
    base.write_text(json.dumps(m))
    assert main(["check", str(tiny_run / "metrics.json"), "--baseline", str(base)]) == 0


def test_eval_tasks_on_a_graph_built_before(tiny_run, tmp_path, capsys):
    out = tmp_path / "et"
    args = ["eval-tasks", "--graph", str(tiny_run / "graph"), "--per-type", "1", "--no-oracle", "--out", str(out),
            "--quiet"]
    assert main(args) == 0
    doc = json.loads((out / "results.json").read_text())
    assert list(doc["arms"]) == ["gt-graph/oracle-map/prior", "gt-graph/built-map/prior",
                                 "built-graph/built-map/prior"]
    rows = [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines()]
    assert len(rows) == 3 * doc["episodes"] and {"spl", "soft_spl", "failure", "geodesic"} <= set(rows[0])
    assert "built-graph/built-map/prior: success" in capsys.readouterr().out
    assert main(args) == 0  # the same settings again: it goes on with the folder
    capsys.readouterr()
    assert main([*args[:-3], "--per-type", "2", "--out", str(out), "--quiet"]) == 2
    assert "holds an earlier output with other settings" in capsys.readouterr().err


@pytest.mark.parametrize(("argv", "message"), [
    (["--seeds", "1", "--graph", "G"], "give exactly one of --seeds RANGE"),
    (["--seeds", "1", "--scene", "S"], "--scene goes with --graph"),
    (["--graph", "NOWHERE"], "no graph.json there"),
    (["--seeds", "1", "--arms", "gt-graph/gt-map"], "'gt-graph/gt-map' is no arm; known: gt-graph/oracle-map"),
    (["--seeds", "1", "--threads", "0"], "threads = 0: must be in [1, 64]"),
])
def test_bad_input_is_named(argv, message, tmp_path, capsys):
    argv = [str(tmp_path / a) if a in ("G", "S", "NOWHERE") else a for a in argv]
    assert main(["eval-tasks", *argv, "--out", str(tmp_path / "o"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


def test_eval_tasks_on_another_pipelines_graph_imported_first(tiny_run, tmp_path):
    """A Spark-DSG export of the run's graph, with the free-space map beside it, imported and acted on."""
    import shutil

    theirs = tmp_path / "theirs"
    theirs.mkdir()
    assert main(["export", str(tiny_run / "graph" / "graph.json"), "--spark", str(theirs / "dsg.json")]) == 0
    out = tmp_path / "et"
    args = ["eval-tasks", "--graph", str(theirs / "dsg.json"), "--graph-format", "spark", "--scene",
            str(tiny_run / "scene"), "--per-type", "1", "--no-oracle", "--out", str(out), "--quiet"]
    assert main(args) == 0
    assert list(json.loads((out / "results.json").read_text())["arms"]) == ["gt-graph/oracle-map/prior"]
    shutil.copyfile(tiny_run / "graph" / "free_space.npz", theirs / "free_space.npz")
    assert main([*args, "--force"]) == 0
    doc = json.loads((out / "results.json").read_text())
    assert list(doc["arms"]) == ["gt-graph/oracle-map/prior", "gt-graph/built-map/prior", "built-graph/built-map/prior"]
    assert (out / "imported" / "graph.json").exists()


def test_eval_tasks_composes_the_apartment_and_repeats_itself_from_its_results(tmp_path, capsys):
    """The apartment options and --config: results.json records the composed settings, and a rerun from
    them (on another thread count) gives the same bytes; an option given on top changes what it says."""
    first = tmp_path / "a"
    argv = ["eval-tasks", "--seeds", "3", "--preset", "tiny", "--clutter", "0.2", "--arms", "gt-graph/oracle-map",
            "--no-oracle", "--per-type", "1", "--quiet"]
    assert main([*argv, "--out", str(first)]) == 0
    doc = json.loads((first / "results.json").read_text())
    s = doc["settings"]
    assert s["schema"] == "simharness.eval-tasks-settings/2" and s["seeds"] == "3" and s["llm"] == "prior"
    assert s["apartment"]["spec"]["floors"] == 1 and s["apartment"]["spec"]["clutter"] == 0.2
    assert s["study"]["arms"] == ["gt-graph/oracle-map"] and s["study"]["episodes"]["per_type"] == 1
    assert "threads" not in s["study"]
    again = tmp_path / "b"
    assert main(["eval-tasks", "--config", str(first / "results.json"), "--threads", "2", "--quiet",
                 "--out", str(again)]) == 0
    for name in ("results.json", "episodes.jsonl"):
        assert (again / name).read_bytes() == (first / name).read_bytes()
    other = tmp_path / "c"
    assert main(["eval-tasks", "--config", str(first / "eval-tasks.json"), "--clutter", "0.5", "--quiet",
                 "--out", str(other)]) == 0
    s2 = json.loads((other / "results.json").read_text())["settings"]
    assert s2["apartment"]["spec"]["clutter"] == 0.5 and s2["apartment"]["spec"]["floors"] == 1
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"seeds": "3", "stairs": 2}))
    capsys.readouterr()
    assert main(["eval-tasks", "--config", str(bad), "--out", str(tmp_path / "d"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "unknown key 'stairs'" in err and "Traceback" not in err
