"""Acceptance of the rendered datasets: geometry, ray-cast depth, room coverage, determinism."""

import hashlib
import json
import subprocess
import sys
import time

import numpy as np
import pytest
from PIL import Image
from shapely import contains_xy
from shapely.geometry import Polygon

from scenes import ApartmentSpec, generate
from sensors.camera import camera
from sensors.dataset import DatasetReader
from simharness.cli import main
from simharness.sim.render_dataset import PARTIAL_NAME, WRITER_THREADS, RenderConfig, render_dataset
from simharness.sim.robot import RobotConfig
from simharness.sim.world import World

pytestmark = pytest.mark.heavy  # scheduled first (tests/conftest.py): workers finish together

SIZE = (160, 120)
ROBOT = RobotConfig(fps=1.0)  # few frames: the tests look at geometry, not at motion


@pytest.fixture(scope="module")
def scene(two_floor):
    """Seed 3's 2-floor, 12-room apartment (the session's: tests/conftest.py)."""
    return two_floor


@pytest.fixture(scope="module")
def dataset(scene, tmp_path_factory):
    out = tmp_path_factory.mktemp("ds")
    summary = render_dataset(scene, out, camera("femto-bolt", SIZE), RenderConfig(renderer="egl", robot=ROBOT))
    return summary, DatasetReader(out)


def _backproject(frame):
    h, w = frame.depth.shape
    v, u = np.mgrid[0:h, 0:w]
    K = frame.K
    z = frame.depth
    pts = np.stack([(u - K[0, 2]) * z / K[0, 0], (v - K[1, 2]) * z / K[1, 1], z], -1).reshape(-1, 3)
    T = frame.T_world_camera
    return (pts @ T[:3, :3].T + T[:3, 3]).reshape(h, w, 3)


def test_instance_pixels_fall_inside_their_objects_boxes(scene, dataset):
    _, ds = dataset
    boxes = {o.instance_id: o.aabb for o in scene.objects}
    shares = []
    for i in range(0, len(ds), 3):
        f, instance = ds.frame(i), ds.labels(i).instance
        world = _backproject(f)
        for inst in np.unique(instance):
            if inst == 0:
                continue
            sel = (instance == inst) & (f.depth > 0)
            if sel.sum() < 20:
                continue
            p = world[sel]
            lo, hi = boxes[int(inst)]
            inside = np.all((p >= lo - 0.02) & (p <= hi + 0.02), axis=1)
            shares.append(inside.mean())
    assert len(shares) > 20
    assert min(shares) >= 0.98, sorted(shares)[:5]


