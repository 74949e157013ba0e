"""Rendering speed per backend, in full frames (rgb, depth, semantic and instance) per second.

Renders the furnished 2-floor apartment (seed 3, 12 rooms) with its ceiling lamps along a path
through the rooms: in each room, in order, the camera stands 1.2 m above the floor at the room's
centre and turns through five headings, pitched down 15 degrees (60 poses for 12 rooms). Each
backend runs in its own subprocess (EGL and OSMesa cannot share a process) and is timed at
320x240 and 640x480 after a few warm-up frames; the build time (lighting bake, textures, upload,
context) is reported apart. Beside frames per second, "cpu ms" is the CPU time the process spent
per frame (all its threads, llvmpipe's included), which a busy shared machine disturbs less than
wall time; `--no-textures` draws every surface in its flat mean colour, for comparison.

With `--write`, the frames are also written into a dataset folder (rgb, depth, semantic and
instance PNGs, `sensors.dataset.DatasetWriter`) at 320x240 with the first backend given: frames
per second of the render alone, of render + write as it was before the writer threads (Pillow's
PNG encoder at level 6, each file in the render loop), and of render + write with 0, 1, 2 and 4
writer threads (`simharness render --writer-threads`). `--codecs` prints, per kind of image and
zlib level, the milliseconds and KiB of one PNG (`sensors.png`), beside Pillow's level 6. On a
busy machine give `--repeat R`: every cell is timed R times, interleaved, and the best is shown.

    .venv/bin/python benchmarks/rendering.py [--frames N] [--backends egl,osmesa,tiny] [--no-textures]
    .venv/bin/python benchmarks/rendering.py --write [--codecs] [--repeat 3] [--backends egl]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import subprocess
import sys
import tempfile
import time
import zlib
from pathlib import Path

import numpy as np

from scenes import ApartmentSpec, generate
from sensors.camera import Intrinsics
from sensors.dataset import DatasetWriter, atomic_write, depth_to_units, frame_name
from sensors.png import png_bytes
from sensors.frame import Frame
from sensors.png import CODECS, Deflate, encode_png
from sensors.render.lighting import bake
from sensors.render.registry import RENDERERS
from simharness.sim.scene_render import render_meshes, room_lights

SIZES = [(320, 240), (640, 480)]
#: TinyRenderer is several times slower; fewer frames keep the run short.
DEFAULT_FRAMES = {"egl": 60, "osmesa": 60, "tiny": 20}
WARMUP = 3
HFOV_DEG = 70.0
WRITE_SIZE = (320, 240)
#: Render + write cells of `--write`: None is the writer before threads, an int the writer threads.
WRITE_CELLS = (None, 0, 1, 2, 4)


def scene_inputs(textures: bool = True):
    scene = generate(ApartmentSpec(seed=3, floors=2, rooms=12))
    meshes = render_meshes(scene)
    if not textures:
        meshes = [dataclasses.replace(m, texture=None) for m in meshes]
    return scene, meshes, room_lights(scene)


def path_poses(scene) -> list[np.ndarray]:
    """(4, 4) T_world_camera poses (OpenCV axes) visiting every room: five headings per room."""
    floors = {f.id: f for f in scene.floors}
    poses = []
    pitch = np.radians(-15.0)
    for room in scene.rooms:
        x0, y0, x1, y1 = room.bounds
        eye = np.array([(x0 + x1) / 2, (y0 + y1) / 2, floors[room.floor].elevation + 1.2])
        for yaw in np.radians(np.arange(0.0, 360.0, 72.0)):
            forward = np.array([np.cos(pitch) * np.cos(yaw), np.cos(pitch) * np.sin(yaw), np.sin(pitch)])
            right = np.cross(forward, [0.0, 0.0, 1.0])
            right /= np.linalg.norm(right)
            T = np.eye(4)
            T[:3, :3] = np.column_stack([right, np.cross(forward, right), forward])
            T[:3, 3] = eye
            poses.append(T)
    return poses


def intrinsics(width: int, height: int) -> Intrinsics:
    f = (width / 2) / np.tan(np.radians(HFOV_DEG) / 2)
    return Intrinsics(width, height, f, f, (width - 1) / 2, (height - 1) / 2)


def worker(kind: str, frames: int, textures: bool) -> None:
    """Time backend `kind` in this process; prints one JSON line per image size."""
    scene, meshes, lights = scene_inputs(textures)
    poses = path_poses(scene)
    for width, height in SIZES:
        t0 = time.perf_counter()
        renderer = RENDERERS[kind](meshes, intrinsics(width, height), lights)
        build = time.perf_counter() - t0
        device = ""
        if kind in ("egl", "osmesa"):
            from OpenGL.GL import GL_RENDERER, glGetString

            device = glGetString(GL_RENDERER).decode()
        for T in poses[:WARMUP]:
            renderer.render(T)
        t0, c0 = time.perf_counter(), time.process_time()
        for i in range(frames):
            renderer.render(poses[i % len(poses)])
        elapsed, cpu = time.perf_counter() - t0, time.process_time() - c0
        renderer.close()
        print(json.dumps({"size": f"{width}x{height}", "fps": frames / elapsed, "ms": 1e3 * elapsed / frames,
                          "cpu_ms": 1e3 * cpu / frames, "build_s": build, "frames": frames, "device": device}),
              flush=True)


def _write_before(root: Path, frame: Frame) -> None:
    """A frame's files as `DatasetWriter.write` wrote them before its threads: Pillow level 6, in the loop."""
    stem = frame_name(frame.index)
    images = {"rgb": frame.rgb, "depth": depth_to_units(frame.depth), "semantic": frame.semantic,
              "instance": frame.instance}
    for folder, image in images.items():
        (root / folder).mkdir(parents=True, exist_ok=True)
        atomic_write(root / folder / f"{stem}.png", png_bytes(image))


