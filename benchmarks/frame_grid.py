"""A contact sheet of what the camera sees: a grid of rendered frames of one generated apartment.

Renders evenly spaced frames of the default robot tours (as `simharness render` tours the
apartment: one tour per floor, every room entered) and writes them, tiled in rows with a caption
line per frame (frame number, room), to one PNG. With ``--labels`` each frame is followed by its
semantic image in false colour, to check at a glance that colour and labels line up.

    .venv/bin/python benchmarks/frame_grid.py [--seed 3] [--floors 2 --rooms 12] [--frames 12]
        [--cols 4] [--size 320x240] [--renderer egl] [--labels] [--out out/frame-grid.png]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw
from shapely.geometry import Point, Polygon

from scenes import ApartmentSpec, generate
from sensors.camera import camera
from sensors.render.registry import RENDERERS, make_renderer
from simharness.sim.robot import RobotConfig
from simharness.sim.scene_render import render_meshes, room_lights
from simharness.sim.trajectory import plan_tours
from simharness.sim.world import World

CAPTION_PX = 14


def false_colour(semantic: np.ndarray) -> np.ndarray:
    """(H, W, 3) uint8: a fixed, well-spread colour per category id, black for 0."""
    ids = semantic.astype(np.uint32)
    rgb = np.stack([(ids * 97) % 256, (ids * 57 + 80) % 256, (ids * 151 + 160) % 256], axis=-1).astype(np.uint8)
    rgb[semantic == 0] = 0
    return rgb


def room_at(scene, T: np.ndarray) -> str:
    """The id and label of the room whose polygon holds the camera of `T` (on its floor), or '?'.
    The polygon, not its bounds: an L-shaped corridor's bounds hold the rooms in its corner."""
    x, y, z = T[:3, 3]
    floors = {f.id: f for f in scene.floors}
    for r in scene.rooms:
        f = floors[r.floor]
        if f.elevation <= z <= f.elevation + f.height and Polygon(r.polygon).covers(Point(x, y)):
            return f"{r.id} {r.label}"
    return "?"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seed", type=int, default=3)
    ap.add_argument("--floors", type=int, default=2)
    ap.add_argument("--rooms", type=int, default=12)
    ap.add_argument("--frames", type=int, default=12, help="frames in the grid (default 12)")
    ap.add_argument("--cols", type=int, default=4)
    ap.add_argument("--size", default="320x240", help="frame size WxH (default 320x240)")
    ap.add_argument("--renderer", default="auto", choices=["auto", *RENDERERS])
    ap.add_argument("--labels", action="store_true", help="show each frame's semantic image beside it")
    ap.add_argument("--out", default="out/frame-grid.png")
    args = ap.parse_args()
    try:
        w, h = (int(v) for v in args.size.lower().split("x"))
    except ValueError:
        ap.error(f"--size {args.size!r}: expected WxH, e.g. 320x240")
    if args.frames < 1 or args.cols < 1:
        ap.error(f"--frames {args.frames} and --cols {args.cols}: both must be >= 1")
    scene = generate(ApartmentSpec(seed=args.seed, floors=args.floors, rooms=args.rooms))
    with World(scene) as world:
        tours = plan_tours(scene, world, RobotConfig(), rng_or_seed=args.seed)
    poses = [T for tour in tours for T in tour.poses]
    picks = np.linspace(0, len(poses) - 1, min(args.frames, len(poses))).round().astype(int)
    tiles = []
    renderer = make_renderer(args.renderer, render_meshes(scene), camera("femto-bolt", (w, h)), room_lights(scene))
    try:
        for i in picks:
            out = renderer.render(poses[i])
            views = [out.rgb] + ([false_colour(out.semantic)] if args.labels else [])
            tile = Image.new("RGB", (w * len(views), h + CAPTION_PX))
            for k, view in enumerate(views):
                tile.paste(Image.fromarray(view), (k * w, CAPTION_PX))
            ImageDraw.Draw(tile).text((2, 1), f"#{i} {room_at(scene, poses[i])}", fill=(255, 255, 255))
            tiles.append(tile)
    finally:
        name = renderer.name
        renderer.close()
    cols = min(args.cols, len(tiles))
    rows = -(-len(tiles) // cols)
    tw, th = tiles[0].size
    sheet = Image.new("RGB", (cols * tw, rows * th), (40, 40, 40))
    for k, tile in enumerate(tiles):
        sheet.paste(tile, ((k % cols) * tw, (k // cols) * th))
    path = Path(args.out)
    path.parent.mkdir(parents=True, exist_ok=True)
    sheet.save(path)
    print(f"{path}: {len(tiles)} of {len(poses)} frames of seed {args.seed} ({len(scene.floors)} floors, "
          f"{len(scene.rooms)} rooms), {w}x{h}, renderer {name}")


if __name__ == "__main__":
    main()
