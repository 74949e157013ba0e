"""report.md of a run: metrics table, true and predicted room maps side by side, the confusion
matrix of room labels, time per stage. Plots are headless matplotlib PNGs with fixed metadata."""

from __future__ import annotations

import os
from pathlib import Path

import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.patches import Polygon as MplPolygon  # noqa: E402

from scenes.io import atomic_write  # noqa: E402
from scenes.model import Scene  # noqa: E402
from sg_pipeline.graph import Layer, SceneGraph  # noqa: E402
from simharness.evaluation.report_plots import _png  # noqa: E402

#: (metric key, what it is, format) rows of the headline table.
HEADLINE = (
    ("objects.precision", "objects: precision", "{:.3f}"),
    ("objects.recall", "objects: recall (of the objects seen)", "{:.3f}"),
    ("objects.label_accuracy", "objects: label accuracy", "{:.3f}"),
    ("objects.pointcloud_mean_error", "objects: point-cloud error (m)", "{:.4f}"),
    ("mesh.accuracy", "mesh: accuracy (5 cm)", "{:.3f}"),
    ("mesh.completeness", "mesh: completeness (5 cm)", "{:.3f}"),
    ("places.in_free_space", "places: in free space", "{:.3f}"),
    ("rooms.precision", "rooms: segmentation precision (Hydra)", "{:.3f}"),
    ("rooms.recall", "rooms: segmentation recall (Hydra)", "{:.3f}"),
    ("rooms.predicted", "rooms: predicted", "{}"),
    ("rooms.ground_truth", "rooms: ground truth", "{}"),
    ("rooms.label_accuracy", "rooms: label accuracy on labeled rooms", "{:.3f}"),
    ("rooms.label_coverage", "rooms: label coverage", "{:.3f}"),
    ("rooms.direct_label_accuracy", "rooms: direct classification accuracy", "{:.3f}"),
    ("rooms.direct_label_coverage", "rooms: direct classification coverage", "{:.3f}"),
    ("rooms.by_cues.objects.label_accuracy", "rooms, objects-only prompt: polling accuracy", "{:.3f}"),
    ("rooms.by_cues.objects.label_coverage", "rooms, objects-only prompt: polling coverage", "{:.3f}"),
    ("rooms.by_cues.objects.direct_label_accuracy", "rooms, objects-only prompt: direct accuracy", "{:.3f}"),
    ("rooms.by_cues.structure.label_accuracy", "rooms, objects + structure prompt: polling accuracy", "{:.3f}"),
    ("rooms.by_cues.structure.label_coverage", "rooms, objects + structure prompt: polling coverage", "{:.3f}"),
    ("rooms.by_cues.structure.direct_label_accuracy", "rooms, objects + structure prompt: direct accuracy", "{:.3f}"),
    ("rooms.object_parent_accuracy", "objects: parent room accuracy", "{:.3f}"),
    ("floors.accuracy", "floors: accuracy", "{:.3f}"),
    ("floors.room_floor_accuracy", "rooms: on the right floor", "{:.3f}"),
    ("floors.elevation_error", "floors: elevation error (m)", "{:.3f}"),
    ("trajectory.used.ate_rmse_m", "poses: ATE of the poses built on (m)", "{:.3f}"),
    ("trajectory.odometry.ate_rmse_m", "poses: ATE of the raw odometry (m)", "{:.3f}"),
)


def lookup(metrics: dict, key: str):
    """The value at a dotted key, or None."""
    cur = metrics
    for part in key.split("."):
        if not isinstance(cur, dict) or cur.get(part) is None:
            return None
        cur = cur[part]
    return cur


def plot_rooms(scene: Scene, graph: SceneGraph, best: dict[str, str | None]) -> bytes:
    """One row per floor: true rooms (left), predicted rooms (right, coloured as the true room
    they stand for; hatched where they stand for none), labels written in."""
    cmap = plt.get_cmap("tab20")
    color = {r.id: cmap(i % 20) for i, r in enumerate(scene.rooms)}
    pred = graph.nodes(Layer.ROOMS)
    floors = graph.nodes(Layer.FLOORS)
    n = len(scene.floors)
    fig, axes = plt.subplots(n, 2, figsize=(10, 4.2 * n), squeeze=False)
    for row, floor in zip(axes, scene.floors):
        gt = [r for r in scene.rooms if r.floor == floor.id]
        for r in gt:
            _poly(row[0], r.polygon, color[r.id], r.label.replace("_", " "))
        # Predicted rooms on the floor whose elevation is nearest this one.
        f_id = min(floors, key=lambda f: abs(f["elevation"] - floor.elevation))["id"] if floors else None
        for r in pred:
            parents = [m for m in graph.g.neighbors(r["id"]) if graph.g.nodes[m]["layer"] == Layer.FLOORS]
            if f_id is not None and parents and parents[0] != f_id:
                continue
            g = best.get(r["id"])
            text = (r.get("label") or "-").replace("_", " ")
            _poly(row[1], r.get("polygon") or [], color[g] if g else (0.8, 0.8, 0.8, 1.0), f"{r['id']}: {text}",
                  hatch=None if g else "//")
        row[0].set_title(f"{floor.id}: ground truth ({len(gt)} rooms)", fontsize=9)
        row[1].set_title(f"{floor.id}: predicted (label by polling; - none)", fontsize=9)
        for ax in row:
            ax.set_aspect("equal")
            ax.autoscale_view()
            ax.tick_params(labelsize=7)
    return _png(fig)


