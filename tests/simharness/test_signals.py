"""Ctrl-C, SIGTERM and SIGKILL sent to a real `simharness run` process: it exits 128 + the signal
without a traceback, at any stage and during its start-up imports, and the folder it leaves resumes
to the bytes of a run that was never stopped (the session's `run64`, made with the same settings)."""

import json
import os
import signal
import subprocess
import sys
import time

import pytest

from simharness.cli import main

pytestmark = pytest.mark.heavy  # scheduled first (tests/conftest.py): workers finish together

ARGS = ["run", "--seed", "3", "--preset", "tiny", "--size", "64x48", "--fps", "0.5", "--llm", "none", "--quiet"]


def start(out, *more):
    return subprocess.Popen([sys.executable, "-m", "simharness.cli", *ARGS, "--out", str(out), *more],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def wait_for(proc, path, timeout=120.0, done=None):
    """Wait until `path` exists (the run has reached a stage), and `done(path)` where given, failing if
    the run ends first."""
    end = time.monotonic() + timeout
    while not (path.exists() and (done is None or done(path))):
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < end, f"{path} did not appear"
        time.sleep(0.01)


def _stages(run_json) -> dict:
    return json.loads(run_json.read_text()).get("stages", {})  # written atomically: never read half-way


def stopped(proc, sig) -> str:
    """Send `sig`; the stderr of the run, checked to end with one message and no traceback."""
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=120)
    name = signal.Signals(sig).name
    assert proc.returncode == 128 + sig, (proc.returncode, err[-2000:])
    assert "Traceback" not in err and f"interrupted ({name}): what it finished is kept" in err, err[-2000:]
    return err


def assert_resumes_to(out, run64):
    assert main([*ARGS, "--out", str(out), "--resume"]) == 0
    for rel in ("metrics.json", "graph/graph.json", "dataset/poses.txt", "scene/scene.json"):
        assert (out / rel).read_bytes() == (run64 / rel).read_bytes(), rel


def test_ctrl_c_during_the_start_up_imports_exits_130_without_a_traceback(tmp_path):
    proc = start(tmp_path / "r")
    time.sleep(0.3)  # after the interpreter's own start, amid the ~2 s of imports (trimesh's swallowed it)
    err = stopped(proc, signal.SIGINT)
    assert err.strip().splitlines()[-1].startswith("simharness")


def test_a_run_killed_in_generate_then_stopped_in_render_resumes(tmp_path, run64):
    out = tmp_path / "r"
    proc = start(out)
    wait_for(proc, out / "run.json")  # written before the first stage starts: generate is running
    os.kill(proc.pid, signal.SIGKILL)
    proc.communicate(timeout=60)
    assert not (out / "scene" / "map.png").exists()
    proc = start(out, "--resume")  # a folder killed in its first stage is a run that resumes
    wait_for(proc, out / "dataset" / "rgb" / "000002.png")
    stopped(proc, signal.SIGTERM)
    assert not (out / ".simharness.lock").exists() and not (out / "dataset" / "render.json").exists()
    assert_resumes_to(out, run64)


def test_a_run_stopped_in_its_build_exits_130_and_resumes(tmp_path, run64):
    out = tmp_path / "r"
    proc = start(out)
    # The render is done (recorded in run.json), the build alongside it goes on.
    wait_for(proc, out / "run.json", done=lambda p: "render" in _stages(p))
    stopped(proc, signal.SIGINT)
    assert sorted(_stages(out / "run.json")) == ["generate", "render"]
    assert_resumes_to(out, run64)
