import json
import subprocess
import sys

import httpx
import pytest

from scenes.room_types import STANFORD_ROOM_TYPES
from sg_pipeline.llm.cache import CachedLLM
from simharness.evaluation import polling_study as ev
from simharness.cli import main
from simharness.llm.mock_server import FaultConfig, MockLLMServer
from simharness.llm.mocks import OracleLLM, PriorLLM


@pytest.fixture(scope="module")
def rooms_35():
    return ev.rooms_from_seeds(range(1, 36))


def test_evaluation_rooms_hold_objects(rooms_35):
    assert len(rooms_35) > 200
    assert all(r.objects for r in rooms_35)
    assert sum(r.multifunctional for r in rooms_35) >= 10
    assert len({r.key for r in rooms_35}) == len(rooms_35)


def test_oracle_is_perfect(rooms_35):
    result = ev.run(OracleLLM(ev.truth_table(rooms_35)), rooms_35, STANFORD_ROOM_TYPES)
    direct, polling = result.table()
    assert direct["accuracy"] == 1.0 and direct["coverage"] == 1.0
    assert polling["accuracy"] == 1.0 and polling["coverage"] == 1.0
    assert set(result.typical) == {r.label for r in rooms_35}


def test_prior_polling_beats_direct_and_leaves_mixed_rooms_unlabeled(rooms_35):
    result = ev.run(PriorLLM(), rooms_35, STANFORD_ROOM_TYPES)
    direct, polling = result.table()
    assert polling["accuracy"] > direct["accuracy"]
    assert 0.3 < polling["coverage"] < 1.0
    mf = result.multifunctional()
    assert mf["unlabeled"] > mf["rooms"] / 2
    # The curve runs from the paper's unanimity rule to plain majority: coverage only grows.
    cov = [row["coverage"] for row in result.curve()]
    assert cov == sorted(cov) and result.curve()[0]["k"] == 5
    assert all(u["description"] for u in result.unlabeled())


def test_report_files_and_a_cached_rerun(tmp_path, capsys):
    argv = ["eval-polling", "--seeds", "1-4", "--llm", "prior", "--out", str(tmp_path), "--quiet"]
    assert main(argv) == 0
    first = capsys.readouterr().out
    assert "sent: 0" not in first
    assert sorted(p.name for p in tmp_path.iterdir()) == ["accuracy_coverage.png", "cache", "per_object.png",
                                                          "per_type.png", "report.md", "results.json", "timing.json"]
    doc = json.loads((tmp_path / "results.json").read_text())
    assert [r["method"] for r in doc["table"]] == ["direct", "polling (L=5)"]
    assert "## Table II: rooms left unlabeled" in (tmp_path / "report.md").read_text()
    assert main(argv) == 0
    assert "from cache: " in (out := capsys.readouterr().out) and "sent: 0" in out
    assert json.loads((tmp_path / "results.json").read_text())["table"] == doc["table"]


def test_faulty_server_run_completes_and_records_failures(rooms_35, tmp_path):
    from sg_pipeline.llm.openai_client import OpenAIChatClient, OpenAIConfig

    rooms = rooms_35[:12]
    faults = FaultConfig(p_429=0.15, p_500=0.15, p_garbage=0.1, p_timeout=0.05, timeout_s=0.5, retry_after_s=0.01)
    with MockLLMServer(PriorLLM(), faults) as server:
        client = OpenAIChatClient(OpenAIConfig(base_url=server.url, model="prior", api_key_env=None, timeout_s=0.25,
                                               max_retries=1, backoff_s=0.01, max_concurrency=4))
        result = ev.run(CachedLLM(client, tmp_path / "cache"), rooms, STANFORD_ROOM_TYPES,
                        ev.EvalConfig(threshold=0.0, min_rooms=1))
        client.close()
    failures = result.failures()
    assert failures["failed_calls"] > 0 and failures["rooms_with_failures"]
    assert len(result.polling) == len(rooms)
    assert server.stats.faults["429"] > 0 and server.stats.faults["500"] > 0


