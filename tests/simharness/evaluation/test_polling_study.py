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

pytestmark = pytest.mark.heavy  # scheduled first (tests/conftest.py): workers finish together


@pytest.fixture(scope="module")
def rooms_35(generated):
    return ev.rooms_from_scenes(generated.seeds(range(1, 36), check=False))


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
    assert list(result.variants) == ["objects", "structure"]
    for cues in result.variants:
        direct, polling = result.table(cues)
        assert polling["accuracy"] > direct["accuracy"] + 0.05
        assert 0.25 < polling["coverage"] < 1.0
        mf = result.multifunctional(cues)
        assert mf["unlabeled"] > mf["rooms"] / 2
        # The curve runs from the paper's unanimity rule to plain majority: coverage only grows,
        # and a label that won fewer votes is more often wrong (agreement means confidence).
        curve = result.curve(cues)
        cov = [row["coverage"] for row in curve]
        assert cov == sorted(cov) and curve[0]["k"] == 5
        exact = [row["exact_accuracy"] for row in curve[:3]]
        assert exact == sorted(exact, reverse=True) and exact[0] > 0.9 > 0.8 > exact[1]
        assert all(u["description"] for u in result.unlabeled(cues))
    # The map's cues tell the rooms objects cannot: corridors, staircases and lobbies.
    objects = {r["name"]: r["direct_accuracy"] for r in result.per_type("objects")}
    structure = {r["name"]: r["direct_accuracy"] for r in result.per_type("structure")}
    assert all(structure[t] > max(0.8, objects[t]) for t in ("corridor", "staircase", "lobby"))
    assert objects["staircase"] < 0.5 and objects["lobby"] < 0.7
    assert result.table("structure")[0]["accuracy"] > result.table("objects")[0]["accuracy"] + 0.1
    assert result.split == {"rule": "none: typical labels chosen on the evaluated rooms themselves",
                            "calibration_rooms": len(rooms_35), "evaluation_rooms": len(rooms_35), "held_out": False}


def test_typical_labels_are_chosen_on_a_disjoint_calibration_split(rooms_35):
    cal, evaluated = rooms_35[:200], rooms_35[200:]
    result = ev.run(PriorLLM(), evaluated, STANFORD_ROOM_TYPES, ev.EvalConfig(cues=("objects",)), calibration=cal,
                    split={"rule": "test"})
    v = result.variants["objects"]
    assert len(v.calibration) == 200 and len(v.direct) == len(evaluated) and list(result.variants) == ["objects"]
    typical, by_type = ev.select_typical(cal, v.calibration, 0.8, 1, 0.5)
    assert v.typical == typical and v.direct_by_type == by_type
    assert result.split == {"rule": "test", "calibration_rooms": 200, "evaluation_rooms": len(evaluated),
                            "held_out": True}
    # Precision keeps out a type other rooms fall into: objects alone call staircases corridors.
    recall_only, _ = ev.select_typical(cal, v.calibration, 0.0, 1, 0.0)
    assert "corridor" in recall_only and "corridor" not in ev.select_typical(cal, v.calibration, 0.0, 1, 0.5)[0]


def test_report_files_and_a_cached_rerun(tmp_path, capsys):
    argv = ["eval-polling", "--seeds", "1-4", "--llm", "prior", "--out", str(tmp_path), "--quiet"]
    assert main(argv) == 0
    first = capsys.readouterr().out
    assert "sent: 0" not in first
    assert sorted(p.name for p in tmp_path.iterdir()) == ["accuracy_coverage.png", "cache", "per_object.png",
                                                          "per_type-structure.png", "per_type.png", "report.md",
                                                          "results.json", "timing.json"]
    doc = json.loads((tmp_path / "results.json").read_text())
    assert [r["method"] for r in doc["table"]] == ["direct", "polling (L=5)"] and doc["cues"] == "objects"
    assert [(r["cues"], r["method"]) for r in doc["comparison"]] == [
        ("objects", "direct"), ("objects", "polling (L=5)"), ("structure", "direct"), ("structure", "polling (L=5)")]
    assert doc["variants"]["objects"]["table"] == doc["table"] and set(doc["rooms"][0]["by_cues"]) == {
        "objects", "structure"}
    report = (tmp_path / "report.md").read_text()
    assert "## Table II: rooms left unlabeled" in report and "| objects + structure | polling (L=5) |" in report
    assert "Typical labels chosen on the evaluated rooms themselves" in report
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


