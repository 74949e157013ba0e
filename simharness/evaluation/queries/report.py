"""results.json, report.md and the plots of the query study, and the section a run's report gets."""

from __future__ import annotations

import json
import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from simharness.evaluation.report_plots import _png  # noqa: E402


def _f(v, spec: str = ".3f") -> str:
    return "-" if v is None else format(v, spec)


def plot_success(doc: dict, graph: str = "gt") -> bytes:
    """Success per query type, one bar per description variant."""
    summary = doc["summary"][graph]
    variants = list(summary)
    types = list(summary[variants[0]]["per_type"])
    fig, ax = plt.subplots(figsize=(max(6.0, 0.75 * len(types) + 2), 4))
    width = 0.8 / len(variants)
    for k, v in enumerate(variants):
        vals = [summary[v]["per_type"].get(t) or 0.0 for t in types]
        ax.bar([i + (k - (len(variants) - 1) / 2) * width for i in range(len(types))], vals, width=width, label=v)
    ax.set_xticks(range(len(types)), types, rotation=30, ha="right", fontsize=8)
    ax.set_ylim(0, 1.05)
    ax.set_ylabel("success")
    ax.set_title(f"success per query type ({graph} graph)", fontsize=9)
    ax.legend(fontsize=7, loc="lower left")
    ax.grid(axis="y", alpha=0.3)
    return _png(fig)


def plot_tokens(doc: dict) -> bytes:
    """Prompt and completion tokens per query, per graph and variant."""
    labels, prompt, completion = [], [], []
    for g, per in doc["summary"].items():
        for v, s in per.items():
            labels.append(f"{g}: {v}")
            prompt.append(s["prompt_tokens_per_query"])
            completion.append(s["completion_tokens_per_query"])
    fig, ax = plt.subplots(figsize=(6.5, 0.4 * len(labels) + 1.2))
    y = range(len(labels))
    ax.barh(list(y), prompt, label="prompt")
    ax.barh(list(y), completion, left=prompt, label="completion")
    ax.set_yticks(list(y), labels, fontsize=7)
    ax.invert_yaxis()
    ax.set_xlabel("tokens per query")
    ax.legend(fontsize=7)
    return _png(fig)


def plot_stability(doc: dict, graph: str = "gt") -> bytes:
    """Agreement of the answer over the R repeats, per query type (full descriptions)."""
    per = doc["summary"][graph]
    s = per.get("full") or next(iter(per.values()))
    st = s["stability_per_type"] or {}
    fig, ax = plt.subplots(figsize=(6, 3.2))
    ax.bar(list(st), list(st.values()))
    ax.set_ylim(0, 1.05)
    ax.set_ylabel(f"agreement over R = {doc['config']['repeats']}")
    ax.tick_params(axis="x", rotation=30, labelsize=8)
    return _png(fig)


def write_report(doc: dict, out_dir: str | os.PathLike) -> dict[str, Path]:
    """results.json, report.md and the PNG plots, written atomically into `out_dir`."""
    from scenes.io import atomic_write

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {"results.json": out / "results.json", "report.md": out / "report.md"}
    atomic_write(paths["results.json"], (json.dumps(doc, indent=1) + "\n").encode())
    for g in doc["summary"]:
        paths[f"success_{g}.png"] = out / f"success_{g}.png"
        atomic_write(paths[f"success_{g}.png"], plot_success(doc, g))
    paths["tokens.png"] = out / "tokens.png"
    atomic_write(paths["tokens.png"], plot_tokens(doc))
    if doc["config"]["repeats"] > 1:
        paths["stability.png"] = out / "stability.png"
        atomic_write(paths["stability.png"], plot_stability(doc))
    atomic_write(paths["report.md"], markdown(doc).encode())
    return paths


def effect_lines(effects: dict) -> list[str]:
    names = {"object_descriptions": "object descriptions (layer 2)", "room_descriptions": "room descriptions (layer 3)"}
    return [f"- {names[k]}: success {e['with']:.3f} with, {e['without']:.3f} without ({e['difference']:+.3f})"
            for k, e in effects.items()]


