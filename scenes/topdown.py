"""A top-down PNG map of a scene: the footprint's outline, rooms coloured and labelled, walls, doors
(open-plan openings dashed, the entrance marked), windows, stairs and objects."""

from __future__ import annotations

import io
import math
import os

import matplotlib

matplotlib.use("Agg")  # headless: never needs a display
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Polygon as MplPolygon  # noqa: E402
from matplotlib.patches import Rectangle  # noqa: E402

from scenes.io import atomic_write  # noqa: E402
from scenes.model import Scene  # noqa: E402
from scenes.room_types import STANFORD_ROOM_TYPES, room_type  # noqa: E402

_CMAP = plt.get_cmap("tab20")
ROOM_COLORS = {name: _CMAP(i % 20) for i, name in enumerate(STANFORD_ROOM_TYPES)}


def render_map(scene: Scene, *, dpi: int = 120) -> bytes:
    """PNG bytes of the map: one panel per floor, side by side."""
    n = len(scene.floors)
    fp = scene.plan.get("footprint") or _extent(scene)
    w_in = max(4.0, fp[0] * 0.75)
    h_in = max(3.5, fp[1] * 0.75)
    fig, axes = plt.subplots(1, n, figsize=(w_in * n, h_in + 0.6), squeeze=False)
    for ax, floor in zip(axes[0], scene.floors):
        draw_floor(ax, scene, floor)
    fig.suptitle(f"seed {scene.seed}: {len(scene.rooms)} rooms, {len(scene.objects)} objects", fontsize=11)
    fig.tight_layout()
    buf = io.BytesIO()
    # Fixed metadata so that the same scene gives the same bytes.
    fig.savefig(buf, format="png", dpi=dpi, metadata={"Software": None})
    plt.close(fig)
    return buf.getvalue()


def write_map(scene: Scene, path: str | os.PathLike) -> None:
    atomic_write(path, render_map(scene))


def _extent(scene: Scene) -> tuple[float, float]:
    pts = np.array([p for r in scene.rooms for p in r.polygon])
    return float(pts[:, 0].max()), float(pts[:, 1].max())


def draw_floor(ax, scene: Scene, floor) -> None:
    """Draw one floor of `scene` onto the matplotlib axes `ax` (rooms, walls, doors, windows, stairs,
    objects, labels), in world metres."""
    rooms = [r for r in scene.rooms if r.floor == floor.id]
    for r in rooms:
        ax.add_patch(MplPolygon(r.polygon, closed=True, facecolor=(*ROOM_COLORS[r.label][:3], 0.35),
                                edgecolor="none", zorder=1))
    for w in scene.walls:
        lo, hi = w.aabb
        if w.floor == floor.id and lo[2] <= floor.elevation + 1e-6:  # lintels above doors would hide them
            ax.add_patch(Rectangle(lo[:2], hi[0] - lo[0], hi[1] - lo[1], facecolor="#222222", edgecolor="none", zorder=3))
    outlines = scene.plan.get("outlines") or []
    if floor.index < len(outlines):
        ax.add_patch(MplPolygon(outlines[floor.index], closed=True, facecolor="none", edgecolor="#888888",
                                linewidth=0.8, linestyle=":", zorder=2))
    for w in scene.windows:
        if w.floor != floor.id:
            continue
        x, y = w.center[:2]
        half = w.width / 2
        seg = ([x - half, x + half], [y, y]) if w.axis == "x" else ([x, x], [y - half, y + half])
        ax.plot(*seg, color="#6ec6ff", linewidth=3.5, solid_capstyle="butt", zorder=4)
    for d in scene.doors:
        if d.floor != floor.id:
            continue
        x, y = d.center[:2]
        half = d.width / 2
        seg = ([x - half, x + half], [y, y]) if d.axis == "x" else ([x, x], [y - half, y + half])
        if d.kind == "opening":
            ax.plot(*seg, color="#e07b00", linewidth=1.5, linestyle=(0, (3, 2)), zorder=4)
        elif d.kind == "entrance":
            ax.plot(*seg, color="#c00000", linewidth=4, solid_capstyle="butt", zorder=4)
            ax.text(x, y, "entrance", fontsize=6, color="#c00000", ha="center", va="center", zorder=8,
                    rotation=0 if d.axis == "x" else 90,
                    bbox=dict(boxstyle="round,pad=0.1", facecolor="white", alpha=0.8, edgecolor="none"))
        else:
            ax.plot(*seg, color="#e07b00", linewidth=3, solid_capstyle="butt", zorder=4)
    for s in scene.stairs:
        lo, hi = s.aabb
        if any(r.id == s.rooms[0] for r in rooms):
            ax.add_patch(Rectangle(lo[:2], hi[0] - lo[0], hi[1] - lo[1], facecolor="#bbbbbb", edgecolor="#555555",
                                   hatch="---", zorder=2))
            ax.text((lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, "stairs up", rotation=90, ha="center", va="center",
                    fontsize=6, zorder=6)
        if any(r.id == s.rooms[1] for r in rooms):
            (x0, y0), (x1, y1) = s.opening
            ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, facecolor="#666666", edgecolor="#222222",
                                   hatch="xx", zorder=2))
            ax.text((x0 + x1) / 2, (y0 + y1) / 2, "stairwell", rotation=90, ha="center", va="center",
                    fontsize=6, color="white", zorder=6)
    ids = {r.id for r in rooms}
    objs = [o for o in scene.objects if o.room in ids]
    objs.sort(key=lambda o: o.aabb[1][2])  # things on top drawn over their supports
    for o in objs:
        corners = _corners(o.T_world_object, o.extents)
        face = np.array(o.rgb) / 255.0
        ax.add_patch(MplPolygon(corners, closed=True, facecolor=(*face, 0.85), edgecolor="black", linewidth=0.5,
                                zorder=5))
        cx, cy = o.T_world_object[:2, 3]
        ax.text(cx, cy, o.category, fontsize=5, ha="center", va="center", zorder=7,
                bbox=dict(boxstyle="round,pad=0.1", facecolor="white", alpha=0.7, edgecolor="none"))
    for r in rooms:
        x0, y0, x1, y1 = r.bounds
        name = " + ".join(room_type(t).title for t in r.labels)
        ax.text((x0 + x1) / 2, y1 - 0.12, f"{r.id} {name}", ha="center", va="top", fontsize=7, weight="bold",
                zorder=8, bbox=dict(boxstyle="round,pad=0.15", facecolor=ROOM_COLORS[r.label], alpha=0.9,
                                    edgecolor="none"))
    fp = scene.plan.get("footprint") or _extent(scene)
    ax.set_xlim(-0.3, fp[0] + 0.3)
    ax.set_ylim(-0.3, fp[1] + 0.3)
    ax.set_aspect("equal")
    ax.set_title(f"{floor.id} (floor {floor.index}, z = {floor.elevation:.2f} m)", fontsize=9)
    ax.set_xlabel("x (m)", fontsize=7)
    ax.set_ylabel("y (m)", fontsize=7)
    ax.tick_params(labelsize=6)


def _corners(T: np.ndarray, extents: np.ndarray) -> np.ndarray:
    w, d = extents[0] / 2, extents[1] / 2
    local = np.array([[-w, -d], [w, -d], [w, d], [-w, d]])
    yaw = math.atan2(T[1, 0], T[0, 0])
    c, s = math.cos(yaw), math.sin(yaw)
    return local @ np.array([[c, s], [-s, c]]) + T[:2, 3]
