"""The query study: every query of every scene searched on its ground-truth graph (and on a built
graph where there is one), in each description variant, R times, and scored.

Variants (`VARIANTS`) are the paper's ablation: object descriptions (layer 2) and room
descriptions (layer 3) shown or hidden. The search model is any LLM backend by name; ``oracle``
and ``prior`` name the search mocks (`simharness.llm.mocks.search_oracle`, `.search_prior`), every
other name (``replay:PATH``, ``openai:MODEL``, an endpoint URL) the backends of
`simharness.llm.backends`, all behind the response cache.
"""

from __future__ import annotations

import os
from collections import Counter, defaultdict
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

from sg_pipeline.graph import SceneGraph
from sg_pipeline.llm.port import LLM
from sg_pipeline.room_classification import MAX_CONCURRENCY
from sg_pipeline.search import GraphView, SearchConfig, SearchTask, search_many
from simharness.errors import UsageError, check_range, did_you_mean
from simharness.evaluation.gt_graph import gt_graph
from simharness.llm.backends import LLMOptions, make_llm
from simharness.evaluation.queries.generate import QUERY_TYPES, QuerySet, generate_queries, shortest_path
from simharness.evaluation.queries.score import OBJECT_TYPES, Resolver, Truth, score_result

SCHEMA = "simharness.eval_queries/1"
#: name -> (object descriptions shown, room descriptions shown).
VARIANTS: dict[str, tuple[bool, bool]] = {
    "full": (True, True),
    "no-object-descriptions": (False, True),
    "no-room-descriptions": (True, False),
    "no-descriptions": (False, False),
}


@dataclass(frozen=True)
class QueryStudyConfig:
    """Settings of the query study.

    Attributes
    ----------
    variants : tuple of str
        Description variants to search in (`VARIANTS`).
    repeats : int
        R: searches of every query per variant (seeds seed .. seed+R-1), for stability.
    per_type : int
        Queries of each type per scene, at most.
    max_steps : int
        LLM calls per search.
    max_tokens : int
        Prompt and completion tokens per search.
    temperature : float
        Sampling temperature (the paper: 0.1).
    seed : int
        Seed of the query sampling and of the first repeat.
    concurrency : int
        LLM requests in flight at once.
    max_llm_failures : float
        The quality gate: a study whose share of LLM calls that failed after retries is above
        this, in [0, 1], exits 1 (its report is still written).
    """

    variants: tuple[str, ...] = tuple(VARIANTS)
    repeats: int = 1
    per_type: int = 8
    max_steps: int = 8
    max_tokens: int = 60000
    temperature: float = 0.1
    seed: int = 0
    concurrency: int = 8
    max_llm_failures: float = 0.1

    def __post_init__(self) -> None:
        bad = [v for v in self.variants if v not in VARIANTS]
        if bad or not self.variants:
            raise UsageError(f"query variants {list(self.variants)}: {bad[0] if bad else 'none'!r} is not a variant."
                             f"{did_you_mean(bad[0], VARIANTS) if bad else ''} Known: {', '.join(VARIANTS)}")
        if not 1 <= self.repeats <= 20:
            raise UsageError(f"repeats = {self.repeats!r}: must be in [1, 20]")
        for name, lo, hi in (("per_type", 1, 1000), ("max_steps", 1, 100), ("max_tokens", 1, 10**7),
                             ("concurrency", 1, MAX_CONCURRENCY), ("seed", 0, float("inf"))):
            check_range(name, getattr(self, name), lo, hi, integer=True)
        check_range("temperature", self.temperature, 0.0, 2.0)
        check_range("max_llm_failures", self.max_llm_failures, 0.0, 1.0)

    def search(self, variant: str, repeat: int) -> SearchConfig:
        objects, rooms = VARIANTS[variant]
        return SearchConfig(object_descriptions=objects, room_descriptions=rooms, max_steps=self.max_steps,
                            max_tokens=self.max_tokens, temperature=self.temperature, seed=self.seed + repeat,
                            concurrency=self.concurrency)


@dataclass
class SceneCase:
    """One scene of the study: its ground truth, its queries and the graphs to search.

    Attributes
    ----------
    graphs : dict
        ``"gt"`` (and ``"built"``) -> (graph, resolver of its nodes to ground-truth ids).
    """

    key: str
    doc: dict
    queries: QuerySet
    graphs: dict[str, tuple[SceneGraph, Resolver]] = field(default_factory=dict)


