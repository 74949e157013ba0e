"""Layer 2 objects: synthetic views of boxes, and the rendered small apartment with ground-truth masks."""

from __future__ import annotations

import dataclasses
import json
import time
from collections import Counter

import numpy as np
import pytest
import trimesh
from scipy import ndimage
from scipy.spatial import cKDTree

from scenes import PRESETS
from sensors.dataset import DatasetReader
from sensors.detector import DetectorConfig, detect
from sensors.frame import Frame
from sg_pipeline.descriptors.builtin import BuiltinDescriptor
from sg_pipeline.errors import ConfigError
from sg_pipeline.objects import OBJECTS_PRESETS, THREADS, ObjectMap, ObjectsConfig, oriented_box, voxel_downsample
from sg_pipeline.objects.clouds import mask_pixels
from sg_pipeline.objects.nodes import _Node, _overlap
from sg_pipeline.segmentation.base import Mask

pytestmark = pytest.mark.heavy  # scheduled first (tests/conftest.py): workers finish together

W, H = 160, 120
K = np.array([[120.0, 0, W / 2 - 0.5], [0, 120.0, H / 2 - 0.5], [0, 0, 1]])


class MeanColour:
    """A tiny descriptor: the crop's mean colour with a constant part, unit length."""

    name = "test:mean-colour"
    dim = 4

    def describe(self, crop: np.ndarray) -> np.ndarray:
        v = np.append(crop.reshape(-1, 3).mean(axis=0) / 255.0, 0.5).astype(np.float32)
        return v / np.linalg.norm(v)


def view(index: int, patches: list[tuple[float, float, float, float, float, tuple[int, int, int]]],
         cam_x: float = 0.0) -> tuple[Frame, list[Mask]]:
    """A frame of fronto-parallel rectangles (world x0, x1, y0, y1, depth z, colour) seen by a
    camera at (cam_x, 0, 0) looking along +z, and one mask per rectangle."""
    T = np.eye(4)
    T[0, 3] = cam_x
    depth = np.zeros((H, W), np.float32)
    rgb = np.zeros((H, W, 3), np.uint8)
    masks = []
    u, v = np.meshgrid(np.arange(W), np.arange(H))
    for x0, x1, y0, y1, z, colour in patches:
        x = (u - K[0, 2]) * z / K[0, 0] + cam_x
        y = (v - K[1, 2]) * z / K[1, 1]
        m = (x >= x0) & (x <= x1) & (y >= y0) & (y <= y1)
        depth[m], rgb[m] = z, colour
        masks.append(Mask(m, "box", 0.9))
    return Frame(index, float(index), rgb, depth, None, None, T, K), masks


BOX_A = (-0.3, 0.3, -0.2, 0.2, 2.0, (200, 40, 40))
BOX_B = (1.2, 1.8, -0.2, 0.2, 2.0, (40, 40, 200))


def test_the_same_box_seen_twice_is_one_node_and_two_far_apart_boxes_are_two():
    om = ObjectMap(ObjectsConfig(), MeanColour())
    f0, m0 = view(0, [BOX_A, BOX_B], cam_x=0.5)
    f1, m1 = view(1, [BOX_A, BOX_B], cam_x=0.6)
    assert om.update(f0, m0) == [0, 1]
    assert om.update(f1, m1) == [0, 1]
    nodes = om.finalize()
    assert [n.id for n in nodes] == ["O0", "O1"]
    a, b = nodes
    assert a.frames == (0, 1) and a.observations == 2 and a.label == "box"
    assert a.class_distribution == {"box": 1.0}
    np.testing.assert_allclose(a.centroid, [0.0, 0.0, 2.0], atol=0.03)
    np.testing.assert_allclose(b.centroid, [1.5, 0.0, 2.0], atol=0.03)
    np.testing.assert_allclose(a.aabb, [[-0.3, -0.2, 2.0], [0.3, 0.2, 2.0]], atol=0.03)
    assert a.points.dtype == np.float32 and a.colors.dtype == np.uint8 and a.points.shape == a.colors.shape
    assert tuple(a.colors[0]) == (200, 40, 40)
    assert a.descriptor.shape == (4,) and abs(np.linalg.norm(a.descriptor) - 1) < 1e-5
    assert len(a.best_views) == 2 and a.best_views[0].area >= a.best_views[1].area