def _poly(ax, pts, color, text: str, hatch: str | None = None) -> None:
    pts = np.asarray(pts, float)
    if len(pts) < 3:
        return
    ax.add_patch(MplPolygon(pts, closed=True, facecolor=color, edgecolor="black", linewidth=0.8, alpha=0.75,
                            hatch=hatch))
    c = pts.mean(axis=0)
    ax.text(c[0], c[1], text, ha="center", va="center", fontsize=6)
    ax.update_datalim(pts)


def plot_confusion(confusion: dict[str, dict[str, int]]) -> bytes:
    """Rows: true labels; columns: predicted labels (``(none)`` where polling gave none)."""
    rows = sorted(confusion)
    cols = sorted({c for v in confusion.values() for c in v} - {"(none)"}) + ["(none)"]
    m = np.array([[confusion[r].get(c, 0) for c in cols] for r in rows], dtype=int).reshape(len(rows), len(cols))
    fig, ax = plt.subplots(figsize=(1.0 + 0.55 * len(cols), 1.0 + 0.4 * len(rows)))
    ax.imshow(m, cmap="Blues")
    ax.set_xticks(range(len(cols)), [c.replace("_", " ") for c in cols], rotation=45, ha="right", fontsize=7)
    ax.set_yticks(range(len(rows)), [r.replace("_", " ") for r in rows], fontsize=7)
    for i in range(len(rows)):
        for j in range(len(cols)):
            if m[i, j]:
                ax.text(j, i, str(m[i, j]), ha="center", va="center", fontsize=7,
                        color="white" if m[i, j] > m.max() / 2 else "black")
    ax.set_xlabel("predicted label", fontsize=8)
    ax.set_ylabel("true label", fontsize=8)
    return _png(fig)


def trajectory_section(traj: dict | None, poses: dict | None) -> list[str]:
    """report.md lines on the poses the pipeline built on against the simulator's, beside the raw
    odometry's (metrics.json ``trajectory``; graph.json ``poses``: how the pose pass went)."""
    if not traj:
        return []
    rows = [("poses built on", traj["used"]), ("raw odometry (poses_noisy.txt)", traj.get("odometry"))]
    f = lambda v, fmt: "-" if v is None else fmt.format(v)  # noqa: E731
    lines = ["## Trajectory", "",
             f"ATE: position RMSE after a {traj['alignment']} alignment; RPE: RMSE of the relative-motion error "
             f"over frames {traj['rpe_delta_frames']} apart on one floor segment.", "",
             "| poses | frames | ATE RMSE (m) | ATE max (m) | RPE translation (m) | RPE rotation (deg) |",
             "|---|---:|---:|---:|---:|---:|"]
    for name, e in rows:
        if e:
            lines.append(f"| {name} | {e['frames']} | {e['ate_rmse_m']:.4f} | {e['ate_max_m']:.4f} | "
                         f"{f(e['rpe_translation_m'], '{:.4f}')} | {f(e['rpe_rotation_deg'], '{:.3f}')} |")
    if traj.get("ate_ratio") is not None:
        lines += ["", f"ATE of the poses built on / ATE of the raw odometry: {traj['ate_ratio']:.3f}."]
    if poses and poses.get("used") == "corrected":
        lines += ["", f"Pose pass (mode `{poses['mode']}`): {poses['segments']} floor segments, "
                      f"{poses['visual_edges']} RGB-D odometry edges ({poses['wheel_only_edges']} steps on the wheels "
                      f"alone), {poses['loops_verified']} of {poses['loop_candidates']} loop candidates verified, "
                      f"{poses['loops_kept']} kept by the optimiser, {poses['floors_aligned']} floors turned to the "
                      f"first floor's wall direction."]
    elif poses:
        lines += ["", f"Poses as given (mode `{poses['mode']}`)."]
    return lines + [""]


def segmenter_line(graph: SceneGraph) -> str:
    """Which segmenter built `graph`, and whether it is an oracle (the run then says so)."""
    from sg_pipeline.segmentation.registry import is_oracle

    spec = graph.g.graph.get("config", {}).get("segmenter", "?")
    oracle = spec != "?" and is_oracle(spec)
    return f"Segmenter `{spec}`" + (" (oracle: the ground-truth masks, the upper bound of a real segmenter)."
                                    if oracle else ".")