def case_from_doc(key: str, doc: dict, config: QueryStudyConfig, built: SceneGraph | None = None,
                  scene=None) -> SceneCase:
    """A case with the ground-truth graph of `doc` and, given `built` (and its `scenes.model.Scene`
    for matching), the built graph too."""
    case = SceneCase(key, doc, generate_queries(doc, config.seed, per_type=config.per_type, scene=key))
    case.graphs["gt"] = (gt_graph(doc), Resolver.identity(doc))
    if built is not None:
        case.graphs["built"] = (built, Resolver.matched(scene, built))
    return case


def oracle_answers(case: SceneCase, graph: str) -> dict[str, dict]:
    """The right reply to every query of `case`, in the node ids of its graph `graph`."""
    g, res = case.graphs[graph]
    obj = defaultdict(list)
    for node, gt in sorted(res.objects.items()):
        obj[gt].append(node)
    room = defaultdict(list)
    for node, gt in sorted(res.rooms.items()):
        if gt is not None:
            room[gt].append(node)
    adj = Truth(case.doc).adjacency
    out = {}
    for q in case.queries.queries:
        if q.type == "plan":
            path = shortest_path(adj, q.start, q.goal) or [q.start, q.goal]
            out[q.text] = {"path": [room[r][0] for r in path if room.get(r)] or ["R0"]}
        elif q.type == "count":
            out[q.text] = {"count": q.count, "nodes": [n for o in q.objects for n in obj.get(o, [])]}
        elif q.type == "room" or (q.type == "task" and not any(obj.get(o) for o in q.objects)):
            out[q.text] = {"nodes": [n for r in q.rooms for n in room.get(r, [])]}
        else:
            out[q.text] = {"nodes": [n for o in q.objects for n in obj.get(o, [])]}
    return out


def _prior(options: LLMOptions) -> LLM:
    from simharness.llm.mocks.search_prior import SearchPriorConfig, SearchPriorLLM

    d = SearchPriorConfig()
    return SearchPriorLLM(SearchPriorConfig(
        d.hallucination_rate if options.hallucination_rate is None else options.hallucination_rate,
        d.malformed_rate if options.malformed_rate is None else options.malformed_rate))


#: The search mocks by name (None: the oracle, made per scene from its ground truth by
#: `oracle_answers`); every other name is a backend of `simharness.llm.backends.make_llm`.
SEARCH_MOCKS: dict[str, Callable[[LLMOptions], LLM] | None] = {"oracle": None, "prior": _prior}


class SearchBackend:
    """The search model by name, behind the response cache (and a recorder), with its call counts."""

    def __init__(self, name: str, options: LLMOptions = LLMOptions(), cache: str | os.PathLike | None = None,
                 record: str | os.PathLike | None = None) -> None:
        from simharness.llm.mocks.replay import RecordingLLM

        self.name = name
        # The mocks answer in-process: threads would only add their start-up to every round.
        self.in_process = name in SEARCH_MOCKS or name.startswith("replay")
        self.cache = Path(cache) if cache else None
        self.wrappers: list = []
        self._shared: LLM | None = None
        if name in SEARCH_MOCKS and SEARCH_MOCKS[name] is None:
            if record:
                raise UsageError("--record needs a backend that answers by itself, not the oracle")
            return
        inner = SEARCH_MOCKS[name](options) if name in SEARCH_MOCKS else make_llm(name, options)
        self._inner = inner
        self._shared = self._wrap(RecordingLLM(inner, record) if record else inner)

    def _wrap(self, llm: LLM) -> LLM:
        if self.cache is None:
            return llm
        from sg_pipeline.llm.cache import CachedLLM

        cached = CachedLLM(llm, self.cache)
        self.wrappers.append(cached)
        return cached

    def for_case(self, case: SceneCase, graph: str) -> LLM:
        if self._shared is not None:
            return self._shared
        from simharness.llm.mocks.search_oracle import SearchOracleLLM

        return self._wrap(SearchOracleLLM(oracle_answers(case, graph)))

    @property
    def backend(self) -> str:
        return "mock:search-oracle@1" if self._shared is None else self._shared.name

    def stats(self, calls: int) -> dict:
        hits = sum(w.stats.hits for w in self.wrappers)
        sent = sum(w.stats.misses for w in self.wrappers) if self.cache is not None else calls
        return {"backend": self.backend, "calls": calls, "cached": hits, "sent": sent}

    def close(self) -> None:
        if self._shared is not None and hasattr(self._inner, "close"):
            self._inner.close()