def test_depth_agrees_with_pybullet_ray_casts(scene, dataset):
    _, ds = dataset
    agree = []
    with World(scene) as world:
        for i in range(0, len(ds), max(1, len(ds) // 8)):
            f = ds.frame(i)
            rays = world.ray_depth(f.T_world_camera, ds.intrinsics, stride=2)
            ours = f.depth[::2, ::2]
            valid = (rays > 0) | (ours > 0)
            agree.append(np.mean(np.abs(rays[valid] - ours[valid]) < 0.01))
    assert min(agree) >= 0.95, agree


def test_every_room_is_seen(scene, dataset):
    summary, ds = dataset
    floor_id = next(c.id for c in scene.categories if c.name == "floor")
    seen = {r.id: 0 for r in scene.rooms}
    polys = {r.id: (Polygon(r.polygon), next(f.elevation for f in scene.floors if f.id == r.floor)) for r in scene.rooms}
    for i in range(len(ds)):
        f = ds.frame(i)
        sel = ds.labels(i).semantic == floor_id
        if not sel.any():
            continue
        p = _backproject(f)[sel]
        for rid, (poly, z) in polys.items():
            near = np.abs(p[:, 2] - z) < 0.05
            seen[rid] += int(contains_xy(poly, p[near, 0], p[near, 1]).sum())
    assert all(n > 50 for n in seen.values()), seen
    assert sorted(r for s in summary.segments for r in s["rooms"]) == sorted(seen)


def _digest(root):
    return {str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(root.rglob("*")) if p.is_file()}


def test_datasets_are_byte_identical(tmp_path):
    small = generate(ApartmentSpec(seed=1, floors=1, rooms=3))
    cam = camera("femto-bolt", (96, 72))
    for name in ("a", "b"):
        render_dataset(small, tmp_path / name, cam, RenderConfig(renderer="egl", robot=ROBOT, seed=5))
    assert _digest(tmp_path / "a") == _digest(tmp_path / "b")
    for name, seed in (("n1", 5), ("n2", 5), ("n3", 6)):
        render_dataset(small, tmp_path / name, cam, RenderConfig(renderer="egl", robot=ROBOT, noise="realistic",
                                                                 seed=seed))
    d1, d2, d3 = (_digest(tmp_path / n) for n in ("n1", "n2", "n3"))
    assert d1 == d2
    noisy = [k for k in d1 if k.startswith(("depth_noisy", "rgb_noisy", "detections")) or k == "poses_noisy.txt"]
    assert noisy and any(d1[k] != d3.get(k) for k in noisy)
    # Noise never touches the clean ground truth: the noisy run's clean frames are the noise-free run's.
    clean = _digest(tmp_path / "a")
    assert all(d2[k] == clean[k] for k in clean if k.startswith(("rgb/", "depth/", "semantic/", "instance/")))


def test_render_command(tmp_path, capsys):
    out = tmp_path / "ds"
    assert main(["render", "--seed", "2", "--floors", "1", "--rooms", "3", "--size", "96x72", "--renderer", "egl",
                 "--fps", "1", "--out", str(out), "--quiet"]) == 0
    text = capsys.readouterr().out
    assert "with egl at 96x72 (femto-bolt)" in text
    meta = json.loads((out / "render.json").read_text())
    ds = DatasetReader(out)
    assert meta["frames"] == len(ds) > 10 and meta["renderer"] == "egl"
    scene = json.loads((out / "scene.json").read_text())
    assert scene["seed"] == 2
    labels = json.loads((out / "categories.json").read_text())["categories"]
    # The label map is the scene's categories (however many the catalog has today).
    assert labels[0] == {"id": 1, "name": "wall", "kind": "structure"} and labels == scene["categories"]
    f = ds.frame(0)
    assert f.rgb.shape == (72, 96, 3) and f.depth.dtype == np.float32 and ds.labels(0).instance.dtype == np.uint16
    assert main(["render", "--out", str(tmp_path / "x")]) == 2
    assert "give --seed N (generate an apartment), --scene DIR (a scene folder) or --config FILE" in capsys.readouterr().err


KILLED = ["render", "--seed", "2", "--floors", "1", "--rooms", "3", "--size", "96x72", "--renderer", "egl",
          "--fps", "2", "--quiet"]


def test_a_killed_render_leaves_only_whole_pngs_and_renders_again(tmp_path, capsys):
    out = tmp_path / "killed"
    proc = subprocess.Popen([sys.executable, "-c", "import sys; from simharness.cli import main; "
                             "sys.exit(main(sys.argv[1:]))", *KILLED, "--out", str(out)])
    deadline = time.monotonic() + 120
    while proc.poll() is None and time.monotonic() < deadline and len(list(out.glob("rgb/*.png"))) < 3:
        time.sleep(0.005)
    proc.kill()
    assert proc.wait() == -9, "the render ended before it could be killed midway"
    frames = sorted(out.glob("*/[0-9]*.png"))
    assert len(frames) >= 3 and (out / PARTIAL_NAME).exists() and not (out / "render.json").exists()
    for path in frames:  # every frame file is whole: a PNG reader decodes all of it
        with Image.open(path) as im:
            im.load()
            assert im.size == (96, 72), path
    # The same command again renders the folder whole; without writer threads it is the same bytes
    # as a render with them.
    assert main([*KILLED, "--out", str(out), "--writer-threads", "0"]) == 0
    scene = generate(ApartmentSpec(seed=2, floors=1, rooms=3))
    threaded = render_dataset(scene, tmp_path / "threads", camera("femto-bolt", (96, 72)),
                              RenderConfig(renderer="egl", seed=2, robot=RobotConfig(fps=2.0)))
    assert WRITER_THREADS > 0 and threaded.frames > 20
    assert _digest(out) == _digest(tmp_path / "threads")
    capsys.readouterr()
    assert main([*KILLED, "--out", str(tmp_path / "x"), "--writer-threads", "-1"]) == 2
    assert "writer threads = -1: must be an integer from 0 (write in the render loop) to 64" in capsys.readouterr().err


def test_step_by_step_odometry_gives_the_rendered_tours_drift(scene):
    """The drift a render writes (one stream over the tours of both floors, the carry between them
    included) is what `OdometryStepper` reports when fed the same poses one at a time."""
    from sensors.noise import noise_preset
    from simharness.sim.render_dataset import _rng, _schedule
    from simharness.sim.trajectory import plan_tours

    noise = noise_preset("drift")
    tours = plan_tours(scene, robot=ROBOT, rng_or_seed=5)
    plan = _schedule(tours, ROBOT, noise, 5)
    assert len(plan.segments) == 2 and len(plan.poses) > 100
    stepper = noise.odometry.stepper(plan.poses[0], _rng(5, 4, 0))
    stepped = np.array([stepper.pose] + [stepper.step(T) for T in plan.poses[1:]])
    assert stepped.tobytes() == plan.noisy_poses.tobytes()


def test_the_noise_setting_is_parsed_once_per_config(monkeypatch):
    """Every stage asks the config's `noise_model`, which parses the text once; a bad spec is named."""
    import simharness.sim.render_dataset as module
    from sensors.errors import NoiseError
    from sensors.noise import noise_preset

    calls = []
    monkeypatch.setattr(module, "noise_preset", lambda text: calls.append(text) or noise_preset(text))
    config = module.RenderConfig(noise="realistic:depth.sigma_m=0.01")
    models = {id(config.noise_model) for _ in range(3)}
    assert calls == ["realistic:depth.sigma_m=0.01"] and len(models) == 1
    assert config.noise_model.depth.sigma_m == 0.01 and config.noise_model.noisy
    with pytest.raises(NoiseError, match="depth has no field 'sigma'"):
        module.RenderConfig(noise="none:depth.sigma=1").noise_model