def test_a_duplicate_pair_is_merged_and_a_node_seen_once_is_pruned():
    # A match threshold no detection can reach makes every view its own node: duplicates.
    om = ObjectMap(ObjectsConfig(match_threshold=10.0), MeanColour())
    om.update(*view(0, [BOX_A], cam_x=0.0))
    om.update(*view(1, [BOX_A], cam_x=0.05))
    assert len(om) == 2
    assert om.merge() == [0, 0]
    assert len(om) == 1
    om.update(*view(2, [BOX_B], cam_x=1.5))  # a box seen in one frame only
    assert len(om) == 2
    nodes = om.finalize()
    assert len(nodes) == 1 and nodes[0].frames == (0, 1) and nodes[0].observations == 2


#: Three boxes side by side at 2 m, and their classes (category id, name).
ROW = [(-0.95, -0.45, -0.2, 0.2, 2.0, (200, 40, 40)), (-0.25, 0.25, -0.2, 0.2, 2.0, (40, 160, 40)),
       (0.45, 0.95, -0.2, 0.2, 2.0, (40, 40, 200))]
ROW_CLASSES = [(1, "armchair"), (2, "chair"), (3, "couch")]


def detected_row(rng: np.random.Generator, config: DetectorConfig, views: int = 5):
    """`views` frames of ROW from a camera sliding along x, segmented by the simulated detector.

    Returns (frame, masks) per view and the number of detections whose class is wrong."""
    names = dict(ROW_CLASSES)
    out, confused = [], 0
    for k in range(views):
        frame, masks = view(k, ROW, cam_x=0.03 * k)
        semantic = np.zeros((H, W), np.uint16)
        instance = np.zeros((H, W), np.uint16)
        for i, m in enumerate(masks):
            semantic[m.mask], instance[m.mask] = ROW_CLASSES[i][0], i + 1
        dets = detect(semantic, instance, config, rng, categories=list(names), confusions={1: [2], 2: [1, 3], 3: [1]})
        confused += sum(int(d.category) != int(np.bincount(semantic[d.mask]).argmax()) for d in dets)
        out.append((frame, [Mask(d.mask, names[d.category], d.score) for d in dets]))
    return out, confused


def test_a_detector_stream_with_20_percent_class_confusion_keeps_each_objects_class():
    stream, confused = detected_row(np.random.default_rng(3), DetectorConfig(confusion_rate=0.2, boundary_px=1))
    assert confused == 3  # of 15 detections: the chair is called an armchair twice, the couch once
    preset = OBJECTS_PRESETS["detector"]
    om = ObjectMap(preset, MeanColour())
    for frame, masks in stream:
        om.update(frame, masks)
    nodes = om.finalize()
    assert [n.label for n in nodes] == ["armchair", "chair", "couch"]
    # Every detection joined its object's node, whatever class it was given.
    assert [n.observations for n in nodes] == [5, 5, 5]
    assert max(v for n in nodes for k, v in n.class_distribution.items() if k != n.label) < 0.5
    # Association and merging that demand agreeing classes leave the confused detections out of
    strict = ObjectMap(dataclasses.replace(preset, semantic_bonus=1.0, match_threshold=2.0,
                                           merge_label_similarity=0.5), MeanColour())
    for frame, masks in stream:
        strict.update(frame, masks)
    # their objects' nodes: two false armchairs, the chair and the couch short of their views.
    assert [(n.label, n.observations) for n in strict.finalize()] == [
        ("armchair", 5), ("armchair", 2), ("couch", 4), ("chair", 3), ("armchair", 1)]