@dataclass
class QueryStudyResult:
    """Every scored search, and the summaries of results.json."""

    config: QueryStudyConfig
    cases: list[SceneCase]
    rows: list[dict]
    llm: dict = field(default_factory=dict)

    def graphs(self) -> list[str]:
        return [g for g in ("gt", "built") if any(r["graph"] == g for r in self.rows)]

    def gate(self) -> str | None:
        """Why the study fails its quality gate (too many failed LLM calls), None when it passes."""
        from sg_pipeline.llm.counting import failure_gate

        return failure_gate(int(self.llm.get("calls") or 0), int(self.llm.get("failed") or 0),
                            self.config.max_llm_failures)

    def summary(self, graph: str, variant: str) -> dict:
        rows = [r for r in self.rows if r["graph"] == graph and r["variant"] == variant]
        return _summary(rows, self.config.repeats)

    def effects(self, graph: str = "gt") -> dict:
        """Success with and without each kind of description, overall and per query type."""
        out = {}
        have = set(self.config.variants)
        for kind, other in (("object_descriptions", "no-object-descriptions"),
                            ("room_descriptions", "no-room-descriptions")):
            if {"full", other} <= have:
                a, b = self.summary(graph, "full"), self.summary(graph, other)
                out[kind] = {"with": a["success"], "without": b["success"], "difference": a["success"] - b["success"],
                             "per_type": {t: {"with": a["per_type"][t], "without": b["per_type"][t]}
                                          for t in a["per_type"]}}
        return out

    def gap(self, variant: str = "full") -> dict | None:
        """Success on the ground-truth graph minus success on the built graph, per query type."""
        if "built" not in self.graphs():
            return None
        a, b = self.summary("gt", variant), self.summary("built", variant)
        return {"variant": variant, "gt": a["success"], "built": b["success"], "gap": a["success"] - b["success"],
                "per_type": {t: {"gt": a["per_type"][t], "built": b["per_type"].get(t),
                                 "gap": None if b["per_type"].get(t) is None else a["per_type"][t] - b["per_type"][t]}
                             for t in a["per_type"]}}

    def to_dict(self) -> dict:
        summaries = {g: {v: self.summary(g, v) for v in self.config.variants} for g in self.graphs()}
        return {"schema": SCHEMA, "config": asdict(self.config), "scenes": [c.key for c in self.cases],
                "queries": sum(len(c.queries.queries) for c in self.cases),
                "queries_per_type": dict(Counter(q.type for c in self.cases for q in c.queries.queries)),
                "llm": self.llm, "summary": summaries, "effects": self.effects(), "gap": self.gap(),
                "rows": self.rows}

    def metrics(self) -> dict:
        """The figures a run's metrics.json carries (`simharness check` guards success and success_gt)."""
        graph = "built" if "built" in self.graphs() else "gt"
        s = self.summary(graph, "full" if "full" in self.config.variants else self.config.variants[0])
        gt = self.summary("gt", "full" if "full" in self.config.variants else self.config.variants[0])
        return {"queries": s["queries"], "graph": graph, "success": s["success"], "success_gt": gt["success"],
                "gap": gt["success"] - s["success"], "per_type": s["per_type"], "none_accuracy": s["none_accuracy"],
                "planning_success": s["planning_success"], "calls_per_query": s["calls_per_query"],
                "tokens_per_query": s["prompt_tokens_per_query"] + s["completion_tokens_per_query"],
                "failures": s["failures"], "effects": self.effects(graph)}


def _mean(xs: Sequence[float]) -> float | None:
    return sum(xs) / len(xs) if xs else None