def _time_write(renderer, poses, frames: int, cam: Intrinsics, threads: int | str | None) -> tuple[float, float]:
    """(wall s, cpu s) of `frames` frames rendered, and written: with `threads` writer threads, the
    old way (None), or not at all ("render")."""
    with tempfile.TemporaryDirectory(prefix="simharness-bench-") as tmp:
        root = Path(tmp)
        t0, c0 = time.perf_counter(), time.process_time()
        with DatasetWriter(root, cam, threads=threads if isinstance(threads, int) else 0) as writer:
            for i in range(frames):
                out = renderer.render(poses[i % len(poses)])
                if threads == "render":
                    continue
                frame = Frame(i, float(i), out.rgb, out.depth, out.semantic, out.instance, poses[i % len(poses)],
                              cam.K)
                if threads is None:
                    _write_before(root, frame)
                else:
                    writer.write(frame)
        return time.perf_counter() - t0, time.process_time() - c0


def write_worker(kind: str, frames: int, repeat: int) -> None:
    """Time render alone and render + write with backend `kind`; one JSON line per cell (best of `repeat`)."""
    scene, meshes, lights = scene_inputs(True)
    poses = path_poses(scene)
    cam = intrinsics(*WRITE_SIZE)
    renderer = RENDERERS[kind](meshes, cam, lights)
    for T in poses[:WARMUP]:
        renderer.render(T)
    cells = ("render", *WRITE_CELLS)
    best: dict = {}
    for _ in range(repeat):
        for cell in cells:
            wall, cpu = _time_write(renderer, poses, frames, cam, cell)
            if cell not in best or wall < best[cell][0]:
                best[cell] = (wall, cpu)
    renderer.close()
    for cell in cells:
        wall, cpu = best[cell]
        print(json.dumps({"cell": cell, "fps": frames / wall, "ms": 1e3 * wall / frames, "cpu_ms": 1e3 * cpu / frames,
                          "frames": frames}), flush=True)


def codec_worker(kind: str, repeat: int) -> None:
    """Milliseconds and KiB of one PNG per image kind and zlib level, over frames of backend `kind`."""
    scene, meshes, lights = scene_inputs(True)
    renderer = RENDERERS[kind](meshes, intrinsics(*WRITE_SIZE), lights)
    outs = [renderer.render(T) for T in path_poses(scene)[::6]]
    renderer.close()
    images = {"rgb": [o.rgb for o in outs], "depth": [depth_to_units(o.depth) for o in outs],
              "label": [o.semantic for o in outs] + [o.instance for o in outs]}
    codecs = {"pillow 6": None, **{f"zlib {lv}": Deflate(lv) for lv in (1, 2, 3, 6, 9)},
              "zlib 1 rle": Deflate(1, zlib.Z_RLE)}
    for image_kind, arrays in images.items():
        for name, codec in codecs.items():
            best = None
            for _ in range(repeat):
                t0 = time.process_time()
                size = sum(len(png_bytes(a) if codec is None else encode_png(a, codec)) for a in arrays)
                elapsed = time.process_time() - t0
                best = elapsed if best is None else min(best, elapsed)
            print(json.dumps({"kind": image_kind, "codec": name, "ms": 1e3 * best / len(arrays),
                              "kib": size / len(arrays) / 1024, "used": codec == CODECS[image_kind]}), flush=True)


def _rows(args, mode: str, kind: str) -> list[dict] | str:
    """JSON rows of a worker subprocess, or the reason it failed."""
    cmd = [sys.executable, __file__, "--worker", kind, "--mode", mode, "--repeat", str(args.repeat)]
    if args.frames:
        cmd += ["--frames", str(args.frames)]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    rows = [json.loads(line) for line in proc.stdout.splitlines() if line.startswith("{")]
    if proc.returncode != 0 or not rows:
        return (proc.stderr.strip().splitlines() or [f"exit status {proc.returncode}"])[-1]
    return rows


