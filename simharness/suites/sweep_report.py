"""A sweep's report.md and sweep.png: key metrics against each axis, mean over seeds with a band.

One row of plots per axis, one plot per metric group; in a product grid each combination of the
other axes' values is a line of its own. A band spans mean - std to mean + std over the seeds,
and every seed's value is a dot, so a reader sees both the spread and the trend.
"""

from __future__ import annotations

from pathlib import Path

from scenes.io import atomic_write
from scenes.spec import ApartmentSpec
from simharness.scene_source import SceneSource
from simharness.suites.sweep_axes import label

#: The plotted metric groups: (title, dotted keys). Trajectory error only where the runs scored one.
GROUPS: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("rooms", ("rooms.precision", "rooms.recall")),
    ("objects", ("objects.precision", "objects.recall")),
    ("mesh", ("mesh.accuracy", "mesh.completeness")),
    ("trajectory ATE (m)", ("trajectory.used.ate_rmse_m", "trajectory.odometry.ate_rmse_m")),
)
#: The columns of the report's table, with their headers.
TABLE: tuple[tuple[str, str], ...] = (
    ("rooms.precision", "rooms P"), ("rooms.recall", "rooms R"), ("rooms.count_error", "room count err"),
    ("objects.precision", "objects P"), ("objects.recall", "objects R"), ("mesh.accuracy", "mesh acc"),
    ("mesh.completeness", "mesh compl"), ("places.in_free_space", "places free"),
    ("trajectory.used.ate_rmse_m", "ATE (m)"),
)


def _cell_value(cell: dict, part: str, key: str):
    section, name = key.split(".", 1)
    return (cell[part].get(section) or {}).get(name)


def _numeric(values: list) -> bool:
    return all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values)


def _lines(axis: dict, results: dict, summary: dict) -> list[tuple[str, list[dict]]]:
    """The cells along `axis`: one (legend, cells in the axis's order) per setting of the other axes."""
    groups: dict[str, list[dict]] = {}
    for cell in summary["cells"]:
        if axis["name"] not in cell["conditions"]:
            continue
        rest = ", ".join(f"{k}={label(v)}" for k, v in cell["conditions"].items() if k != axis["name"])
        groups.setdefault(rest, []).append(cell)
    order = {v: i for i, v in enumerate(axis["values"])}
    return [(name, sorted(cells, key=lambda c: order[c["conditions"][axis["name"]]])) for name, cells in groups.items()]


def plot_sweep(results: dict, summary: dict) -> bytes:
    """sweep.png: a row per axis, a plot per metric group that the runs scored."""
    from simharness.evaluation.report_plots import _png, plt

    seeds_of = {}
    for r in results["runs"]:
        if r["status"] == "ok":
            seeds_of.setdefault(r["cell"], []).append(r["metrics"])
    groups = [(t, keys) for t, keys in GROUPS
              if any(_cell_value(c, "mean", k) is not None for c in summary["cells"] for k in keys)]
    axes = results["axes"]
    fig, grid = plt.subplots(len(axes), len(groups), figsize=(3.2 * len(groups), 2.8 * len(axes)), squeeze=False)
    for row, axis in zip(grid, axes):
        numeric = _numeric(axis["values"])
        x_of = {v: (v if numeric else i) for i, v in enumerate(axis["values"])}
        for ax, (title, keys) in zip(row, groups):
            for legend, cells in _lines(axis, results, summary):
                for key in keys:
                    _plot_metric(ax, cells, key, x_of, axis["name"], legend, seeds_of)
            ax.set_title(title, fontsize=9)
            ax.set_xlabel(axis["name"], fontsize=8)
            if not numeric:
                ax.set_xticks(list(x_of.values()), [label(v) for v in x_of], fontsize=7)
            ax.tick_params(labelsize=7)
            ax.grid(alpha=0.3)
            ax.legend(fontsize=6, loc="best")
    return _png(fig)


