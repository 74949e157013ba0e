"""The query study on a built graph (`run --queries`, `eval-queries --scene --graph`) and through the
other backends: record and replay, and an OpenAI-compatible server on loopback (real HTTP)."""

import json

import pytest

from simharness.cli import main
from simharness.llm.mock_server import MockLLMServer
from simharness.llm.mocks.search_prior import SearchPriorLLM

TINY = ["--seed", "2", "--preset", "tiny", "--size", "96x72", "--fps", "0.5", "--quiet"]


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("qrun")
    assert main(["run", *TINY, "--queries", "--out", str(out)]) == 0
    return out


def test_run_with_queries_puts_the_study_into_metrics_and_report(tiny_run):
    m = json.loads((tiny_run / "metrics.json").read_text())
    q = m["queries"]
    assert q["graph"] == "built" and q["queries"] >= 30
    assert 0.0 <= q["success"] <= 1.0 and 0.0 <= q["success_gt"] <= 1.0
    assert q["gap"] == pytest.approx(q["success_gt"] - q["success"])
    assert q["llm"]["backend"].startswith("mock:search-prior@")
    report = (tiny_run / "report.md").read_text()
    assert "## Semantic search and task queries" in report and f"success {q['success']:.3f}" in report


def test_check_guards_the_query_study(tiny_run, tmp_path, capsys):
    m = json.loads((tiny_run / "metrics.json").read_text())
    base = tmp_path / "base.json"
    base.write_text(json.dumps(m))
    assert main(["check", str(tiny_run / "metrics.json"), "--baseline", str(base)]) == 0
    better = json.loads(json.dumps(m))
    better["queries"]["success"] = min(1.0, m["queries"]["success"] + 0.1)
    base.write_text(json.dumps(better))
    capsys.readouterr()
    assert main(["check", str(tiny_run / "metrics.json"), "--baseline", str(base)]) == 1
    assert "queries.success" in capsys.readouterr().out


def test_built_against_ground_truth_graph_gap_per_query_type(tiny_run, tmp_path):
    out = tmp_path / "eq"
    assert main(["eval-queries", "--scene", str(tiny_run / "scene"), "--graph",
                 str(tiny_run / "graph" / "graph.json"), "--llm", "oracle", "--out", str(out), "--quiet"]) == 0
    doc = json.loads((out / "results.json").read_text())
    assert set(doc["summary"]) == {"gt", "built"}
    gt = doc["summary"]["gt"]["full"]
    assert gt["success"] == 1.0
    gap = doc["gap"]
    assert gap["gt"] == 1.0 and gap["gap"] == pytest.approx(1.0 - gap["built"])
    assert set(gap["per_type"]) == set(gt["per_type"])
    # The oracle on the built graph is the upper bound perception leaves: what it misses is the
    # objects and rooms the pipeline did not build.
    assert gap["built"] < 1.0
    assert "## Built graph against the ground-truth graph (full)" in (out / "report.md").read_text()


def test_build_searches_the_graph_each_seed_is_built_into(tmp_path):
    out = tmp_path / "eq"
    args = ["eval-queries", "--seeds", "2", "--preset", "tiny", "--build", "--size", "64x48", "--build-llm", "none",
            "--llm", "oracle", "--variants", "full", "--per-type", "2", "--quiet"]
    assert main([*args, "--out", str(out)]) == 0
    built = out / "built" / "seed-2"
    assert json.loads((built / "run.json").read_text())["config"]["size"] == [64, 48]
    doc = json.loads((out / "results.json").read_text())
    assert set(doc["summary"]) == {"gt", "built"} and doc["gap"]["gt"] == 1.0
    # The same as searching that built graph by hand: the study's settings reached each case.
    again = tmp_path / "by-hand"
    assert main(["eval-queries", "--scene", str(built / "scene"), "--graph", str(built / "graph" / "graph.json"),
                 "--llm", "oracle", "--variants", "full", "--per-type", "2", "--quiet", "--out", str(again)]) == 0
    assert json.loads((again / "results.json").read_text())["summary"] == doc["summary"]


def test_record_then_replay_gives_the_same_rows(tmp_path):
    rec = tmp_path / "rec.jsonl"
    base = ["eval-queries", "--seeds", "1", "--variants", "full", "--quiet", "--no-cache"]
    assert main([*base, "--llm", "prior", "--record", str(rec), "--out", str(tmp_path / "a")]) == 0
    assert main([*base, "--llm", f"replay:{rec}", "--out", str(tmp_path / "b")]) == 0
    a, b = (json.loads((tmp_path / x / "results.json").read_text()) for x in ("a", "b"))
    assert a["rows"] == b["rows"] and b["llm"]["backend"] == a["llm"]["backend"]


def test_an_openai_compatible_server_by_url(tmp_path):
    with MockLLMServer(SearchPriorLLM()) as server:
        assert main(["eval-queries", "--seeds", "1", "--variants", "full", "--per-type", "2", "--llm", server.url,
                     "--llm-model", "search-prior", "--llm-api-key-env", "", "--out", str(tmp_path / "u"),
                     "--quiet"]) == 0
    doc = json.loads((tmp_path / "u" / "results.json").read_text())
    s = doc["summary"]["gt"]["full"]
    assert doc["llm"]["sent"] == doc["llm"]["calls"] > 0
    assert s["success"] > 0.6