def test_an_object_split_into_two_nodes_of_different_classes_is_merged():
    # No detection can join a node (match threshold out of reach): each view is its own node, as
    # over-segmentation leaves them; three views say chair, two say couch.
    def split_map(config: ObjectsConfig) -> ObjectMap:
        om = ObjectMap(dataclasses.replace(config, match_threshold=10.0), MeanColour())
        for k, label in enumerate(["chair", "chair", "chair", "couch", "couch"]):
            frame, masks = view(k, [BOX_A], cam_x=0.02 * k)
            om.update(frame, [Mask(masks[0].mask, label, 0.9)])
        return om

    nodes = split_map(OBJECTS_PRESETS["detector"]).finalize()
    assert len(nodes) == 1 and nodes[0].label == "chair" and nodes[0].observations == 5
    assert nodes[0].class_distribution["couch"] == pytest.approx(0.4, abs=0.05)
    # Merging only nodes that agree on their class keeps the couch apart.
    assert [n.label for n in split_map(OBJECTS_PRESETS["gt"]).finalize()] == ["chair", "couch"]


WALL = (-2.5, 3.0, -1.5, 1.5, 3.0, (120, 120, 120))


def test_a_node_detected_once_among_many_frames_that_show_its_place_is_dropped():
    # Box A in front of a wall, ten frames; a spurious mask on the wall in frame 0 only, whose place
    # all ten frames show. A lamp is put down before the last frame: seen once, in the one frame
    # that showed its place since it was first seen.
    config = ObjectsConfig(min_observations=1, min_detection_rate=0.3)

    def run(config: ObjectsConfig) -> list:
        om = ObjectMap(config, MeanColour())
        for k in range(10):
            patches = [BOX_A, WALL] + ([(1.1, 1.4, -0.2, 0.2, 2.0, (40, 200, 200))] if k == 9 else [])
            frame, masks = view(k, patches, cam_x=-0.5 + 0.1 * k)
            keep = [Mask(masks[0].mask, "box", 0.9)]
            if k == 0:
                spot = np.zeros((H, W), bool)
                spot[10:40, 100:140] = True  # on the wall, clear of the box
                keep.append(Mask(spot & masks[1].mask, "picture", 0.9))
            if k == 9:
                keep.append(Mask(masks[2].mask & ~masks[0].mask, "lamp", 0.9))
            om.update(frame, keep)
        return om.finalize()

    nodes = run(config)
    assert [(n.label, len(n.frames)) for n in nodes] == [("box", 10), ("lamp", 1)]
    # Without the rate the spurious node stays; with two frames required the lamp goes too.
    assert [n.label for n in run(dataclasses.replace(config, min_detection_rate=0.0))] == ["box", "picture", "lamp"]
    assert [n.label for n in run(ObjectsConfig())] == ["box"]


def test_masks_that_are_too_small_or_have_no_depth_are_dropped():
    om = ObjectMap(ObjectsConfig(), MeanColour())
    frame, masks = view(0, [BOX_A, (1.5, 1.52, 0.0, 0.02, 2.0, (0, 255, 0))])
    no_depth = Mask(np.zeros((H, W), bool) | (np.arange(W)[None] < 40) & (np.arange(H)[:, None] < 40), "box", 0.5)
    frame.depth[:40, :40] = 0.0
    assert om.update(frame, masks + [no_depth]) == [0, -1, -1]


def test_a_node_holds_at_most_max_points_per_node():
    om = ObjectMap(ObjectsConfig(max_points_per_node=200), MeanColour())
    om.update(*view(0, [(-1.0, 1.0, -0.6, 0.6, 2.0, (90, 90, 90))]))
    om.update(*view(1, [(-1.0, 1.0, -0.6, 0.6, 2.0, (90, 90, 90))], cam_x=0.02))
    nodes = om.finalize()
    assert len(nodes) == 1 and 0 < len(nodes[0].points) <= 200


