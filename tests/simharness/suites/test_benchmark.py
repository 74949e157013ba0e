"""`simharness benchmark`: the same bytes on the local pool and on Ray, resumable after a kill,
failed items reported while the others finish, and bad input refused before any work.

Items are tiny-preset apartments (one floor, three rooms) rendered at 64x48 and 0.2 frames/s (about
20 frames), so that twenty of them on two executors fit the test budget: what an executor does with
an item (build it, seal it, record it) does not depend on the apartment's size.
"""

import hashlib
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from simharness.cli import main
from simharness.suites.executors import EXECUTORS, make_executor
from simharness.suites.manifest import read_manifest, seal, verify

pytestmark = pytest.mark.heavy  # scheduled first (tests/conftest.py): workers finish together

ITEM_ARGS = ["--preset", "tiny", "--size", "64x48", "--fps", "0.2", "--quiet"]
SEEDS = range(1, 21)


def _benchmark(*args: str) -> list[str]:
    return [sys.executable, "-m", "simharness.cli", "benchmark", *args]


def _done(out: Path) -> dict[int, str]:
    """Seed -> tree hash of the items the manifest records as done (an unreadable manifest: none yet)."""
    try:
        return {s: r.digest.tree_sha256 for s, r in read_manifest(out).items() if r.status == "done"}
    except Exception:  # noqa: BLE001 - read while the writer replaces it
        return {}


def _files(item: Path) -> dict[str, bytes]:
    return {p.relative_to(item).as_posix(): p.read_bytes() for p in sorted(item.rglob("*")) if p.is_file()}


def test_verify_catches_one_changed_byte(tmp_path):
    (tmp_path / "a").mkdir()
    (tmp_path / "a" / "x.bin").write_bytes(bytes(range(256)))
    (tmp_path / "y.txt").write_text("seed 7\n")
    digest = seal(tmp_path)
    assert (digest.files, digest.bytes, digest.sizes) == (2, 263, {"a": 256, "y.txt": 7})
    line = hashlib.sha256(b"seed 7\n").hexdigest() + "  y.txt"
    assert (tmp_path / "SHA256SUMS").read_text().splitlines()[1] == line
    assert verify(tmp_path, digest)
    (tmp_path / "y.txt").write_text("seed 8\n")
    assert not verify(tmp_path, digest)
    (tmp_path / "y.txt").write_text("seed 7\n")
    (tmp_path / "a" / "extra").write_text("")
    assert not verify(tmp_path, digest)


@pytest.fixture(scope="module")
def killed_and_resumed(tmp_path_factory):
    """Seeds 1-20 on the local pool of 2 workers, killed (the whole process group, as Ctrl-C or a
    lost CI runner would) once 3 items are in the manifest; one done item is then altered on disk,
    and the suite is resumed."""
    out = tmp_path_factory.mktemp("suite") / "local"
    proc = subprocess.Popen(_benchmark("--seeds", "1-20", *ITEM_ARGS, "--workers", "2", "--out", str(out)),
                            start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 600
    while len(_done(out)) < 3 and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.2)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    before = _done(out)
    inodes = {s: (out / f"seed-{s:04d}").stat().st_ino for s in before}
    altered = min(before)
    png = out / f"seed-{altered:04d}" / "dataset" / "rgb" / "000000.png"
    data = bytearray(png.read_bytes())
    data[-20] ^= 0xFF
    png.write_bytes(bytes(data))
    rerun = subprocess.run(_benchmark("--seeds", "1-20", *ITEM_ARGS, "--workers", "2", "--out", str(out), "--resume"),
                           capture_output=True, text=True, timeout=600)
    return out, before, inodes, altered, rerun


def test_resume_after_a_kill_builds_only_the_rest(killed_and_resumed):
    out, before, inodes, altered, rerun = killed_and_resumed
    assert rerun.returncode == 0, rerun.stderr
    assert 3 <= len(before) < 20
    kept = sorted(set(before) - {altered})
    # The altered item no longer hashes to its record, so it is built again with the missing ones.
    assert f"20 items, {20 - len(kept)} built, {len(kept)} already done, 0 failed" in rerun.stdout
    assert {s: (out / f"seed-{s:04d}").stat().st_ino for s in kept} == {s: inodes[s] for s in kept}
    assert (out / f"seed-{altered:04d}").stat().st_ino != inodes[altered]
    after = _done(out)
    assert sorted(after) == list(SEEDS)
    assert after[altered] == before[altered]  # rebuilt to the same bytes
    assert not list(out.glob(".seed-*"))  # no partial item of the killed run is left
    timings = json.loads((out / "timings.json").read_text())
    assert sorted(timings["items"]) == [f"seed-{s:04d}" for s in SEEDS]