def test_api_key_never_reaches_a_file(tmp_path, monkeypatch, capsys):
    secret = "sk-test-DO-NOT-LEAK-0123456789"
    monkeypatch.setenv("SIMHARNESS_TEST_KEY", secret)
    with MockLLMServer(PriorLLM(), api_key_env="SIMHARNESS_TEST_KEY") as server:
        argv = ["eval-polling", "--seeds", "1-2", "--llm", server.url, "--llm-model", "prior", "--llm-api-key-env",
                "SIMHARNESS_TEST_KEY", "--out", str(tmp_path / "run"), "--record", str(tmp_path / "rec.jsonl"),
                "--quiet"]
        assert main(argv) == 0
        assert server.stats.unauthorized == 0 and server.stats.ok > 0
    written = [p for p in tmp_path.rglob("*") if p.is_file()]
    assert len(written) > 10
    for p in written:
        assert secret.encode() not in p.read_bytes(), p
    assert secret not in capsys.readouterr().out
    # Replaying the recording needs no server and no key.
    monkeypatch.delenv("SIMHARNESS_TEST_KEY")
    assert main(["eval-polling", "--seeds", "1-2", "--llm", f"replay:{tmp_path / 'rec.jsonl'}", "--out",
                 str(tmp_path / "replayed"), "--no-cache", "--quiet"]) == 0
    a = json.loads((tmp_path / "run" / "results.json").read_text())["table"]
    b = json.loads((tmp_path / "replayed" / "results.json").read_text())["table"]
    assert a == b


def test_stanford_folder(tmp_path, capsys):
    rooms = [{"id": i, "scene_category": c, "floor_number": "A", "location": [0, 0, 0], "size": [3, 3, 3],
              "volume": 27.0, "parent_building": 1} for i, c in ((1, "bathroom"), (2, "kitchen"), (3, "bedroom"))]
    objs = [{"id": i, "class_": c, "parent_room": r, "location": [0, 0, 0], "size": [1, 1, 1]}
            for i, (c, r) in enumerate([("toilet", 1), ("sink", 1), ("oven", 2), ("refrigerator", 2), ("bed", 3)])]
    for name in ("Alpha", "Beta"):
        (tmp_path / f"{name}.scn").write_text(json.dumps({"rooms": rooms, "objects": objs}))
    assert main(["eval-polling", "--stanford", str(tmp_path), "--llm", "oracle", "--out", str(tmp_path / "o"),
                 "--quiet", "--min-rooms", "1"]) == 0
    doc = json.loads((tmp_path / "o" / "results.json").read_text())
    assert doc["table"][0]["rooms"] == 6 and doc["table"][1]["accuracy"] == 1.0
    assert {r["room"] for r in doc["rooms"]} == {"Alpha/1", "Alpha/2", "Alpha/3", "Beta/1", "Beta/2", "Beta/3"}


@pytest.mark.parametrize("argv, text", [
    (["eval-polling", "--llm", "prior"], "exactly one of --seeds"),
    (["eval-polling", "--seeds", "1", "--stanford", "x", "--llm", "prior"], "exactly one of --seeds"),
    (["eval-polling", "--seeds", "1", "--llm", "gpt"], "unknown LLM backend 'gpt'"),
    (["eval-polling", "--seeds", "1", "--llm", "prior", "--threshold", "2"], "threshold = 2.0"),
])
def test_bad_arguments(argv, text, capsys, tmp_path):
    assert main(argv + ["--out", str(tmp_path / "x")]) == 2
    assert text in capsys.readouterr().err


def test_mock_llm_serve_command_answers_over_loopback():
    proc = subprocess.Popen([sys.executable, "-m", "simharness.cli", "mock-llm", "serve", "--port", "0"],
                            stdout=subprocess.PIPE, text=True)
    try:
        line = proc.stdout.readline()
        assert line.startswith("serving mock:prior@")
        url = line.split(" at ")[1].split(" ")[0]
        r = httpx.post(f"{url}/chat/completions", json={"model": "prior", "messages": [
            {"role": "user", "content": "Task: vote for the room type.\nRoom: x\nThe room contains: 1 toilet.\n"
                                        "Choose exactly one of these room types: bathroom, kitchen.\n"}]}, timeout=5)
        assert r.status_code == 200
        assert "choices" in r.json() and r.json()["usage"]["completion_tokens"] >= 1
    finally:
        proc.terminate()
        proc.wait(5)
