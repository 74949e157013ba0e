"""A rerun recording of a small run, read back with rerun's own RRD reader."""

import sys

import pytest

from simharness.cli import main
from simharness.interop.recording import read_entities

rerun = pytest.importorskip("rerun")


def test_run_recording_holds_every_entity(tiny_run, tmp_path):
    rrd = tmp_path / "run.rrd"
    assert main(["build", str(tiny_run / "dataset"), "--out", str(tmp_path / "graph"), "--segmenter", "gt",
                 "--quiet", "--rerun", str(rrd)]) == 0
    entities = read_entities(rrd)
    want = {"world/camera": {"Transform3D:translation", "Transform3D:mat3x3", "Pinhole:image_from_camera"},
            "world/camera/rgb": {"Image:buffer"}, "world/camera/depth": {"DepthImage:buffer", "DepthImage:meter"},
            "world/camera_path": {"LineStrips3D:strips"}, "world/graph/mesh": {"Mesh3D:vertex_positions"},
            "world/graph/objects": {"Boxes3D:centers", "Boxes3D:labels"},
            "world/graph/rooms": {"LineStrips3D:labels"}, "world/graph/edges": {"LineStrips3D:strips"},
            "world/graph/nodes": {"Points3D:labels"}}
    for entity, columns in want.items():
        assert columns <= entities.get(entity, set()), (entity, entities.get(entity))
    assert "frame" in entities["world/camera/rgb"]
    frames = sum(chunk.num_rows for chunk in rerun.chunk.RrdReader(str(rrd)).stream()
                 if chunk.entity_path == "/world/camera/rgb")
    assert frames == len((tiny_run / "dataset" / "poses.txt").read_text().splitlines())


def test_render_recording_has_the_ground_truth(tiny_run, tmp_path):
    from scenes import read_scene
    from simharness.interop.recording import write_recording

    rec = write_recording(tmp_path / "r.rrd", scene=read_scene(tiny_run / "scene"), dataset=tiny_run / "dataset")
    assert {"world/truth/mesh", "world/truth/objects", "world/truth/rooms", "world/camera/depth"} <= set(rec.entities)
    labels = read_entities(tmp_path / "r.rrd")["world/truth/objects"]
    assert "Boxes3D:labels" in labels


def test_rerun_path_is_checked_before_the_work(tiny_run, tmp_path, capsys, monkeypatch):
    assert main(["build", str(tiny_run / "dataset"), "--out", str(tmp_path / "g"), "--segmenter", "gt", "--rerun",
                 str(tmp_path / "x.mp4")]) == 2
    assert "must end in '.rrd'" in capsys.readouterr().err
    assert not (tmp_path / "g").exists()
    monkeypatch.setitem(sys.modules, "rerun", None)  # as if rerun-sdk were not installed
    assert main(["build", str(tiny_run / "dataset"), "--out", str(tmp_path / "g"), "--segmenter", "gt", "--rerun",
                 str(tmp_path / "x.rrd")]) == 2
    assert "pip install rerun-sdk, or install this project with its [rerun] extra" in capsys.readouterr().err
