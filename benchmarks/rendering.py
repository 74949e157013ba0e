"""Rendering speed per backend, in full frames (rgb, depth, semantic and instance) per second.

Renders the furnished 2-floor apartment (seed 3, 12 rooms) with its ceiling lamps along a path
through the rooms: in each room, in order, the camera stands 1.2 m above the floor at the room's
centre and turns through five headings, pitched down 15 degrees (60 poses for 12 rooms). Each
backend runs in its own subprocess (EGL and OSMesa cannot share a process) and is timed at
320x240 and 640x480 after a few warm-up frames; the build time (lighting bake, textures, upload,
context) is reported apart. Beside frames per second, "cpu ms" is the CPU time the process spent
per frame (all its threads, llvmpipe's included), which a busy shared machine disturbs less than
wall time; `--no-textures` draws every surface in its flat mean colour, for comparison.

    .venv/bin/python benchmarks/rendering.py [--frames N] [--backends egl,osmesa,tiny] [--no-textures]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import subprocess
import sys
import time

import numpy as np

from scenes import ApartmentSpec, generate
from sensors.camera import Intrinsics
from sensors.render.lighting import bake
from sensors.render.registry import RENDERERS
from simharness.scene_render import render_meshes, room_lights

SIZES = [(320, 240), (640, 480)]
#: TinyRenderer is several times slower; fewer frames keep the run short.
DEFAULT_FRAMES = {"egl": 60, "osmesa": 60, "tiny": 20}
WARMUP = 3
HFOV_DEG = 70.0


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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--frames", type=int, default=None, help="frames per cell (default: 60, tiny 20)")
    ap.add_argument("--backends", default="egl,osmesa,tiny", help="comma-separated backends (default: all)")
    ap.add_argument("--no-textures", action="store_true", help="draw flat mean colours (no material textures)")
    ap.add_argument("--worker", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        worker(args.worker, args.frames, not args.no_textures)
        return
    kinds = [k.strip() for k in args.backends.split(",") if k.strip()]
    unknown = [k for k in kinds if k not in RENDERERS]
    if unknown:
        ap.error(f"unknown backends {unknown}; known: {', '.join(RENDERERS)}")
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
