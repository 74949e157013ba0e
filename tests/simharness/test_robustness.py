"""Bad inputs, reruns, faults and unbounded work: what a new user tries, each with its documented outcome.

Exit code 0 success, 1 a failed quality gate, 2 bad input with a message naming it (never a
traceback). The inputs are the session's tiny run (`run64`: 3 rooms at 64x48) or copies of it.
"""

import json
import shutil
import subprocess
import sys
import textwrap

import pytest

from simharness.cli import main
from simharness.llm.mock_server import MockLLMServer
from simharness.llm.mocks import PriorLLM


def error_of(capsys) -> str:
    """stderr of the last command, checked to be a message, not a traceback."""
    err = capsys.readouterr().err
    assert "Traceback" not in err and err.strip(), err
    return err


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
    (out / "cache").mkdir()
    (out / "cache" / "kept.json").write_text("{}")
    assert main(build_args(run64, out) + ["--resume"]) == 0  # same settings: built again, the answers kept
    assert sorted(p.name for p in (out / "objects").iterdir()) == objects
    assert (out / "cache" / "kept.json").exists()
    assert main(build_args(run64, out) + ["--objects.min-detection-rate", "0.9", "--force"]) == 0
    graph = json.loads((out / "graph.json").read_text())
    nodes = sorted(f"{n['id']}.ply" for n in graph["nodes"] if n["layer"] == 2)
    assert sorted(p.name for p in (out / "objects").iterdir()) == nodes and len(nodes) < len(objects)
    assert not (out / "cache").exists()
    other = tmp_path / "notes"
    other.mkdir()
    (other / "mine.txt").write_text("mine")
    assert main(build_args(run64, other)) == 2
    assert "not empty and holds no build.json" in error_of(capsys)


def test_a_build_is_refused_while_another_process_writes_into_its_folder(run64, tmp_path, capsys):
    out = tmp_path / "g"
    holder = subprocess.Popen([sys.executable, "-c", textwrap.dedent(f"""
        import sys
        from simharness.outdir import locked
        with locked({str(out)!r}):
            print("locked", flush=True)
            sys.stdin.readline()
        """)], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "locked"
        assert main(build_args(run64, out)) == 2
        assert "another simharness process is writing into it" in error_of(capsys)
    finally:
        holder.communicate("\n", timeout=60)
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
    ["render", "--seed", "3"], ["generate", "--seed", "3"], ["eval-polling", "--seeds", "1", "--llm", "prior"]])
def test_an_empty_output_path_is_refused(run64, tmp_path, monkeypatch, capsys, command):
    monkeypatch.chdir(tmp_path)
    argv = [str(run64 / "dataset") if a == "DATASET" else a for a in command]
    with pytest.raises(SystemExit) as e:
        main([*argv, "--out", ""])
    assert e.value.code == 2
    assert "argument --out: '' is an empty path" in error_of(capsys)
    assert list(tmp_path.iterdir()) == []


def test_resume_with_force_is_refused(tmp_path, capsys):
    assert main(["run", "--seed", "3", "--out", str(tmp_path / "r"), "--resume", "--force"]) == 2
    assert "--resume and --force contradict each other" in error_of(capsys)
    assert not (tmp_path / "r").exists()
