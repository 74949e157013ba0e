"""Ground-truth exports parsed the way their tools parse them, describing the rooms of scene.json.

Hydra's loadBoundingBoxesFromYaml: optional `angle` (degrees), `rooms` a list (index = room) of
boxes {pos, scale}, each a box of half extents scale / 2 about pos. HOV-SG's
load_gt_graph_from_json: levels, regions (bev_region_points, heights, floor_id), objects
(region_id, floor_id, boxes) with objects/<id>.ply point clouds.
"""

import json
import math

import numpy as np
import open3d as o3d
import pytest
import shapely
import yaml

from scenes import read_scene
from simharness.cli import main
from simharness.errors import UsageError
from simharness.interop.gt_hovsg import BEV_STEP
from simharness.interop.room_boxes import rectangles


def load_hydra_boxes(path):
    root = yaml.safe_load(open(path))
    angle = math.radians(root.get("angle") or 0.0)
    rooms = {}
    for index, boxes in enumerate(root["rooms"]):
        rooms[index] = [(np.array(b["pos"], float), np.array(b["scale"], float), angle) for b in boxes]
    return rooms, root


def load_hovsg(path):
    info = json.load(open(path))
    floors = {level["id"]: level for level in info["levels"]}
    rooms = {}
    for region in info["regions"]:
        assert int(region["floor_id"]) in floors
        rooms[region["id"]] = dict(region, bev=np.array(region["bev_region_points"]))
    objects = []
    for o in info["objects"]:
        assert int(o["region_id"]) in rooms
        pcd = o3d.io.read_point_cloud(str(path.parent / "objects" / f"{o['id']}.ply"))
        objects.append(dict(o, points=np.asarray(pcd.points)))
    return floors, rooms, objects


@pytest.fixture(scope="module")
def scene(tiny_run):
    return read_scene(tiny_run / "scene")


def test_hydra_room_boxes_cover_each_room(scene, tiny_run, tmp_path):
    out = tmp_path / "rooms.yaml"
    assert main(["export-gt", str(tiny_run / "dataset"), "--format", "hydra-rooms", "--out", str(out)]) == 0
    rooms, root = load_hydra_boxes(out)
    assert root["angle"] == 0.0 and root["room_ids"] == [r.id for r in scene.rooms]
    floors = {f.id: f for f in scene.floors}
    for index, room in enumerate(scene.rooms):
        poly = shapely.Polygon(room.polygon)
        boxes = [shapely.box(*(p[:2] - s[:2] / 2), *(p[:2] + s[:2] / 2)) for p, s, _ in rooms[index]]
        area = sum(b.area for b in boxes)
        assert area == pytest.approx(poly.area, rel=0.01)
        assert shapely.union_all(boxes).symmetric_difference(poly).area < 1e-6 * poly.area
        f = floors[room.floor]
        for p, s, _ in rooms[index]:
            assert p[2] - s[2] / 2 == pytest.approx(f.elevation) and s[2] == pytest.approx(f.height)


def test_hovsg_scene_info_describes_the_rooms_and_objects(scene, tiny_run, tmp_path):
    out = tmp_path / "hovsg" / "scene_info.json"
    assert main(["export-gt", str(tiny_run / "scene"), "--format", "hovsg", "--out", str(out)]) == 0
    floors, rooms, objects = load_hovsg(out)
    assert len(floors) == len(scene.floors) and len(rooms) == len(scene.rooms) and len(objects) == len(scene.objects)
    for index, room in enumerate(scene.rooms):
        r = rooms[index]
        assert r["category"] == room.label
        bev = r["bev"]
        assert np.allclose(bev[:, 1], r["min_height"])  # Habitat: y is up
        assert len(bev) * BEV_STEP ** 2 == pytest.approx(shapely.Polygon(room.polygon).area, rel=0.01)
        inside = shapely.contains_xy(shapely.Polygon(room.polygon).buffer(1e-6), bev[:, 0], -bev[:, 2])
        assert inside.all()  # (x, y, z)_habitat = (x, z, -y)_ours
    by_id = {o.instance_id: o for o in scene.objects}
    for o in objects:
        truth = by_id[o["id"]]
        assert o["category"] == truth.category and rooms[o["region_id"]]["simharness_id"] == truth.room
        lo, hi = np.asarray(truth.aabb)
        centre = np.array([(lo[0] + hi[0]) / 2, (lo[2] + hi[2]) / 2, -(lo[1] + hi[1]) / 2])
        assert np.abs(np.array(o["aabb_center"]) - centre).max() < 0.02
        assert len(o["points"]) >= 200
        pts = o["points"]
        assert (pts.min(axis=0) >= np.array(o["aabb_center"]) - np.array(o["aabb_dims"]) / 2 - 1e-3).all()
        L = np.array(o["obb_local_to_world"])
        np.testing.assert_allclose(L @ np.array(o["obb_world_to_local"]), np.eye(4), atol=1e-5)


def test_rectangles_split_an_l_shape_and_refuse_a_slanted_edge():
    assert rectangles([(0, 0), (4, 0), (4, 2), (2, 2), (2, 5), (0, 5)]) == [(0, 0, 2, 5), (2, 0, 4, 2)]
    u = rectangles([(0, 0), (6, 0), (6, 1), (4, 1), (4, 3), (6, 3), (6, 4), (0, 4)])
    assert sum((x1 - x0) * (y1 - y0) for x0, y0, x1, y1 in u) == pytest.approx(24 - 4)
    with pytest.raises(UsageError, match=r"room R9's polygon has an edge from \[3.0, 0.0\] to \[0.0, 4.0\]"):
        rectangles([(0, 0), (3, 0), (0, 4)], "room R9's polygon")
