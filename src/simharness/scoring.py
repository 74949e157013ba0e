"""Scoring a scene graph against the simulator's ground truth (layers 1 and 2).

It reads only graph.json and the files it references, so it scores any pipeline that writes the
format. Objects: a node matches a ground-truth object of its class within `match_radius` of the
object's centre (one to one, nearest first); recall counts the objects the robot saw (when the
dataset is given: at least `min_frames` frames with `min_pixels` pixels of the object). Mesh:
accuracy is the share of mesh points within `surface_tolerance` of the true surface, completeness
the share of the seen true surface (depth back-projected from the dataset) within it of the mesh.
"""

from __future__ import annotations

import os
from collections import Counter
from dataclasses import asdict, dataclass
from pathlib import Path

import networkx as nx
import numpy as np
import trimesh
from scipy.optimize import linear_sum_assignment
from scipy.spatial import cKDTree

from scenes.model import Scene
from sg_pipeline.graph import Layer, SceneGraph
from simharness.errors import UsageError


@dataclass(frozen=True)
class ScoreConfig:
    """How predictions are matched to ground truth.

    Attributes
    ----------
    match_radius : float
        A node matches a ground-truth object of its class whose centre is within this (m).
    surface_tolerance : float
        Distance under which a mesh point counts as on the true surface, and back (m).
    min_frames : int
        A ground-truth object counts as seen when it is in at least this many frames ...
    min_pixels : int
        ... with at least this many pixels each.
    samples_per_m2 : float
        Density of the points sampled on true and predicted surfaces.
    """

    match_radius: float = 0.3
    surface_tolerance: float = 0.05
    min_frames: int = 2
    min_pixels: int = 50
    samples_per_m2: float = 4000.0


def seen_objects(dataset, config: ScoreConfig) -> set[int]:
    """Instance ids visible in at least `min_frames` frames with `min_pixels` pixels."""
    frames: Counter[int] = Counter()
    for i in range(len(dataset)):
        inst = dataset.frame(i).instance
        ids, counts = np.unique(inst, return_counts=True)
        frames.update(int(k) for k, n in zip(ids, counts) if k > 0 and n >= config.min_pixels)
    return {k for k, n in frames.items() if n >= config.min_frames}


def score_objects(scene: Scene, graph: SceneGraph, seen: set[int] | None, config: ScoreConfig,
                  graph_dir: Path) -> dict:
    gt = [o for o in scene.objects if seen is None or o.instance_id in seen]
    nodes = graph.nodes(Layer.OBJECTS)
    gt_pos = np.array([o.T_world_object[:3, 3] for o in gt]).reshape(-1, 3)
    pr_pos = np.array([n["position"] for n in nodes]).reshape(-1, 3)
    dist = np.linalg.norm(pr_pos[:, None, :] - gt_pos[None, :, :], axis=-1) if len(gt) and len(nodes) else \
        np.zeros((len(nodes), len(gt)))
    same = np.array([[n["label"] == o.category for o in gt] for n in nodes], dtype=bool).reshape(len(nodes), len(gt))
    ok = (dist <= config.match_radius) & same
    cost = np.where(ok, dist, 1e6)
    pairs = []
    if len(nodes) and len(gt):
        rows, cols = linear_sum_assignment(cost)
        pairs = [(r, c) for r, c in zip(rows, cols) if ok[r, c]]
    tp = len(pairs)
    precision = tp / len(nodes) if nodes else 0.0
    recall = tp / len(gt) if gt else 0.0
    f1 = 2 * precision * recall / (precision + recall) if precision + recall else 0.0
    # Splits: a seen object with two or more nodes of its class near it.
    splits = int(sum((ok[:, j].sum() >= 2) for j in range(len(gt)))) if len(nodes) else 0
    # Label accuracy over nodes that sit on some object, whatever their class.
    near = dist <= config.match_radius
    placed = [i for i in range(len(nodes)) if near[i].any()]
    label_ok = sum(bool(same[i, int(np.argmin(np.where(near[i], dist[i], np.inf)))]) for i in placed)
    cloud = _cloud_accuracy(scene, gt, nodes, pairs, graph_dir, config)
    return {"nodes": len(nodes), "ground_truth": len(gt), "matched": tp, "precision": precision, "recall": recall,
            "f1": f1, "splits": splits, "split_rate": splits / len(gt) if gt else 0.0,
            "label_accuracy": label_ok / len(placed) if placed else 0.0,
            "pointcloud_mean_error": cloud}


def _cloud_accuracy(scene, gt, nodes, pairs, graph_dir: Path, config: ScoreConfig) -> float | None:
    errors = []
    for r, c in pairs:
        rel = nodes[r].get("pointcloud")
        if not rel:
            continue
        pts = _read_points(graph_dir / rel)
        if len(pts) == 0:
            continue
        surface = _sample(scene.world_mesh(gt[c].id), config.samples_per_m2 * 4)
        errors.append(float(cKDTree(surface).query(pts)[0].mean()))
    return float(np.mean(errors)) if errors else None