def test_items_are_sealed_with_their_hashes(killed_and_resumed):
    out = killed_and_resumed[0]
    item = out / "seed-0005"
    sums = (item / "SHA256SUMS").read_text().splitlines()
    files = {p.relative_to(item).as_posix() for p in item.rglob("*") if p.is_file()} - {"SHA256SUMS"}
    assert sorted(line.split("  ", 1)[1] for line in sums) == sorted(files)
    for line in sums[:5]:
        digest, rel = line.split("  ", 1)
        assert hashlib.sha256((item / rel).read_bytes()).hexdigest() == digest
    assert {"scene/scene.json", "scene/scene.glb", "dataset/render.json", "dataset/poses.txt",
            "dataset/rgb/000000.png", "dataset/depth/000000.png"} <= files
    record = read_manifest(out)[5]
    assert record.digest.files == len(files)
    assert record.digest.tree_sha256 == hashlib.sha256((item / "SHA256SUMS").read_bytes()).hexdigest()
    assert record.digest.bytes == sum((item / f).stat().st_size for f in files)
    assert record.digest.sizes["scene"] + record.digest.sizes["dataset"] == record.digest.bytes
    assert record.spec["seed"] == 5 and record.spec["rooms"] == 3
    assert record.settings["camera"]["width"] == 64 and record.settings["robot"]["fps"] == 0.2


def test_ray_gives_the_same_bytes_as_the_local_pool(killed_and_resumed, tmp_path, capsys):
    pytest.importorskip("ray")  # the executor starts a local Ray of --workers CPUs, and shuts it down
    local = killed_and_resumed[0]
    out = tmp_path / "ray"
    assert main(["benchmark", "--seeds", "1-20", *ITEM_ARGS, "--executor", "ray", "--workers", "2",
                 "--out", str(out)]) == 0
    assert "20 items, 20 built, 0 already done, 0 failed (ray executor" in capsys.readouterr().out
    assert (out / "manifest.jsonl").read_bytes() == (local / "manifest.jsonl").read_bytes()
    assert (out / "suite.json").read_bytes() == (local / "suite.json").read_bytes()
    for seed in SEEDS:
        name = f"seed-{seed:04d}"
        assert _files(out / name) == _files(local / name), name
    # What a run took stays out of the compared files.
    assert json.loads((out / "timings.json").read_text())["executor"] == "ray"
    assert json.loads((local / "timings.json").read_text())["executor"] == "local"


def test_a_suite_is_built_again_from_its_suite_json(killed_and_resumed, tmp_path, capsys):
    from simharness.cli import build_parser
    from simharness.cli.commands_benchmark import suite_config_from
    from simharness.suites.benchmark import SuiteConfig

    local = killed_and_resumed[0]
    recorded = json.loads((local / "suite.json").read_text())
    assert recorded["seeds"] == list(SEEDS) and recorded["spec"]["rooms"] == 3
    # Alone, the file gives the whole suite: its spec, camera, render settings and seeds.
    config = suite_config_from(build_parser().parse_args(["benchmark", "--config", str(local / "suite.json"),
                                                          "--out", "unused"]))
    assert isinstance(config, SuiteConfig) and config.seeds == tuple(SEEDS)
    assert config.suite_json() == {k: v for k, v in recorded.items() if k != "seeds"}
    # Two of its items built again from it: the same bytes, the same manifest lines.
    out = tmp_path / "again"
    assert main(["benchmark", "--config", str(local / "suite.json"), "--seeds", "5,6", "--quiet",
                 "--out", str(out)]) == 0
    assert "2 items, 2 built" in capsys.readouterr().out
    for seed in (5, 6):
        assert _files(out / f"seed-{seed:04d}") == _files(local / f"seed-{seed:04d}"), seed
    lines = (local / "manifest.jsonl").read_text().splitlines()
    assert (out / "manifest.jsonl").read_text().splitlines() == lines[4:6]
    assert json.loads((out / "suite.json").read_text()) == {**recorded, "seeds": [5, 6]}


