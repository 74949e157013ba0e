"""Frames with no depth the mesh can use (a sensor dropout: all zeros, or all beyond the range) are
skipped with a warning and counted; a dataset with no usable frame is refused before any layer is made."""

import json
import logging
import shutil

import numpy as np
import pytest
from PIL import Image

from sensors.camera import Intrinsics
from sensors.errors import DatasetError
from sensors.frame import Frame
from sg_pipeline.build import BuildConfig, build
from sg_pipeline.mesh_layer import MeshConfig, SemanticTSDF, has_surface
from sg_pipeline.poses import PosesConfig


@pytest.fixture(scope="module")
def dataset(dataset_folder):
    from scenes import ApartmentSpec

    # The session's dataset (tests/conftest.py) that test_places and test_mesh_layer render too.
    return dataset_folder(ApartmentSpec(seed=1, floors=1, rooms=3), (160, 120))


def _with_depth(dataset, tmp_path, frames: dict[int, int]):
    """A copy of `dataset` whose depth images `frames` are filled with one value (millimetres)."""
    out = tmp_path / "dataset"
    shutil.copytree(dataset, out)
    for index, mm in frames.items():
        path = out / "depth" / f"{index:06d}.png"
        shape = np.asarray(Image.open(path)).shape
        Image.fromarray(np.full(shape, mm, np.uint16)).save(path)
    return out


def test_integrate_skips_a_frame_with_nothing_to_fuse():
    intr = Intrinsics(width=8, height=8, fx=8.0, fy=8.0, cx=3.5, cy=3.5)
    tsdf = SemanticTSDF(MeshConfig(), intr, 2)
    frame = Frame(0, 0.0, np.zeros((8, 8, 3), np.uint8), np.zeros((8, 8), np.float32), None, None, np.eye(4), intr.K)
    assert not has_surface(frame.depth, tsdf.config) and tsdf.integrate(frame) is False
    frame.depth = np.full((8, 8), 60.0, np.float32)  # all beyond depth_max
    assert not has_surface(frame.depth, tsdf.config) and tsdf.integrate(frame) is False
    frame.depth[2, 3] = 2.0
    assert has_surface(frame.depth, tsdf.config) and tsdf.integrate(frame) is True
    assert tsdf.frames_integrated == 1


@pytest.mark.parametrize("poses", ["given", "corrected"])
def test_a_frame_without_depth_is_skipped_and_counted(dataset, tmp_path, caplog, poses):
    data = _with_depth(dataset, tmp_path, {3: 0, 6: 60000})  # a dropout, and 60 m: beyond the 5 m range
    config = BuildConfig(segmenter="gt", frame_stride=3, poses=PosesConfig(mode=poses))
    with caplog.at_level(logging.WARNING, logger="sg_pipeline.build"):
        result = build(data, tmp_path / "graph", config)
    meta = json.loads(result.graph_path.read_text())["graph"]
    used = len(range(0, len(list((data / "rgb").iterdir())), 3))
    assert result.skipped == (3, 6) and meta["skipped_frames"] == [3, 6]
    assert result.frames == used and meta["frames"] == used - 2
    assert result.objects > 0 and result.rooms > 0
    assert [r.getMessage() for r in caplog.records] == [f"frame {k}: no depth within [0.1, 5] m (a sensor dropout?): "
                                                        f"skipped" for k in (3, 6)]


def test_a_dataset_without_a_usable_frame_is_refused(dataset, tmp_path):
    frames = len(list((dataset / "depth").iterdir()))
    data = _with_depth(dataset, tmp_path, dict.fromkeys(range(0, frames, 4), 0))
    with pytest.raises(DatasetError, match=r"none of its \d+ frames has depth within \[0.1, 5\] m"):
        build(data, tmp_path / "graph", BuildConfig(segmenter="gt", frame_stride=4))
    assert not (tmp_path / "graph" / "graph.json").exists() and not (tmp_path / "graph" / "mesh.ply").exists()
