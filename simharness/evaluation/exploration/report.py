"""The exploration's part of report.md: its curves beside the ground-truth tour's, and what it did."""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from scenes.io import atomic_write  # noqa: E402
from simharness.evaluation.exploration.curves import CURVES  # noqa: E402
from simharness.evaluation.exploration.stage import CURVES_FILE, RECORD_FILE  # noqa: E402
from simharness.evaluation.report_plots import _png  # noqa: E402

PLOT_FILE = "curves.png"
_TITLES = {"coverage": "coverage (true free space mapped free)", "precision": "free-space precision",
           "objects_seen": "objects seen (>= N pixels)", "objects_mapped": "objects mapped (scorer's match)",
           "rooms_discovered": "rooms discovered", "rooms_segmented": "rooms segmented"}
#: The x axes drawn, in the plot's columns' order.
_AXES = (("metres", "metres driven"), ("actions", "actions (frames after the first)"))


def plot_curves(doc: dict) -> bytes:
    """One row per curve, one column per axis (metres, actions): the policy's line, the tour's dashed."""
    fig, grid = plt.subplots(len(CURVES), len(_AXES), figsize=(9, 2.1 * len(CURVES)), squeeze=False)
    runs = [(doc["policy"], doc["explored"], "-")]
    if doc.get("reference"):
        runs.append(("tour (reference)", doc["reference"], "--"))
    for row, curve in zip(grid, CURVES):
        for ax, (axis, label) in zip(row, _AXES):
            for name, run, style in runs:
                ys = [float("nan") if v is None else v for v in run["curves"][curve]]
                ax.plot(run["axes"][axis], ys, style, label=name)
            ax.set_ylim(0, 1.02)
            ax.set_xlabel(label, fontsize=8)
            ax.set_title(_TITLES[curve], fontsize=8)
            ax.grid(alpha=0.3)
            ax.tick_params(labelsize=7)
    grid[0][0].legend(fontsize=7, loc="lower right")
    return _png(fig)


def run_section(out: str | Path) -> list[str]:
    """report.md lines on the exploration of the run folder `out` (curves.json, exploration.json);
    writes curves.png there."""
    out = Path(out)
    doc = json.loads((out / CURVES_FILE).read_text())
    rec = json.loads((out / RECORD_FILE).read_text())
    atomic_write(out / PLOT_FILE, plot_curves(doc))
    ref = doc.get("reference")
    changes = "; ".join(f"frame {c['frame']}: floor {c['from']} to {c['to']} ({c['how']})"
                        for c in rec["floor_changes"]) or "none"
    lines = ["## Exploration", "",
             f"Policy `{rec['policy']}`: {rec['frames']} frames, {rec['metres']:.1f} m driven, {rec['seconds']:.0f} s "
             f"simulated, {rec['collisions']} moves refused by the collision test; stopped: {rec['stopped']}.", "",
             f"Floor changes: {changes} (carried: the harness moved the robot to the other floor's stairs).", ""]
    if rec.get("reference"):
        r = rec["reference"]
        ratio = rec["metres"] / r["metres"] if r["metres"] else float("nan")
        lines += [f"The ground-truth tour: {r['frames']} frames, {r['metres']:.1f} m (the exploration drove "
                  f"{ratio:.2f} times as far).", ""]
    lines += ["| curve | final | tour's final |", "|---|---:|---:|"]
    for c in CURVES:
        mine = doc["explored"]["final"][c]
        theirs = ref["final"][c] if ref else None
        lines.append(f"| {_TITLES[c]} | {_fmt(mine)} | {_fmt(theirs)} |")
    fm = doc["explored"].get("final_map")
    if fm:
        lines += ["", f"The final map on its own: coverage {_fmt(fm['coverage'])}, precision {_fmt(fm['precision'])} "
                      f"(the coverage curve counts what any earlier map held as free too)."]
    return lines + ["", f"![curves]({PLOT_FILE})", ""]


def _fmt(v) -> str:
    return "-" if v is None else f"{v:.3f}"
