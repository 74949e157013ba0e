"""A render handed to a `DatasetStream` gives its reader the arrays of the finished folder, as they render."""

import threading

import numpy as np
import pytest

from scenes import generate
from scenes.spec import preset
from sensors.camera import camera
from sensors.dataset import DatasetReader
from sensors.stream import DatasetStream, StreamError
from simharness.sim import render_dataset as rd
from simharness.sim.render_dataset import RenderConfig, render_dataset
from simharness.sim.robot import RobotConfig

CONFIG = RenderConfig(renderer="tiny", noise="realistic", seed=1, robot=RobotConfig(fps=0.5))
SIZE = (64, 48)


def _consume(stream: DatasetStream, got: dict) -> None:
    """Read every frame (clean and noisy), its labels and detections while the render goes on."""
    try:
        for i in range(len(stream)):
            noisy = stream.frame(i, noisy=True)
            clean = stream.frame(i)
            got[i] = (clean, noisy, stream.labels(i), stream.detections(i))
    except BaseException as e:  # handed to the test's thread
        got["error"] = e


@pytest.fixture(scope="module")
def streamed(tmp_path_factory):
    out = tmp_path_factory.mktemp("streamed")
    stream, got = DatasetStream(), {}
    reader = threading.Thread(target=_consume, args=(stream, got))
    reader.start()
    render_dataset(generate(preset("tiny", seed=1)), out, camera("femto-bolt", SIZE), CONFIG, stream=stream)
    reader.join(60)
    assert not reader.is_alive() and "error" not in got, got.get("error")
    return out, stream, got


def test_a_stream_gives_the_arrays_of_the_finished_folder(streamed):
    out, stream, got = streamed
    disk = DatasetReader(out)
    assert len(stream) == len(disk) == len(got) > 10
    assert np.array_equal(stream.timestamps, disk.timestamps) and np.array_equal(stream.poses, disk.poses)
    assert np.array_equal(stream.noisy_poses(), disk.noisy_poses())
    assert stream.categories() == disk.categories() and stream.detector_classes() == disk.detector_classes()
    for name in ("semantic", "instance", "depth_noisy", "rgb_noisy", "detections", "poses_noisy.txt"):
        assert stream.has(name) and disk.has(name), name
    for i, (clean, noisy, labels, dets) in got.items():
        for mine, noisy_too in ((clean, False), (noisy, True)):
            theirs = disk.frame(i, noisy=noisy_too)
            for field in ("rgb", "depth", "T_world_camera", "K"):
                a, b = getattr(mine, field), getattr(theirs, field)
                assert a.dtype == b.dtype and np.array_equal(a, b), (i, noisy_too, field)
            assert mine.timestamp == theirs.timestamp and mine.semantic is None and mine.instance is None
        truth = disk.labels(i)
        assert np.array_equal(labels.semantic, truth.semantic) and np.array_equal(labels.instance, truth.instance)
        assert [(d.category, d.score, d.box) for d in dets] == [(d.category, d.score, d.box) for d in disk.detections(i)]
        assert all(np.array_equal(a.mask, b.mask) for a, b in zip(dets, disk.detections(i)))
    # The frames seen noisy differ from the clean ones, so the comparison above tells them apart.
    assert not np.array_equal(got[3][0].depth, got[3][1].depth)
    assert not np.array_equal(got[3][0].T_world_camera, got[3][1].T_world_camera)


def test_the_poses_go_through_the_files_text(streamed):
    # The stream's poses are those poses.txt holds, not the planner's: they differ in the last bits.
    out, stream, _ = streamed
    planned = np.array([T for t in _tours(out) for T in t.poses])
    assert planned.shape == stream.poses.shape and not np.array_equal(planned, stream.poses)
    assert np.allclose(planned, stream.poses, atol=1e-5)


def _tours(out):
    from simharness.sim.trajectory import plan_tours
    from simharness.sim.world import World

    scene = generate(preset("tiny", seed=1))
    with World(scene) as world:
        return plan_tours(scene, world, CONFIG.robot, rng_or_seed=CONFIG.seed)


def test_after_close_frames_passed_are_read_from_the_folder(streamed):
    out, stream, got = streamed
    disk = DatasetReader(out)
    assert np.array_equal(stream.rgb(0, noisy=True), disk.rgb(0, noisy=True))
    assert np.array_equal(stream.depth(0), disk.depth(0))


def test_a_failed_render_ends_its_readers_wait(tmp_path, monkeypatch):
    real = rd.FrameShooter.shoot

    def failing(self, index, *args):
        if index == 2:
            raise OSError("disk full (simulated)")
        return real(self, index, *args)

    monkeypatch.setattr(rd.FrameShooter, "shoot", failing)
    stream, got = DatasetStream(), {}
    reader = threading.Thread(target=_consume, args=(stream, got))
    reader.start()
    with pytest.raises(OSError, match="disk full"):
        render_dataset(generate(preset("tiny", seed=1)), tmp_path, camera("femto-bolt", SIZE), CONFIG, stream=stream)
    reader.join(30)
    assert not reader.is_alive()
    assert isinstance(got["error"], StreamError) and "disk full (simulated)" in str(got["error"])
    assert sorted(k for k in got if k != "error") == [0, 1]