def _summary(rows: list[dict], repeats: int) -> dict:
    by_type: dict[str, list[dict]] = defaultdict(list)
    for r in rows:
        by_type[r["type"]].append(r)
    ranked = [r for r in rows if r["type"] in (*OBJECT_TYPES, "task", "room")]
    levels = [r["levels"] for r in rows if r["levels"]]
    reasons = Counter(r["reason"] for r in rows if not r["success"] and r["reason"])
    groups: dict[tuple, list[str]] = defaultdict(list)
    for r in rows:
        groups[(r["scene"], r["query"])].append(r["answer"])
    agreement = {k: Counter(v).most_common(1)[0][1] / len(v) for k, v in groups.items()}
    type_of = {(r["scene"], r["query"]): r["type"] for r in rows}
    n = len(rows)
    return {
        "queries": len(groups), "searches": n,
        "success": _mean([float(r["success"]) for r in rows]) or 0.0,
        "per_type": {t: _mean([float(r["success"]) for r in by_type[t]]) for t in QUERY_TYPES if by_type[t]},
        "r_at_1": _mean([float(r["rank"] == 1) for r in ranked]),
        "r_at_3": _mean([float(r["rank"] is not None and r["rank"] <= 3) for r in ranked]),
        "mrr": _mean([1.0 / r["rank"] if r["rank"] else 0.0 for r in ranked]),
        "levels": {k: _mean([float(x[k]) for x in levels]) for k in ("floor", "room", "object")},
        "none_accuracy": _mean([float(r["success"]) for r in by_type["none"]]),
        "planning_success": _mean([float(r["success"]) for r in by_type["plan"]]),
        "calls_per_query": _mean([r["calls"] for r in rows]) or 0.0,
        "prompt_tokens_per_query": _mean([r["prompt_tokens"] for r in rows]) or 0.0,
        "completion_tokens_per_query": _mean([r["completion_tokens"] for r in rows]) or 0.0,
        "expanded_per_query": _mean([r["expanded"] for r in rows]) or 0.0,
        "failures": dict(sorted(reasons.items())),
        "stability": _mean(list(agreement.values())) if repeats > 1 else None,
        "stability_per_type": ({t: _mean([a for k, a in agreement.items() if type_of[k] == t])
                                for t in QUERY_TYPES if by_type[t]} if repeats > 1 else None),
    }


def run_study(cases: Sequence[SceneCase], backend: SearchBackend, config: QueryStudyConfig = QueryStudyConfig(), *,
              progress: Callable[[str, int], Callable[[int], None]] | None = None) -> QueryStudyResult:
    """Search every query of every case in every graph, variant and repeat, and score it."""
    if not cases:
        raise UsageError("no scenes to evaluate queries on")
    total = sum(len(c.queries.queries) * len(c.graphs) for c in cases) * len(config.variants) * config.repeats
    tick = progress("queries", total) if progress else None
    rows = []
    calls = failed = 0
    for case in cases:
        truth = Truth(case.doc)
        tasks = [SearchTask(q.id, q.text, q.form) for q in case.queries.queries]
        for graph_name, (graph, resolver) in case.graphs.items():
            view = GraphView(graph)
            llm = backend.for_case(case, graph_name)
            for variant in config.variants:
                for r in range(config.repeats):
                    sc = config.search(variant, r)
                    if backend.in_process:
                        sc = replace(sc, concurrency=1)
                    results = search_many(llm, view, tasks, sc, progress=tick)
                    for q, res in zip(case.queries.queries, results):
                        calls += res.calls
                        # A search stops at its first call that failed for good: one failure, one call.
                        failed += bool(res.failure and res.failure.startswith("llm_error"))
                        rows.append({"scene": case.key, "graph": graph_name, "variant": variant, "repeat": r,
                                     **score_result(q, res, resolver, truth)})
    llm = backend.stats(calls)
    llm.update(failed=failed, failed_share=failed / calls if calls else 0.0)
    return QueryStudyResult(config, list(cases), rows, llm)


def cases_from_seeds(seeds: Sequence[int], config: QueryStudyConfig, base=None) -> list[SceneCase]:
    """A case per generated apartment: its scene.json as written, and its ground-truth graph."""
    import json

    from scenes import ApartmentSpec, generate
    from scenes.io import dumps

    base = base or ApartmentSpec()
    # Geometry is not looked at here, so the exact collision check is skipped (as eval-polling does).
    return [case_from_doc(f"seed{s}", json.loads(dumps(generate(base.with_seed(s), check=False))), config)
            for s in seeds]


def case_from_files(scene_path: str | os.PathLike, graph_path: str | os.PathLike | None,
                    config: QueryStudyConfig) -> SceneCase:
    """A case from a scene.json (or its folder) and, if given, a graph.json built from that scene."""
    from scenes.io import read_scene_doc, scene_from_doc

    doc = read_scene_doc(scene_path)
    key = f"seed{doc['seed']}"
    if graph_path is None:
        return case_from_doc(key, doc, config)
    return case_from_doc(key, doc, config, SceneGraph.read(graph_path), scene_from_doc(doc))


def study_for_run(scene_dir: str | os.PathLike, graph_path: str | os.PathLike, llm: str | None,
                  options: LLMOptions, cache: str | os.PathLike) -> dict:
    """The query study of one run (its built graph beside the ground truth): the ``queries`` entry of
    its metrics.json. Without an LLM the simulated search model searches."""
    config = QueryStudyConfig()
    backend = SearchBackend(llm or "prior", options, cache)
    try:
        result = run_study([case_from_files(scene_dir, graph_path, config)], backend, config)
    finally:
        backend.close()
    return {**result.metrics(), "llm": result.llm}
