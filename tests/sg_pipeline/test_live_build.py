"""The pipeline fed one frame at a time: what it shows on the way changes nothing it builds, and its
end is a build's of the same frames."""

import json

import numpy as np
import pytest

from scenes.spec import preset
from sensors.dataset import DatasetReader
from sensors.errors import DatasetError
from sensors.frame import Frame
from sensors.stream import LiveStream
from sg_pipeline.build import BuildConfig, annotate_dataset, build
from sg_pipeline.errors import ConfigError
from sg_pipeline.free_map import floor_grids
from sg_pipeline.graph import Layer
from sg_pipeline.live import LiveBuild
from sg_pipeline.places import estimate_floors

SIZE = (64, 48)
BUILD = BuildConfig(segmenter="gt")


@pytest.fixture(scope="module")
def dataset(dataset_folder) -> DatasetReader:
    return DatasetReader(dataset_folder(preset("tiny", seed=1), SIZE, renderer="tiny", fps=0.5, seed=1))


def _stream(reader: DatasetReader, root) -> LiveStream:
    """A LiveStream of a finished dataset's frames, labels included (what a LiveCamera puts)."""
    stream = LiveStream()
    stream.open(reader.root, reader.intrinsics, parts=("semantic", "instance"))
    return stream


def camera_height(reader: DatasetReader) -> float:
    """The camera's height above the floor (metres) that the dataset's render.json records."""
    return json.loads((reader.root / "render.json").read_text())["robot"]["camera_height"]


def _put(stream: LiveStream, reader: DatasetReader, i: int) -> None:
    f, labels = reader.frame(i), reader.labels(i)
    stream.put(Frame(i, f.timestamp, f.rgb, f.depth, labels.semantic, labels.instance, f.T_world_camera, f.K))


def _live_build(reader, out, *, look_every: int = 0, touch=None) -> bytes:
    """graph.json, mesh.ply and free_space.npz of a live build that looks at its map and graph every
    `look_every` frames (0: never); `touch(build)` is called half-way."""
    stream = _stream(reader, out)
    live = LiveBuild(stream, out, BUILD)
    for i in range(len(reader)):
        _put(stream, reader, i)
        live.add(i)
        if look_every and i % look_every == 0:
            floors = live.free_map(camera_height=camera_height(reader))
            assert floors and all(f.states.dtype == np.int8 for f in floors)
            live.snapshot(camera_height(reader))
            assert all(len(box[1]) == 3 for box in live.objects())
        if touch and i == len(reader) // 2:
            touch(live)
    stream.close()
    annotate_dataset(live.finish())
    return b"".join((out / f).read_bytes() for f in ("graph.json", "mesh.ply", "free_space.npz"))


def test_looking_at_the_live_map_and_graph_changes_nothing_built(dataset, tmp_path):
    quiet = _live_build(dataset, tmp_path / "quiet")
    looked = _live_build(dataset, tmp_path / "looked", look_every=3)
    build(dataset.root, tmp_path / "built", BUILD)
    built = b"".join((tmp_path / "built" / f).read_bytes() for f in ("graph.json", "mesh.ply", "free_space.npz"))
    assert quiet == looked == built
    # The comparison sees a side effect: finishing the objects half-way (what a snapshot must not do) shows.
    touched = _live_build(dataset, tmp_path / "touched", touch=lambda live: live.pipeline.objects.finalize())
    assert touched != quiet


def test_the_live_map_is_the_grid_of_the_whole_occupancy(dataset, tmp_path):
    stream = _stream(dataset, tmp_path)
    live = LiveBuild(stream, tmp_path, BUILD)
    for i in range(len(dataset)):
        _put(stream, dataset, i)
        live.add(i)
    h = camera_height(dataset)
    slabs = live.free_map(camera_height=h)
    free = live.pipeline.tsdf.free_space()
    whole = floor_grids(free, estimate_floors(free.camera_poses, h), BUILD.places)
    assert len(slabs) == len(whole) == 1
    assert np.array_equal(slabs[0].states, whole[0].states) and np.array_equal(slabs[0].origin, whole[0].origin)
    assert slabs[0].elevation == 0.0 and (slabs[0].states == 1).sum() > 500
    graph = live.snapshot(h)
    assert graph.nodes(Layer.PLACES) and graph.nodes(Layer.OBJECTS) and graph.nodes(Layer.ROOMS)


def test_a_live_stream_takes_each_frames_pose_with_it(dataset, tmp_path):
    stream = _stream(dataset, tmp_path)
    with pytest.raises(DatasetError, match="poses come with its frames"):
        LiveStream().open(tmp_path, dataset.intrinsics, dataset.timestamps, dataset.poses)
    _put(stream, dataset, 0)
    assert len(stream) == 1 and np.array_equal(stream.poses[0], dataset.poses[0])
    assert stream.timestamps[0] == dataset.timestamps[0]
    with pytest.raises(DatasetError, match="without odometry, so a frame comes without a drifted pose"):
        f = dataset.frame(1)
        stream.put(f, noisy_pose=f.T_world_camera)
    with pytest.raises(ConfigError, match="correct the odometry from every frame first"):
        odometry = LiveStream()
        odometry.open(tmp_path, dataset.intrinsics, odometry=True)
        LiveBuild(odometry, tmp_path, BuildConfig(segmenter="gt", noisy=True))
