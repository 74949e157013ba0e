"""The task study's outputs: episodes.jsonl, results.json, report.md, a map of paths per scene.

``episodes.jsonl`` holds one row per executed episode (arm, query, type, start and final pose,
targets, success flags, path length, geodesic, SPL, SoftSPL, steps, collisions, failure class,
answer, LLM calls and tokens); ``results.json`` the summaries per arm and per query type, the
episodes made and those left out by reason; ``report.md`` their tables and ``paths-<scene>.png``,
the true paths of a sample of episodes drawn on the scene's floors (successes green, failures red,
a start a dot, a stop a cross). Nothing in them depends on the time or the thread count.
"""

from __future__ import annotations

import json
import os
from collections import Counter
from dataclasses import asdict
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from scenes.io import atomic_write  # noqa: E402
from scenes.topdown import draw_floor  # noqa: E402
from simharness.evaluation.report_plots import _png  # noqa: E402
from simharness.evaluation.tasks.episodes import EPISODE_TYPES, INFEASIBLE  # noqa: E402
from simharness.evaluation.tasks.score import FAILURES, THRESHOLDS, summarise  # noqa: E402
from simharness.evaluation.tasks.study import ORACLE_ARM, TaskStudyResult  # noqa: E402

SCHEMA = "simharness.eval_tasks/1"
#: Episodes drawn on a scene's map, per arm drawn.
SAMPLE = 8


def arms(rows: list[dict]) -> list[str]:
    """The arms of `rows`, in the order they ran."""
    return list(dict.fromkeys(r["arm"] for r in rows))


def results(result: TaskStudyResult, settings: dict | None = None) -> dict:
    """results.json: the config, the episodes made and left out, and every arm's summary; with
    `settings`, those the command composed (what ``eval-tasks --config results.json`` repeats)."""
    rows = result.rows
    made = Counter(e.type for s in result.episode_sets for e in s.episodes)
    left = Counter()
    left_by_type: dict[str, Counter] = {}
    for s in result.episode_sets:
        left.update(s.infeasible)
        for t, c in s.infeasible_by_type.items():
            left_by_type.setdefault(t, Counter()).update(c)
    summary = {}
    for arm in arms(rows):
        mine = [r for r in rows if r["arm"] == arm]
        per_type = {t: {"episodes": len(x), "success": _mean(x, "success"), "spl": _mean(x, "spl")}
                    for t in EPISODE_TYPES if (x := [r for r in mine if r["type"] == t])}
        summary[arm] = {**summarise(mine), "per_type": per_type}
    # The thread count is how it ran, not what it measured: the bytes do not depend on it.
    config = {k: v for k, v in asdict(result.config).items() if k != "threads"}
    return {"schema": SCHEMA, "config": config, "scenes": [c.key for c in result.cases],
            "episodes": sum(made.values()), "episodes_per_type": {t: made[t] for t in EPISODE_TYPES if made[t]},
            "infeasible": {r: left.get(r, 0) for r in INFEASIBLE},
            "infeasible_per_type": {t: dict(sorted(c.items())) for t, c in sorted(left_by_type.items())},
            "oracle_arm": ORACLE_ARM if ORACLE_ARM in summary else None, "arms": summary, "llm": result.llm,
            **({"settings": settings} if settings is not None else {})}


def _mean(rows: list[dict], key: str) -> float | None:
    return round(sum(float(r[key]) for r in rows) / len(rows), 6) if rows else None


def write(result: TaskStudyResult, out: str | os.PathLike, settings: dict | None = None) -> dict[str, Path]:
    """Write every output of `result` into `out` (atomically, file by file); their paths by name
    (`settings` as `results` takes them)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    doc = results(result, settings)
    paths = {"episodes.jsonl": out / "episodes.jsonl", "results.json": out / "results.json"}
    atomic_write(paths["episodes.jsonl"], "".join(json.dumps(r, sort_keys=True) + "\n" for r in result.rows).encode())
    atomic_write(paths["results.json"], (json.dumps(doc, indent=1) + "\n").encode())
    (out / "episode-sets").mkdir(exist_ok=True)
    for s in result.episode_sets:
        s.write(out / "episode-sets" / f"{s.scene}.json")
    maps = []
    for case in result.cases:
        name = f"paths-{case.key}.png"
        atomic_write(out / name, plot_paths(case.scene, result, case.key))
        paths[name] = out / name
        maps.append(name)
    paths["report.md"] = out / "report.md"
    atomic_write(paths["report.md"], markdown(doc, maps).encode())
    return paths


def _drawn_arms(names: list[str]) -> list[str]:
    """The arms a map shows: the built graph's with the chosen LLM where there is one, and the oracle arm."""
    chosen = [a for a in names if not a.endswith("/oracle")]
    built = [a for a in chosen if a.startswith("built-graph")]
    out = (built or chosen)[:1] + ([ORACLE_ARM] if ORACLE_ARM in names else [])
    return list(dict.fromkeys(out)) or names[:1]


