"""Draw a still of a rerun recording from the .rrd itself (read with rerun's RRD reader).

The README's picture of a recording comes from here because the rerun viewer does not draw on a
headless machine without a GPU (it starts on llvmpipe under Xvfb but presents nothing). It shows
what the recording holds: the top-down scene (ground-truth mesh, room outlines, object boxes and
labels, the graph's nodes and edges, the camera path) beside one frame's colour and depth.

    .venv/bin/python docs/recording_figure.py run.rrd docs/rerun_recording.png [--frame N]
"""

from __future__ import annotations

import argparse

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import rerun as rr  # noqa: E402


def columns(path: str) -> dict[str, list[dict]]:
    """Entity path -> its rows, each {column: value}, in the order logged."""
    out: dict[str, list[dict]] = {}
    for chunk in rr.chunk.RrdReader(path).stream():
        batch = chunk.to_record_batch()
        names = batch.schema.names
        values = {n: batch.column(n).to_pylist() for n in names}
        for i in range(batch.num_rows):
            out.setdefault(chunk.entity_path.lstrip("/"), []).append({n: values[n][i] for n in names})
    return out


def last(rows: list[dict], key: str):
    vals = [r[key] for r in rows if r.get(key) is not None]
    return vals[-1] if vals else None


def image(rows: list[dict], frame: int, kind: str) -> np.ndarray | None:
    found = [r for r in rows if r.get(f"{kind}:buffer") is not None and r.get("frame") == frame]
    fmt = last(rows, f"{kind}:format")
    if not found or fmt is None:
        return None
    f = fmt[0] if isinstance(fmt, list) else fmt
    buf = np.asarray(found[-1][f"{kind}:buffer"][0], dtype=np.uint8)
    if kind == "DepthImage":
        return buf.view(np.float32).reshape(f["height"], f["width"])
    return buf.reshape(f["height"], f["width"], -1)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("rrd")
    p.add_argument("png")
    p.add_argument("--frame", type=int, default=None, help="frame to show (default: the middle one)")
    args = p.parse_args()
    data = columns(args.rrd)
    fig = plt.figure(figsize=(13, 6), dpi=110)
    ax = fig.add_axes([0.02, 0.05, 0.55, 0.9])
    ax.set_facecolor("#1e1e24")
    verts = last(data.get("world/truth/mesh", []), "Mesh3D:vertex_positions")
    if verts is not None:
        v = np.asarray(verts)
        v = v[v[:, 2] < 2.0][::7]
        ax.scatter(v[:, 0], v[:, 1], s=0.2, c="#777780", linewidths=0)
    rooms = data.get("world/truth/rooms", [])
    strips, labels = last(rooms, "LineStrips3D:strips") or [], last(rooms, "LineStrips3D:labels") or []
    for strip, label in zip(strips, labels):
        s = np.asarray(strip)
        ax.plot(s[:, 0], s[:, 1], color="#4fc3f7", lw=1.5)
        ax.text(s[:, 0].mean(), s[:, 1].mean(), label, color="#4fc3f7", fontsize=9, ha="center")
    objs = data.get("world/truth/objects", [])
    for c, h, label in zip(last(objs, "Boxes3D:centers") or [], last(objs, "Boxes3D:half_sizes") or [],
                           last(objs, "Boxes3D:labels") or []):
        ax.add_patch(plt.Rectangle((c[0] - h[0], c[1] - h[1]), 2 * h[0], 2 * h[1], fill=False, ec="#ffb74d", lw=1))
        ax.text(c[0], c[1], label, color="#ffb74d", fontsize=6, ha="center", va="center")
    for strip in last(data.get("world/graph/edges", []), "LineStrips3D:strips") or []:
        s = np.asarray(strip)
        ax.plot(s[:, 0], s[:, 1], color="#81c784", lw=0.6, alpha=0.8)
    nodes = last(data.get("world/graph/nodes", []), "Points3D:positions")
    if nodes is not None:
        n = np.asarray(nodes)
        ax.scatter(n[:, 0], n[:, 1], s=6, c="#81c784")
    path = last(data.get("world/camera_path", []), "LineStrips3D:strips")
    if path:
        s = np.asarray(path[0])
        ax.plot(s[:, 0], s[:, 1], color="#e57373", lw=1.5)
    ax.set_aspect("equal")
    ax.set_title("world (top-down): truth mesh, rooms, objects; graph nodes and edges; camera path", fontsize=9)
    cam = data.get("world/camera/rgb", [])
    frames = sorted({r["frame"] for r in cam if r.get("frame") is not None})
    frame = args.frame if args.frame is not None else frames[len(frames) // 2]
    rgb, depth = image(cam, frame, "Image"), image(data.get("world/camera/depth", []), frame, "DepthImage")
    for k, (img, title) in enumerate(((rgb, f"world/camera/rgb, frame {frame}"),
                                      (depth, "world/camera/depth (m)"))):
        a = fig.add_axes([0.6, 0.52 - 0.47 * k, 0.38, 0.42])
        if img is not None:
            a.imshow(img, cmap="viridis" if k else None)
        a.set_title(title, fontsize=9)
        a.axis("off")
    fig.savefig(args.png)


if __name__ == "__main__":
    main()