def test_voxel_downsampling_averages_each_cell_and_oriented_boxes_follow_the_points():
    p = np.array([[0.01, 0.01, 0.01], [0.02, 0.02, 0.02], [0.11, 0.0, 0.0]])
    c = np.array([[0, 0, 0], [100, 100, 100], [50, 50, 50]], np.uint8)
    q, qc = voxel_downsample(p, c, 0.05)
    np.testing.assert_allclose(q, [[0.015, 0.015, 0.015], [0.11, 0.0, 0.0]], atol=1e-6)
    assert qc.tolist() == [[50, 50, 50], [50, 50, 50]]
    # A 2 x 0.5 x 1 m box turned by 30 degrees about z.
    g = np.stack(np.meshgrid(np.linspace(-1, 1, 21), np.linspace(-0.25, 0.25, 6), np.linspace(0, 1, 5)), -1)
    g = g.reshape(-1, 3)
    a = np.radians(30)
    R = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
    box = oriented_box(g @ R.T + [3.0, 1.0, 0.0])
    assert abs(box.yaw - a) < 1e-6
    np.testing.assert_allclose(box.extents, [2.0, 0.5, 1.0], atol=1e-6)
    np.testing.assert_allclose(box.center, [3.0, 1.0, 0.5], atol=1e-6)


def _downsample_by_unique(points: np.ndarray, colors: np.ndarray, voxel: float) -> tuple[np.ndarray, np.ndarray]:
    """The cell averages as `np.unique` and per-column bincounts give them: what `voxel_downsample`
    must match bit for bit."""
    cells = np.floor(points / voxel).astype(np.int64)
    cells -= cells.min(axis=0)
    _, inverse, counts = np.unique((cells[:, 0] << 42) | (cells[:, 1] << 21) | cells[:, 2],
                                   return_inverse=True, return_counts=True)
    sums = [np.stack([np.bincount(inverse, weights=a[:, i], minlength=len(counts)) for i in range(3)], 1)
            for a in (points, colors)]
    return ((sums[0] / counts[:, None]).astype(np.float32),
            np.clip(np.rint(sums[1] / counts[:, None]), 0, 255).astype(np.uint8))


def test_voxel_downsampling_gives_the_bits_of_a_unique_and_bincount_reference():
    rng = np.random.default_rng(5)
    for n, dtype in ((1, np.float64), (7, np.float32), (3000, np.float64), (3000, np.float32)):
        points = (rng.normal(size=(n, 3)) * [0.3, 0.2, 0.1] + [-4.0, 7.5, 1.2]).astype(dtype)
        colors = rng.integers(0, 256, (n, 3)).astype(np.uint8)
        for voxel in (0.025, 0.1):
            got, want = voxel_downsample(points, colors, voxel), _downsample_by_unique(points, colors, voxel)
            assert all(g.dtype == w.dtype and g.tobytes() == w.tobytes() for g, w in zip(got, want))


def test_overlap_queries_only_points_near_the_cloud_and_gives_the_plain_fraction():
    rng = np.random.default_rng(6)
    cloud = _Node(rng.uniform(0, 1, (400, 3)).astype(np.float32), np.zeros((400, 3), np.uint8), np.ones(4), {},
                  set(), 0, [])
    for shift in (0.0, 0.5, 0.9, 1.02, 2.0):
        points = (rng.uniform(0, 1, (300, 3)) + [shift, 0, 0]).astype(np.float32)
        dist, _ = cKDTree(cloud.points).query(points, k=1, distance_upper_bound=0.05)
        plain = float(np.isfinite(dist).mean())
        assert _overlap(points, cloud, 0.05) == plain
        # Asked for at least a share, the answer is exact where it reaches it and below it where not.
        for needed in (0.2, 0.5):
            got = _overlap(points, cloud, 0.05, needed)
            assert got == plain if plain >= needed else got < needed


