"""The task study of one run: its built graph and map beside the ground truth, in every arm, as
the ``tasks`` entry of the run's metrics.json (`simharness check` guards it)."""

from __future__ import annotations

from simharness.evaluation.tasks.report import results
from simharness.evaluation.tasks.study import (ORACLE_ARM, TaskStudyConfig, case_from_graph_dir, run_task_study,
                                               search_llms)


def tasks_for_run(scene_dir, graph_dir, llm: str | None, options, cache) -> dict:
    """The task study of one run (its built graph and map beside the ground truth, every arm): the
    ``tasks`` entry of its metrics.json. Without an LLM the simulated search model searches."""
    case = case_from_graph_dir(graph_dir, scene_dir)
    llms, _ = search_llms(llm, options, cache)
    result = run_task_study([case], llms, TaskStudyConfig())
    return run_metrics(results(result))


def run_metrics(doc: dict) -> dict:
    """What a run's metrics.json carries of a results document (`simharness check` guards
    ``tasks.success``, ``tasks.spl`` and ``tasks.success_oracle``): the headline arm is the built
    graph on the built map with the chosen LLM, where there is one."""
    arms = doc["arms"]
    chosen = [a for a in arms if not a.endswith("/oracle")] or list(arms)
    head = next((a for a in chosen if a.startswith("built-graph/built-map")), chosen[0])
    oracle = arms.get(ORACLE_ARM) or {}
    return {"episodes": doc["episodes"], "infeasible": sum(doc["infeasible"].values()), "arm": head,
            "success": arms[head]["success"], "spl": arms[head]["spl"], "soft_spl": arms[head]["soft_spl"],
            "success_oracle": oracle.get("success"), "spl_oracle": oracle.get("spl"),
            "failures": arms[head]["failures"],
            "arms": {a: {"success": s["success"], "spl": s["spl"]} for a, s in arms.items()}}