def test_a_failing_item_is_reported_and_the_others_finish(tmp_path, capsys):
    # At 10x7.5 m, the small preset's seed 1 needs a deeper footprint (the spec check of the
    # floorplan fails), and seed 3's fits: a real failure of one item, not an injected one.
    out = tmp_path / "s"
    args = ["benchmark", "--seeds", "1,3", *ITEM_ARGS, "--preset", "small", "--footprint", "10x7.5", "--out", str(out)]
    assert main(args) == 1
    captured = capsys.readouterr()
    assert "2 items, 1 built, 0 already done, 1 failed" in captured.out
    assert "failed seed-0001: SpecError: spec field 'footprint' = (10.0, 7.5): depth 7.5 m is too shallow" \
        in captured.err
    records = read_manifest(out)
    assert [(s, r.status) for s, r in sorted(records.items())] == [(1, "failed"), (3, "done")]
    assert records[1].error.startswith("SpecError: spec field 'footprint'")
    assert "(at scenes.floorplan.bands:" in records[1].error  # a module, not an install path: manifests compare
    assert records[1].digest is None and (out / "seed-0003" / "dataset" / "render.json").is_file()
    assert not (out / "seed-0001").exists()
    assert json.loads((out / "timings.json").read_text())["items"]["seed-0001"]["attempts"] == 2  # --retries 1

    # Resumed: the done item is skipped, the failed one tried again (and failing again).
    assert main([*args, "--resume", "--retries", "0"]) == 1
    assert "2 items, 0 built, 1 already done, 1 failed" in capsys.readouterr().out
    # The same folder without --resume, or with other settings, is refused before any work.
    assert main(args) == 2
    assert "holds a suite of these settings; give --resume" in capsys.readouterr().err
    assert main([*args, "--resume", "--noise", "drift"]) == 2
    assert "holds an earlier output with other settings (suite.json)" in capsys.readouterr().err


def test_executor_typo_suggests_the_name(tmp_path, capsys):
    out = tmp_path / "s"
    assert main(["benchmark", "--seeds", "1-2", "--executor", "rya", "--out", str(out)]) == 2
    assert "simharness benchmark: error: unknown executor 'rya'. Did you mean 'ray'? Known: local, ray" \
        in capsys.readouterr().err
    assert not out.exists()


def test_missing_ray_says_how_to_install_it(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` raises ImportError, as where it is not installed
    out = tmp_path / "s"
    assert main(["benchmark", "--seeds", "1", "--executor", "ray", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "the ray executor needs Ray" in err and "install it with pip install 'simharness[ray]'" in err
    assert "Traceback" not in err and not out.exists()


@pytest.mark.parametrize("args, message", [
    (["--workers", "0"], "--workers = 0: must be an integer in [1, 256]"),
    (["--workers", "100000"], "--workers = 100000: must be an integer in [1, 256]"),
    (["--retries", "-1"], "--retries = -1: must be an integer in [0, 100]"),
    (["--address", "auto"], "--address auto: an address goes with --executor ray"),
    (["--seeds", "5-2"], "--seeds '5-2': range '5-2' runs backwards"),
    (["--noise", "realsense"], "unknown noise preset 'realsense'. Did you mean 'realsense-d435'?"),
])
def test_bad_values_are_named(tmp_path, capsys, args, message):
    argv = ["benchmark", "--seeds", "1", "--out", str(tmp_path / "s"), *args]
    assert main(argv) == 2
    assert message in capsys.readouterr().err


@pytest.mark.parametrize("name", sorted(EXECUTORS))
def test_every_executor_streams_one_outcome_per_item(name):
    if name == "ray":
        pytest.importorskip("ray")
    executor = make_executor(name, workers=2)
    outcomes = sorted(executor.map(math.sqrt, [4.0, 9.0, -1.0, 16.0]), key=lambda o: o.index)
    assert [o.index for o in outcomes] == [0, 1, 2, 3]
    assert [o.value for o in outcomes] == [2.0, 3.0, None, 4.0]
    assert [o.error is None for o in outcomes] == [True, True, False, True]
    assert outcomes[2].error.startswith("ValueError: math domain error (at simharness.suites.executors:")
    if name == "ray":
        import ray

        assert not ray.is_initialized()  # the Ray it started is shut down