def test_mask_pixels_and_erosion_inside_the_box_are_those_of_the_whole_image():
    rng = np.random.default_rng(7)
    valid = rng.uniform(size=(H, W)) > 0.1
    config = ObjectsConfig(mask_erosion_px=2, min_mask_pixels=5, min_points=5)
    # At the image's corners and edges, inside it, and a sliver the erosion would wipe out.
    for y0, x0, y1, x1 in ((0, 0, 30, 40), (50, 100, H, W), (10, 20, 90, 140), (60, 0, 70, 4)):
        m = np.zeros((H, W), bool)
        m[y0:y1, x0:x1] = rng.uniform(size=(y1 - y0, x1 - x0)) > 0.2
        eroded = ndimage.binary_erosion(m, iterations=2)
        kept = eroded if eroded.sum() >= 5 else m
        ys, xs = np.nonzero(kept)
        ok = valid[ys, xs]
        box, area, py, px = mask_pixels(m, valid, config)
        assert box == (xs.min(), ys.min(), xs.max() + 1, ys.max() + 1) and area == len(ys)
        assert np.array_equal(py, ys[ok]) and np.array_equal(px, xs[ok])
    assert mask_pixels(np.zeros((H, W), bool), valid, config) is None


def test_bad_config_values_are_named():
    with pytest.raises(ConfigError, match="voxel_size = 0"):
        ObjectsConfig(voxel_size=0)
    with pytest.raises(ConfigError, match="overlap_threshold = 1.5"):
        ObjectsConfig(overlap_threshold=1.5)
    with pytest.raises(ConfigError, match=r"min_detection_rate = -0.1: must be in \[0, 1\]"):
        ObjectsConfig(min_detection_rate=-0.1)
    with pytest.raises(ConfigError, match="view_min_pixels = 0: must be >= 1"):
        ObjectsConfig(view_min_pixels=0)


# -- the rendered small apartment ------------------------------------------------------------

SIZE = (320, 240)


@pytest.fixture(scope="module")
def apartment(generated, dataset_folder):
    scene = generated.one(PRESETS["small"])
    out = dataset_folder("small", SIZE)
    reader = DatasetReader(out)
    names = {c["id"]: c["name"] for c in json.loads((out / "categories.json").read_text())["categories"]}
    # The test's own truth, read on request: a frame read from a dataset carries none.
    frames = [dataclasses.replace(f, semantic=t.semantic, instance=t.instance)
              for f, t in ((f, reader.labels(f.index)) for f in reader)]
    masks = [gt_masks(f, names) for f in frames]
    return scene, frames, masks


def gt_masks(frame: Frame, names: dict[int, str]) -> list[Mask]:
    """One mask per instance id of the frame, labelled with its most common semantic class."""
    out = []
    for iid in np.unique(frame.instance):
        if iid == 0:
            continue
        m = frame.instance == iid
        out.append(Mask(m, names[int(np.bincount(frame.semantic[m]).argmax())], 1.0))
    return out


@pytest.fixture(scope="module")
def built(apartment):
    _, frames, masks = apartment
    om = ObjectMap(ObjectsConfig(), BuiltinDescriptor())
    t0 = time.perf_counter()
    for f, m in zip(frames, masks):
        om.update(f, m)
    ms = 1000 * (time.perf_counter() - t0) / len(frames)
    return om.finalize(), ms