def plot_paths(scene, result: TaskStudyResult, key: str) -> bytes:
    """The floors of `scene`, one row per arm drawn, with the paths of up to `SAMPLE` episodes each."""
    rows = [r for r in result.rows if r["scene"] == key]
    drawn = _drawn_arms(arms(rows))
    floors = sorted(scene.floors, key=lambda f: f.index)
    fp = scene.plan.get("footprint") or (20.0, 12.0)
    fig, axes = plt.subplots(len(drawn), len(floors), squeeze=False,
                             figsize=(max(4.0, fp[0] * 0.5) * len(floors), (max(3.0, fp[1] * 0.5) + 0.5) * len(drawn)))
    for i, arm in enumerate(drawn):
        mine = [r for r in rows if r["arm"] == arm]
        # A spread of the arm's episodes: every n-th, so each query type and outcome has its chance.
        sample = mine[::max(1, len(mine) // SAMPLE)][:SAMPLE]
        for ax, floor in zip(axes[i], floors):
            draw_floor(ax, scene, floor)
            for r in sample:
                _draw_path(ax, result.trajectories.get((arm, r["episode"]), []), r, floor.index)
            ax.set_title(f"{arm}: floor {floor.index} ({sum(r['success'] for r in sample)} of {len(sample)} "
                         "drawn succeed)", fontsize=8)
    return _png(fig)


def _draw_path(ax, trajectory, row: dict, floor: int) -> None:
    color = "#1a9641" if row["success"] else "#d7191c"
    pts = np.array([(x, y) for k, x, y in trajectory if k == floor]).reshape(-1, 2)
    if len(pts):
        ax.plot(pts[:, 0], pts[:, 1], color=color, linewidth=1.2, alpha=0.85, zorder=9)
    k, x, y, _ = row["start"]
    if k == floor:
        ax.plot([x], [y], "o", color=color, markersize=4, zorder=10)
    k, x, y, _ = row["final"]
    if k == floor:
        ax.plot([x], [y], "x", color=color, markersize=6, markeredgewidth=1.5, zorder=10)
        ax.annotate(row["query"], (x, y), textcoords="offset points", xytext=(3, 3), fontsize=5, color=color,
                    zorder=11)


def _f(v, spec: str = ".3f") -> str:
    return "-" if v is None else format(v, spec)


def markdown(doc: dict, maps: list[str]) -> str:
    """report.md of a results document."""
    c, summary = doc["config"], doc["arms"]
    names = list(summary)
    made = ", ".join(f"{t} {n}" for t, n in doc["episodes_per_type"].items())
    left = ", ".join(f"{r} {n}" for r, n in doc["infeasible"].items() if n) or "none"
    lines = ["# Tasks executed by the robot", "",
             f"{len(doc['scenes'])} scenes, {doc['episodes']} episodes ({made}); left out as infeasible: {left}. "
             f"Success: STOP within {c['episodes']['success_distance']:g} m of a true target's footprint on its floor "
             f"(inside a target room), with at least {c['episodes']['min_pixels']} pixels of it in view; SPL with the "
             f"geodesic to that zone. Agent `{c['agent']}`, noise `{c['noise']}`.", "",
             "## Arms", "", "| arm | episodes | success | " + " | ".join(f"at {t:g} m" for t in THRESHOLDS)
             + " | no visibility check | SPL | SoftSPL | steps | collisions | LLM calls | tokens |",
             "|---|" + "---:|" * (9 + len(THRESHOLDS))]
    for a in names:
        s = summary[a]
        lines.append(f"| {a} | {s['episodes']} | {_f(s['success'])} | "
                     + " | ".join(_f(s["success_at"][f"{t:g}"]) for t in THRESHOLDS)
                     + f" | {_f(s['success_without_visibility'])} | {_f(s['spl'])} | {_f(s['soft_spl'])} | "
                     f"{_f(s['steps'], '.1f')} | {_f(s['collisions'], '.2f')} | {_f(s['calls'], '.2f')} | "
                     f"{_f(s['tokens'], '.0f')} |")
    types = [t for t in EPISODE_TYPES if any(t in summary[a]["per_type"] for a in names)]
    lines += ["", "## Success and SPL per query type", "", "| query type | " + " | ".join(names) + " |",
              "|---|" + "---:|" * len(names)]
    for t in types:
        cells = [summary[a]["per_type"].get(t) for a in names]
        lines.append(f"| {t} | " + " | ".join("-" if x is None else f"{x['success']:.3f} / {x['spl']:.3f}"
                                              for x in cells) + " |")
    lines += ["", "## Why episodes failed (the first class that holds, in this order)", "",
              "| failure | " + " | ".join(names) + " |", "|---|" + "---:|" * len(names)]
    for f in FAILURES:
        lines.append(f"| {f} | " + " | ".join(str(summary[a]["failures"][f]) for a in names) + " |")
    if doc["infeasible_per_type"]:
        lines += ["", "## Episodes left out", "", "| query type | " + " | ".join(INFEASIBLE) + " |",
                  "|---|" + "---:|" * len(INFEASIBLE)]
        for t, r in doc["infeasible_per_type"].items():
            lines.append(f"| {t} | " + " | ".join(str(r.get(x, 0)) for x in INFEASIBLE) + " |")
    lines += ["", "## Paths", ""] + [f"![{m}]({m})" for m in maps] + [""]
    return "\n".join(lines)


def run_section(t: dict) -> list[str]:
    """The lines a run's report.md gets from its metrics' ``tasks`` entry."""
    lines = ["## Tasks executed by the robot", "",
             f"{t['episodes']} episodes ({t['infeasible']} left out as infeasible): success {_f(t['success'])}, "
             f"SPL {_f(t['spl'])} on the {t['arm']} arm; the oracle arm {_f(t['success_oracle'])}, SPL "
             f"{_f(t['spl_oracle'])}.", "", "| arm | success | SPL |", "|---|---:|---:|"]
    lines += [f"| {a} | {_f(s['success'])} | {_f(s['spl'])} |" for a, s in t["arms"].items()]
    return lines + [""]