def score_mesh(scene: Scene, graph: SceneGraph, graph_dir: Path, dataset, config: ScoreConfig) -> dict | None:
    rel = graph.g.graph.get("mesh")
    if not rel:
        return None
    mesh = trimesh.load(graph_dir / rel, force="mesh", process=False)
    truth = [scene.world_mesh(o.id) for o in scene.objects] + list(scene.structure_meshes.values())
    true_pts = _sample(trimesh.util.concatenate(truth), config.samples_per_m2)
    pred_pts = _sample(mesh, config.samples_per_m2) if len(mesh.faces) else np.asarray(mesh.vertices)
    acc = float(np.mean(cKDTree(true_pts).query(np.asarray(mesh.vertices))[0] <= config.surface_tolerance))
    out = {"vertices": int(len(mesh.vertices)), "accuracy": acc, "completeness": None}
    if dataset is not None:
        seen = _seen_surface(dataset)
        out["completeness"] = float(np.mean(cKDTree(pred_pts).query(seen)[0] <= config.surface_tolerance))
    return out


def score_places(scene: Scene, graph: SceneGraph) -> dict | None:
    places = graph.nodes(Layer.PLACES)
    if not places:
        return None
    boxes = [np.asarray(w.aabb) for w in scene.walls] + [np.asarray(o.aabb) for o in scene.objects]
    inside = 0
    for p in places:
        x, y, z = p["position"]
        probe = np.array([x, y, z + 0.5])  # at robot height above the floor the place sits on
        inside += any(np.all(probe >= b[0]) and np.all(probe <= b[1]) for b in boxes)
    sub = graph.g.subgraph([p["id"] for p in places])
    floors = sorted({p.get("floor", 0) for p in places})
    connected = all(nx.is_connected(sub.subgraph([p["id"] for p in places if p.get("floor", 0) == f]))
                    for f in floors)
    return {"places": len(places), "in_free_space": 1.0 - inside / len(places),
            "min_clearance": float(min(p.get("clearance", 0.0) for p in places)), "connected_per_floor": connected}


def score(scene: Scene, graph_path: str | os.PathLike, dataset_root: str | os.PathLike | None = None,
          config: ScoreConfig = ScoreConfig()) -> dict:
    """metrics.json for layers 1 and 2."""
    graph_path = Path(graph_path)
    if scene.objects and not scene.object_meshes:
        raise UsageError("scoring needs the ground-truth meshes: give --gt a scene.json with its scene.glb beside it")
    graph = SceneGraph.read(graph_path)
    dataset = None
    if dataset_root is not None:
        from sensors.dataset import DatasetReader

        dataset = DatasetReader(dataset_root)
        if not dataset.has("instance"):
            raise UsageError(f"dataset {dataset_root} has no instance images to tell which objects were seen")
    seen = seen_objects(dataset, config) if dataset is not None else None
    return {"schema": "simharness.metrics/1", "config": asdict(config),
            "objects": score_objects(scene, graph, seen, config, graph_path.parent),
            "mesh": score_mesh(scene, graph, graph_path.parent, dataset, config),
            "places": score_places(scene, graph)}


def _sample(mesh: trimesh.Trimesh, per_m2: float) -> np.ndarray:
    n = int(np.clip(mesh.area * per_m2, 100, 2_000_000))
    pts, _ = trimesh.sample.sample_surface(mesh, n, seed=0)
    return np.asarray(pts)


def _seen_surface(dataset, max_points: int = 400_000) -> np.ndarray:
    """Back-projected clean depth of the dataset's frames: the true surface the robot saw."""
    K = dataset.intrinsics.K
    chunks = []
    step = max(1, len(dataset) // 60)
    for i in range(0, len(dataset), step):
        f = dataset.frame(i)
        v, u = np.nonzero(f.depth[::4, ::4] > 0)
        z = f.depth[::4, ::4][v, u]
        u, v = u * 4, v * 4
        p = np.stack([(u - K[0, 2]) * z / K[0, 0], (v - K[1, 2]) * z / K[1, 1], z], -1)
        chunks.append(p @ f.T_world_camera[:3, :3].T + f.T_world_camera[:3, 3])
    pts = np.concatenate(chunks) if chunks else np.zeros((0, 3))
    if len(pts) > max_points:
        pts = pts[np.random.default_rng(0).choice(len(pts), max_points, replace=False)]
    return pts


def _read_points(path: Path) -> np.ndarray:
    cloud = trimesh.load(path, process=False)
    return np.asarray(cloud.vertices)