def print_write_table(args, kind: str) -> None:
    rows = _rows(args, "write", kind)
    w, h = WRITE_SIZE
    if isinstance(rows, str):
        print(f"{kind}: unavailable: {rows}")
        return
    print(f"\n{kind} at {w}x{h}, {rows[0]['frames']} frames per cell, best of {args.repeat}; full frames "
          f"(rgb, depth, semantic, instance) per second")
    print(f"{'':<44} {'fps':>6} {'ms':>6} {'cpu ms':>7}")
    names = {"render": "render alone", None: "render + write, before (Pillow 6, in the loop)"}
    for r in rows:
        label = names.get(r["cell"], f"render + write, {r['cell']} writer threads")
        print(f"{label:<44} {r['fps']:>6.1f} {r['ms']:>6.1f} {r['cpu_ms']:>7.1f}")


def print_codec_table(args, kind: str) -> None:
    rows = _rows(args, "codecs", kind)
    if isinstance(rows, str):
        print(f"{kind}: unavailable: {rows}")
        return
    print(f"\none PNG at {WRITE_SIZE[0]}x{WRITE_SIZE[1]} (CPU ms, best of {args.repeat}); * = the dataset writer's")
    print(f"{'kind':<6} " + " ".join(f"{r['codec']:>11}" for r in rows if r["kind"] == "rgb"))
    for image_kind in ("rgb", "depth", "label"):
        cells = [r for r in rows if r["kind"] == image_kind]
        print(f"{image_kind:<6} " + " ".join(f"{r['ms']:>4.1f}ms{'*' if r['used'] else ' '}{r['kib']:>4.0f}K"
                                              for r in cells))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--frames", type=int, default=None, help="frames per cell (default: 60, tiny 20)")
    ap.add_argument("--backends", default="egl,osmesa,tiny", help="comma-separated backends (default: all)")
    ap.add_argument("--no-textures", action="store_true", help="draw flat mean colours (no material textures)")
    ap.add_argument("--write", action="store_true", help="time render + write at 320x240 (first backend)")
    ap.add_argument("--codecs", action="store_true", help="time PNG encoding per image kind and zlib level")
    ap.add_argument("--repeat", type=int, default=1, help="time every cell this many times, show the best")
    ap.add_argument("--worker", default=None, help=argparse.SUPPRESS)
    ap.add_argument("--mode", default="render", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.repeat < 1:
        ap.error(f"--repeat {args.repeat}: must be at least 1")
    if args.worker:
        if args.mode == "write":
            write_worker(args.worker, args.frames or DEFAULT_FRAMES[args.worker], args.repeat)
        elif args.mode == "codecs":
            codec_worker(args.worker, args.repeat)
        else:
            worker(args.worker, args.frames, not args.no_textures)
        return
    kinds = [k.strip() for k in args.backends.split(",") if k.strip()]
    unknown = [k for k in kinds if k not in RENDERERS]
    if unknown:
        ap.error(f"unknown backends {unknown}; known: {', '.join(RENDERERS)}")
    if args.write or args.codecs:
        if args.write:
            print_write_table(args, kinds[0])
        if args.codecs:
            print_codec_table(args, kinds[0])
        return
    scene, meshes, lights = scene_inputs(not args.no_textures)
    baked = bake(meshes, lights)
    print(f"apartment seed 3, 2 floors, 12 rooms: {len(meshes)} meshes, {sum(len(m.faces) for m in meshes)} faces "
          f"({baked.n_faces} after cutting into 0.5 m lighting cells), {len(baked.textures)} textures, "
          f"{len(lights)} lights, {len(path_poses(scene))} poses; {os.cpu_count()} CPUs")
    header = f"{'backend':<8} {'build s':>8} " + " ".join(f"{f'{w}x{h} fps':>13} {'ms':>6} {'cpu ms':>6}"
                                                          for w, h in SIZES)
    print(header)
    devices = {}
    for kind in kinds:
        frames = args.frames or DEFAULT_FRAMES[kind]
        proc = subprocess.run([sys.executable, __file__, "--worker", kind, "--frames", str(frames)]
                              + (["--no-textures"] if args.no_textures else []), capture_output=True, text=True)
        rows = [json.loads(line) for line in proc.stdout.splitlines() if line.startswith("{")]
        if proc.returncode != 0 or len(rows) != len(SIZES):
            reason = (proc.stderr.strip().splitlines() or [f"exit status {proc.returncode}"])[-1]
            print(f"{kind:<8} unavailable: {reason}")
            continue
        cells = " ".join(f"{r['fps']:>13.1f} {r['ms']:>6.1f} {r['cpu_ms']:>6.1f}" for r in rows)
        print(f"{kind:<8} {rows[0]['build_s']:>8.2f} {cells}   ({rows[0]['frames']} frames per cell)")
        if rows[0]["device"]:
            devices[kind] = rows[0]["device"]
    for kind, device in devices.items():
        print(f"{kind}: GL_RENDERER = {device}")


if __name__ == "__main__":
    main()