def markdown(doc: dict) -> str:
    """The Markdown report of a results document."""
    c = doc["config"]
    llm = doc.get("llm") or {}
    graphs = list(doc["summary"])
    lines = ["# Semantic search and task queries", "",
             f"{len(doc['scenes'])} scenes, {doc['queries']} queries "
             f"({', '.join(f'{t} {n}' for t, n in doc['queries_per_type'].items())}); graphs: {', '.join(graphs)}; "
             f"at most {c['max_steps']} steps and {c['max_tokens']} tokens per search, temperature "
             f"{c['temperature']:g}, R = {c['repeats']}.", ""]
    if llm:
        lines += [f"LLM `{llm.get('backend', '')}`: {llm.get('calls', 0)} calls, {llm.get('cached', 0)} answered from "
                  f"the cache, {llm.get('sent', 0)} sent.", ""]
    if doc["effects"]:
        lines += ["## Descriptions (ground-truth graph)", ""] + effect_lines(doc["effects"]) + [""]
    for g in graphs:
        per = doc["summary"][g]
        variants = list(per)
        types = list(per[variants[0]]["per_type"])
        lines += [f"## Success per query type: {g} graph", "", f"![success](success_{g}.png)", "",
                  "| query type | " + " | ".join(variants) + " |", "|---|" + "---:|" * len(variants)]
        for t in types:
            lines.append(f"| {t} | " + " | ".join(_f(per[v]["per_type"].get(t)) for v in variants) + " |")
        lines.append("| **all** | " + " | ".join(f"**{per[v]['success']:.3f}**" for v in variants) + " |")
        lines += ["", "| measure | " + " | ".join(variants) + " |", "|---|" + "---:|" * len(variants)]
        rows = [("R@1", "r_at_1"), ("R@3", "r_at_3"), ("MRR", "mrr"), ("correct none", "none_accuracy"),
                ("planning success", "planning_success"), ("LLM calls per query", "calls_per_query"),
                ("prompt tokens per query", "prompt_tokens_per_query"),
                ("completion tokens per query", "completion_tokens_per_query"),
                ("rooms expanded per query", "expanded_per_query"), ("stability (answer agreement)", "stability")]
        for name, key in rows:
            fmt = ".1f" if "tokens" in key else ".3f"
            lines.append(f"| {name} | " + " | ".join(_f(per[v][key], fmt) for v in variants) + " |")
        for level in ("floor", "room", "object"):
            lines.append(f"| accuracy at the {level} level | "
                         + " | ".join(_f(per[v]["levels"][level]) for v in variants) + " |")
        lines += ["", "Failed searches and wrong answers by reason:", "", "| reason | " + " | ".join(variants) + " |",
                  "|---|" + "---:|" * len(variants)]
        reasons = sorted({r for v in variants for r in per[v]["failures"]})
        for r in reasons:
            lines.append(f"| {r} | " + " | ".join(str(per[v]["failures"].get(r, 0)) for v in variants) + " |")
        lines.append("")
    gap = doc.get("gap")
    if gap:
        lines += [f"## Built graph against the ground-truth graph ({gap['variant']})", "",
                  f"Success {gap['gt']:.3f} on the ground-truth graph, {gap['built']:.3f} on the built graph: the gap "
                  f"{gap['gap']:+.3f} is what perception costs, apart from reasoning.", "",
                  "| query type | ground truth | built | gap |", "|---|---:|---:|---:|"]
        for t, r in gap["per_type"].items():
            lines.append(f"| {t} | {_f(r['gt'])} | {_f(r['built'])} | {_f(r['gap'], '+.3f')} |")
        lines.append("")
    lines += ["## Tokens per query", "", "![tokens](tokens.png)", ""]
    if c["repeats"] > 1:
        lines += ["## Stability", "", "![stability](stability.png)", ""]
    return "\n".join(lines)


def run_section(q: dict) -> list[str]:
    """The lines a run's report.md gets from its metrics' ``queries`` entry."""
    lines = ["## Semantic search and task queries", "",
             f"{q['queries']} queries on the {q['graph']} graph: success {q['success']:.3f} (ground-truth graph "
             f"{q['success_gt']:.3f}, gap {q['gap']:+.3f}); correct none {_f(q['none_accuracy'])}, planning "
             f"{_f(q['planning_success'])}; {q['calls_per_query']:.2f} LLM calls and {q['tokens_per_query']:.0f} "
             "tokens per query.", ""]
    lines += effect_lines(q.get("effects") or {})
    lines += ["", "| query type | success |", "|---|---:|"]
    lines += [f"| {t} | {_f(v)} |" for t, v in q["per_type"].items()]
    if q["failures"]:
        lines += ["", "Failures: " + ", ".join(f"{k} {v}" for k, v in q["failures"].items()) + "."]
    return lines + [""]