def write_report(out: str | os.PathLike, scene: Scene, graph_path: Path, metrics: dict, config, seconds: dict,
                 build_seconds: dict, llm: dict, skipped: tuple[str, ...] = (), gate: str | None = None,
                 total: float | None = None) -> Path:
    """Write report.md, rooms.png and confusion.png into `out`; returns the report's path.

    LLM calls and failures come from ``metrics["llm"]`` (the run's one count); `gate` says why the
    run failed its quality gate, if it did. `total` is the stages' time with each moment counted
    once (stages that ran side by side overlap); by default the sum of `seconds`."""
    from simharness.evaluation.scoring import room_overlap

    out = Path(out)
    graph = SceneGraph.read(graph_path)
    lines = [f"# simharness run: seed {config.seed}, {config.scene.describe()}", "",
             f"{len(scene.floors)} floors, {len(scene.rooms)} rooms, {len(scene.objects)} objects; "
             f"{config.size[0]}x{config.size[1]} {config.camera} at {config.render.robot.fps:g} frames/s, noise "
             f"`{config.render.noise}`, LLM `{config.llm or 'none'}`, rooms by `{config.build.rooms.rule}`, labels by "
             f"`{config.build.annotation.method}`.", "",
             segmenter_line(graph), "", "## Metrics", "", "| metric | value |", "|---|---:|"]
    for key, name, fmt in HEADLINE:
        v = lookup(metrics, key)
        lines.append(f"| {name} | {'-' if v is None else fmt.format(v)} |")
    lines += ["", "Hydra reports room precision/recall of about 0.86/0.78 on real scans, HOV-SG about 0.84/0.84.", ""]
    lines += trajectory_section(metrics.get("trajectory"), graph.g.graph.get("poses"))
    if graph.nodes(Layer.ROOMS):
        best = room_overlap(scene, graph).best_gt()
        atomic_write(out / "rooms.png", plot_rooms(scene, graph, best))
        lines += ["## Rooms: ground truth and predicted", "", "![rooms](rooms.png)", ""]
        per = {r["id"]: r for r in (metrics.get("rooms") or {}).get("per_room", [])}
        lines += [f"Labels from the `{graph.nodes(Layer.ROOMS)[0].get('cues') or 'objects'}` prompt; the objects-only "
                  "prompt's beside them where both ran (polling / direct).", "",
                  "| room | floor | stands for | precision | stairs | label (polling) | votes | direct | "
                  "objects only | description |", "|---|---:|---|---:|:-:|---|---|---|---|---|"]
        gt = {r.id: r for r in scene.rooms}
        for r in graph.nodes(Layer.ROOMS):
            g = best.get(r["id"])
            votes = ", ".join(f"{k} {v}" for k, v in sorted((r.get("votes") or {}).items())) or "-"
            p = per.get(r["id"], {}).get("precision")
            objects = (r.get("by_cues") or {}).get("objects") if r.get("cues") != "objects" else None
            alone = f"{objects.get('polled_label') or '-'} / {objects.get('direct_label') or '-'}" if objects else "-"
            lines.append(f"| {r['id']} | {r.get('floor')} | {f'{g} ({gt[g].label})' if g else '-'} | "
                         f"{'-' if p is None else f'{p:.3f}'} | {'yes' if r.get('stairs') else ''} | "
                         f"{r.get('label') or '-'} | {votes} | {r.get('direct_label') or '-'} | {alone} | "
                         f"{(r.get('description') or '').replace('|', '/')} |")
        lines.append("")
        conf = (metrics.get("rooms") or {}).get("confusion") or {}
        if conf:
            atomic_write(out / "confusion.png", plot_confusion(conf))
            lines += ["## Confusion matrix of room labels (polling)", "", "![confusion](confusion.png)", ""]
    if metrics.get("queries"):
        from simharness.evaluation.queries.report import run_section

        lines += run_section(metrics["queries"])
    if metrics.get("tasks"):
        from simharness.evaluation.tasks.report import run_section as task_section

        lines += task_section(metrics["tasks"])
    lines += ["## Time per stage", "", "| stage | seconds |", "|---|---:|"]
    for stage, s in seconds.items():
        lines.append(f"| {stage}{' (from an earlier run)' if stage in skipped else ''} | {s:.1f} |")
    total = sum(seconds.values()) if total is None else total
    lines.append(f"| **total** | **{total:.1f}** |")
    if sum(seconds.values()) - total > 0.05:
        lines += ["", f"The build read the frames while they rendered: the total counts the "
                      f"{sum(seconds.values()) - total:.1f} s the two overlapped once."]
    if build_seconds:
        lines += ["", "Inside build:", "", "| step | seconds |", "|---|---:|"]
        lines += [f"| {k} | {v:.2f} |" for k, v in build_seconds.items()]
    if llm:
        lines += ["", f"LLM `{llm['backend']}`: {llm['sent']} requests sent, {llm['cached']} answered from the cache."]
    counts = metrics.get("llm") or {}
    if counts.get("failed"):
        per = ", ".join(f"{t or 'untitled'} {c['failed']} of {c['calls']}"
                        for t, c in (counts.get("by_template") or {}).items() if c.get("failed"))
        lines += ["", f"{counts['failed']} of {counts['calls']} LLM calls failed after retries ({per}); each is "
                      f"recorded on its node in graph.json."]
    if gate:
        lines += ["", f"**Quality gate failed**: {gate}."]
    path = out / "report.md"
    atomic_write(path, ("\n".join(lines) + "\n").encode())
    return path