def test_ground_truth_objects_become_one_node_each_with_accurate_points(apartment, built):
    scene, frames, _ = apartment
    nodes, ms = built
    seen: Counter = Counter()
    for f in frames:
        ids, counts = np.unique(f.instance, return_counts=True)
        seen.update(int(i) for i, n in zip(ids, counts) if i > 0 and n >= 50)
    targets = [o for o in scene.objects if seen[o.instance_id] >= 2]
    # Every node belongs to the object whose surface holds most of its points.
    samples, owner = [], []
    for k, o in enumerate(scene.objects):
        mesh = scene.world_mesh(o.id)
        n = int(np.clip(mesh.area / 0.004 ** 2, 2000, 300000))
        samples.append(trimesh.sample.sample_surface(mesh, n, seed=0)[0])
        owner.append(np.full(n, k))
    tree, owner = cKDTree(np.concatenate(samples)), np.concatenate(owner)
    belongs, errors = [], []
    for nd in nodes:
        d, j = tree.query(nd.points)
        k = int(np.bincount(owner[j]).argmax())
        belongs.append(scene.objects[k])
        errors.append(d[owner[j] == k])
    target_ids = {o.id for o in targets}

    def close(nd, o):
        return nd.label == o.category and np.linalg.norm(nd.aabb.mean(axis=0) - o.T_world_object[:3, 3]) <= 0.3

    # One node per object: the node near it with its label whose points lie on its surface (books side by side
    # on a shelf, or two pictures hung close together, are each near both nodes of their class).
    matched = [o for o in targets if sum(close(nd, o) and b.id == o.id for nd, b in zip(nodes, belongs)) == 1]
    mine = [(nd, o) for nd, o in zip(nodes, belongs) if o.id in target_ids]
    precise = [nd for nd, o in mine if close(nd, o)]
    splits = sum(n - 1 for n in Counter(o.id for _, o in mine).values() if n > 1)
    recall, precision = len(matched) / len(targets), len(precise) / len(mine)
    err = float(np.concatenate(errors).mean())
    print(f"\nobjects: {len(targets)} targets, {len(nodes)} nodes, recall {recall:.3f}, precision {precision:.3f}, "
          f"splits {splits}, mean point-to-surface {100 * err:.2f} cm, update {ms:.1f} ms/frame at "
          f"{SIZE[0]}x{SIZE[1]} over {len(frames)} frames")
    assert len(targets) >= 15
    assert recall >= 0.95 and precision >= 0.95
    # Furniture in runs (a refrigerator flush against the counters) may split once in the new homes.
    assert splits <= 1
    assert err <= 0.02


def test_the_same_inputs_give_the_same_nodes(apartment, built):
    _, frames, masks = apartment
    om = ObjectMap(ObjectsConfig(), BuiltinDescriptor())
    for f, m in zip(frames[:60], masks[:60]):
        om.update(f, m)
    again = ObjectMap(ObjectsConfig(), BuiltinDescriptor())
    for f, m in zip(frames[:60], masks[:60]):
        again.update(f, m)
    a, b = om.finalize(), again.finalize()
    assert [n.id for n in a] == [n.id for n in b] and [n.label for n in a] == [n.label for n in b]
    assert all(np.array_equal(x.points, y.points) and x.best_views == y.best_views for x, y in zip(a, b))


def _fingerprint(nodes) -> list:
    return [(n.id, n.label, n.observations, n.frames, n.best_views, n.points.tobytes(), n.colors.tobytes(),
             n.descriptor.tobytes(), n.aabb.tobytes()) for n in nodes]


def test_masks_turned_into_clouds_on_two_threads_give_the_same_nodes_as_on_one(apartment):
    _, frames, masks = apartment
    maps = {t: ObjectMap(ObjectsConfig(), BuiltinDescriptor(), threads=t) for t in (1, 2)}
    for t, om in maps.items():
        assert om.threads == t
        returned = [om.update(f, m) for f, m in zip(frames[:60], masks[:60])]
        maps[t] = (returned, om.finalize())
    (r1, one), (r2, two) = maps[1], maps[2]
    assert r1 == r2 and sum(len(m) for m in masks[:60]) > 100  # frames with several masks each
    assert len(one) >= 10 and _fingerprint(one) == _fingerprint(two)


def test_object_threads_are_the_callers_whatever_the_environment_and_a_bad_count_is_named(monkeypatch):
    monkeypatch.setenv("SIMHARNESS_THREADS", "1")  # the default of a run's config only, never read here
    assert ObjectMap(ObjectsConfig(), MeanColour()).threads == THREADS == 2
    assert ObjectMap(ObjectsConfig(), MeanColour(), threads=1).threads == 1
    for bad in (0, 1.5, True):
        with pytest.raises(ConfigError, match=f"objects threads = {bad!r}: must be an integer >= 1"):
            ObjectMap(ObjectsConfig(), MeanColour(), threads=bad)