def test_a_study_starts_from_a_config_file_or_the_results_it_wrote(tmp_path, capsys):
    (tmp_path / "study.toml").write_text('llm = "prior"\n[study]\nrounds = 3\ntypical = ["kitchen", "bathroom"]\n')
    first = tmp_path / "first"
    assert main(["eval-polling", "--seeds", "1-2", "--config", str(tmp_path / "study.toml"), "--quiet",
                 "--out", str(first)]) == 0
    config = json.loads((first / "results.json").read_text())["config"]
    assert (config["rounds"], config["typical"]) == (3, ["kitchen", "bathroom"])
    # Its results.json gives the study's settings back; the command line names the LLM and changes the rest.
    again = tmp_path / "again"
    assert main(["eval-polling", "--seeds", "1-2", "--config", str(first / "results.json"), "--llm", "prior",
                 "--rounds", "4", "--quiet", "--out", str(again)]) == 0
    assert json.loads((again / "results.json").read_text())["config"] == {**config, "rounds": 4}
    assert main(["eval-polling", "--seeds", "1-2", "--config", str(first / "results.json"), "--out",
                 str(tmp_path / "x")]) == 2
    assert "--llm NAME is required (or a --config FILE that names it)" in capsys.readouterr().err
    (tmp_path / "bad.toml").write_text('[study]\nround = 3\n')
    assert main(["eval-polling", "--seeds", "1", "--llm", "prior", "--config", str(tmp_path / "bad.toml"), "--out",
                 str(tmp_path / "x")]) == 2
    assert "bad.toml: unknown key 'study.round'. Did you mean 'rounds'?" in capsys.readouterr().err


def test_a_calibration_split_by_seeds_and_by_homes(tmp_path, capsys):
    assert main(["eval-polling", "--seeds", "3-4", "--calibration-seeds", "1-2", "--llm", "prior", "--out",
                 str(tmp_path / "g"), "--quiet", "--cues", "structure"]) == 0
    doc = json.loads((tmp_path / "g" / "results.json").read_text())
    assert doc["split"]["calibration"] == [1, 2] and doc["split"]["evaluation"] == [3, 4] and doc["split"]["held_out"]
    assert {r["room"].split("/")[0] for r in doc["rooms"]} == {"seed3", "seed4"} and list(doc["variants"]) == [
        "structure"]
    assert "calibration rooms" in (tmp_path / "g" / "report.md").read_text()
    rooms = [{"id": i, "scene_category": c, "floor_number": "A", "location": [0, 0, 0], "size": [3, 3, 3],
              "volume": 27.0, "parent_building": 1} for i, c in ((1, "bathroom"), (2, "kitchen"))]
    objs = [{"id": i, "class_": c, "parent_room": r, "location": [0, 0, 0], "size": [1, 1, 1]}
            for i, (c, r) in enumerate([("toilet", 1), ("oven", 2)])]
    (tmp_path / "homes").mkdir()
    for name in ("Alpha", "Beta", "Gamma"):
        (tmp_path / "homes" / f"{name}.scn").write_text(json.dumps({"rooms": rooms, "objects": objs}))
    assert main(["eval-polling", "--stanford", str(tmp_path / "homes"), "--split-homes", "--llm", "oracle", "--out",
                 str(tmp_path / "s"), "--quiet"]) == 0
    doc = json.loads((tmp_path / "s" / "results.json").read_text())
    assert doc["split"]["calibration"] == ["Alpha", "Gamma"] and doc["split"]["evaluation"] == ["Beta"]
    assert list(doc["variants"]) == ["objects"] and "no structure cues" in doc["notes"][0]


@pytest.mark.parametrize("argv, text", [
    (["eval-polling", "--llm", "prior"], "exactly one of --seeds"),
    (["eval-polling", "--seeds", "1", "--stanford", "x", "--llm", "prior"], "exactly one of --seeds"),
    (["eval-polling", "--seeds", "1", "--llm", "gpt"], "unknown LLM backend 'gpt'"),
    (["eval-polling", "--seeds", "1", "--llm", "prior", "--threshold", "2"], "threshold = 2.0"),
    (["eval-polling", "--seeds", "1-3", "--calibration-seeds", "3-5", "--llm", "prior"],
     "--calibration-seeds 3-5 overlaps --seeds 1-3 (seeds 3)"),
    (["eval-polling", "--seeds", "1", "--split-homes", "--llm", "prior"], "--split-homes goes with --stanford"),
    (["eval-polling", "--seeds", "1", "--llm", "prior", "--cues", "walls"], "cues = 'walls': give one or more of"),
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