def _plot_metric(ax, cells: list[dict], key: str, x_of: dict, axis: str, legend: str, seeds_of: dict) -> None:
    pts = [(x_of[c["conditions"][axis]], _cell_value(c, "mean", key), _cell_value(c, "std", key) or 0.0, c)
           for c in cells if _cell_value(c, "mean", key) is not None]
    if not pts:
        return
    xs, means, stds = [p[0] for p in pts], [p[1] for p in pts], [p[2] for p in pts]
    name = key.split(".", 1)[1].replace(".ate_rmse_m", "") + (f" ({legend})" if legend else "")
    (line,) = ax.plot(xs, means, "o-", ms=3, label=name)
    ax.fill_between(xs, [m - s for m, s in zip(means, stds)], [m + s for m, s in zip(means, stds)],
                    color=line.get_color(), alpha=0.2, linewidth=0)
    for x, _, _, cell in pts:
        ys = [m[key] for m in seeds_of.get(cell["cell"], []) if m.get(key) is not None]
        ax.plot([x] * len(ys), ys, ".", ms=2, color=line.get_color(), alpha=0.6)


def _fmt(mean, std) -> str:
    if mean is None:
        return "-"
    if isinstance(mean, bool):
        return "yes" if mean else "no"
    return f"{mean:.3f}" + (f" ± {std:.3f}" if std else "")


def report_markdown(results: dict, summary: dict) -> str:
    """report.md: what was swept, the curves, and a table of mean ± std over seeds per cell."""
    base = results["base"]
    scene = SceneSource(ApartmentSpec.from_dict(base["scene"]["spec"]), base["scene"]["folder"])
    lines = ["# Sweep", "",
             f"{len(summary['cells'])} cells ({results['grid']} grid) x {len(results['seeds'])} seeds "
             f"({', '.join(map(str, results['seeds']))}) on {scene.describe()} at "
             f"{base['size'][0]}x{base['size'][1]}, {base['render']['robot']['fps']:g} frames/s, base noise "
             f"{base['render']['noise']}, poses {base['build']['poses']['mode']}, LLM {base['llm']}.", ""]
    lines += [f"- **{a['name']}**: {', '.join(label(v) for v in a['values'])}" for a in results["axes"]]
    lines += ["", "![metrics against each condition: mean over seeds, band mean ± std, dots the seeds](sweep.png)",
              ""]
    cols = [(k, h) for k, h in TABLE if any(_cell_value(c, "mean", k) is not None for c in summary["cells"])]
    lines += ["| cell | seeds | " + " | ".join(h for _, h in cols) + " |",
              "|---|---|" + "---|" * len(cols)]
    for c in summary["cells"]:
        row = [_fmt(_cell_value(c, "mean", k), _cell_value(c, "std", k)) for k, _ in cols]
        lines.append(f"| {c['cell']} | {len(c['seeds'])} | " + " | ".join(row) + " |")
    failed = [r for r in results["runs"] if r["status"] == "failed"]
    gated = [r for r in results["runs"] if r["status"] == "ok" and r["gate"]]
    if failed or gated:
        lines += ["", "## Runs left out or flagged", ""]
        lines += [f"- {r['cell']} seed {r['seed']}: failed: {r['error']}" for r in failed]
        lines += [f"- {r['cell']} seed {r['seed']}: quality gate: {r['gate']}" for r in gated]
    lines += ["", "Mean ± sample standard deviation over the seeds; every run's metrics in results.json, "
              "its folder under cells/.", ""]
    return "\n".join(lines)


def write_report(out: Path, results: dict, summary: dict) -> None:
    """Write report.md and sweep.png into `out` (sweep.png only when some run finished)."""
    if any(c["seeds"] for c in summary["cells"]):
        atomic_write(out / "sweep.png", plot_sweep(results, summary))
    else:
        (out / "sweep.png").unlink(missing_ok=True)
    atomic_write(out / "report.md", report_markdown(results, summary).encode())
