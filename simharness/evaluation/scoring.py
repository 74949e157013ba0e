"""Scoring a scene graph against the simulator's ground truth, layer by layer.

It reads only graph.json and the files it references, so it scores any pipeline that writes the
format. Objects: a node matches a ground-truth object of its class within `match_radius` of the
object's centre (one to one, nearest first); recall counts the objects the robot saw (when the
dataset is given: at least `min_frames` frames with `min_pixels` pixels of the object). Mesh:
accuracy is the share of mesh points within `surface_tolerance` of the true surface, completeness
the share of the seen true surface (depth back-projected from the dataset) within it of the mesh.

Rooms, Hydra's definition: on a grid of `room_cell` metres over each floor, a ground-truth room is
the cells inside its polygon (the interior inside the wall faces); a predicted room is the cells inside its ``polygon`` (or, for graphs without polygons,
within the clearance of its places). Precision is the mean over predicted rooms of their largest
overlap with one true room divided by their size; recall the mean over true rooms of their largest
overlap with one predicted room divided by theirs. Stair flights and stairwell openings (holes in
the floor above a flight) belong to neither. Each predicted room stands for the true room it
overlaps most: labels are right when they equal that room's label, objects when their parent room
stands for the room they are in. Floors match one to one by elevation within `floor_tolerance`.
"""

from __future__ import annotations

import os
from collections import Counter
from concurrent.futures import ThreadPoolExecutor
from contextlib import nullcontext
from dataclasses import asdict
from functools import cached_property
from pathlib import Path

import networkx as nx
import numpy as np
import trimesh
from scipy.spatial import cKDTree

from scenes.model import Scene
from sensors.kept import Digest, Kept
from sg_pipeline.graph import Layer, SceneGraph
from simharness.errors import HarnessError, UsageError
from simharness.evaluation.matching import ObjectMatch, match_floors, match_objects, room_floor, room_overlap
from simharness.evaluation.score_config import ScoreConfig


def seen_objects(dataset, config: ScoreConfig) -> set[int]:
    """Instance ids visible in at least `min_frames` frames with `min_pixels` pixels."""
    frames: Counter[int] = Counter()
    for i in range(len(dataset)):
        inst = dataset.label(i, "instance")
        ids, counts = np.unique(inst, return_counts=True)
        frames.update(int(k) for k, n in zip(ids, counts) if k > 0 and n >= config.min_pixels)
    return {k for k, n in frames.items() if n >= config.min_frames}


def score_objects(scene: Scene, graph: SceneGraph, seen: set[int] | None, config: ScoreConfig,
                  graph_dir: Path, match: ObjectMatch | None = None, truth: Truth | None = None) -> dict:
    m = match or match_objects(scene, graph, seen, config)
    gt, nodes, dist, same, pairs = m.gt, m.nodes, m.dist, m.same, m.pairs
    ok = (dist <= config.match_radius) & same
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
    cloud = _cloud_accuracy(truth or Truth(scene, config), gt, nodes, pairs, graph_dir)
    return {"nodes": len(nodes), "ground_truth": len(gt), "matched": tp, "precision": precision, "recall": recall,
            "f1": f1, "splits": splits, "split_rate": splits / len(gt) if gt else 0.0,
            "label_accuracy": label_ok / len(placed) if placed else 0.0,
            "pointcloud_mean_error": cloud}


def _cloud_accuracy(truth: Truth, gt, nodes, pairs, graph_dir: Path) -> float | None:
    errors = []
    for r, c in pairs:
        rel = nodes[r].get("pointcloud")
        if not rel:
            continue
        pts = _read_points(graph_dir / rel)
        if len(pts) == 0:
            continue
        errors.append(float(truth.object(gt[c].id).query(pts, workers=-1)[0].mean()))
    return float(np.mean(errors)) if errors else None


class Truth:
    """The part of scoring that needs the scene alone: KD-trees of points sampled on its true surfaces
    (each object's at 4 x `ScoreConfig.samples_per_m2` for its point-cloud error, all of them at
    `samples_per_m2` for the mesh's accuracy).

    ``background=True`` makes every tree at once on a thread of its own (numpy and the KD-tree builds
    release the GIL): `simharness run` starts it after generating the scene, so the trees are made
    on the second core while render and build run; otherwise each is made when first asked for.
    Scores are the same either way.
    """

    def __init__(self, scene: Scene, config: ScoreConfig = ScoreConfig(), *, background: bool = False) -> None:
        self.scene, self.config = scene, config
        self._objects: dict[str, cKDTree] = {}
        self._surface: cKDTree | None = None
        self._made = None
        if background:
            pool = ThreadPoolExecutor(1, thread_name_prefix="score-truth")
            self._made = pool.submit(self._make_all)
            pool.shutdown(wait=False)  # the thread ends when the trees are made

    @classmethod
    def of(cls, scene: Scene, config: ScoreConfig = ScoreConfig(), *, background: bool = False) -> Truth:
        """The Truth of `scene` and `config`: the one made earlier in this process for the same scene
        content and config (a run repeated or resumed in one interpreter, several graphs scored against
        one scene; the last two are kept), else a new one, kept. Its trees are the same either way."""
        key = (scene_digest(scene), config)
        truth = _kept.get(key)
        made = truth._made if truth is not None else None
        failed = made is not None and made.done() and made.exception() is not None  # a background build that raised
        if truth is None or failed:
            truth = cls(scene, config, background=background)
            _kept.put(key, truth)
        return truth

    @cached_property
    def digest(self) -> bytes:
        """`scene_digest` of its scene."""
        return scene_digest(self.scene)

    def _make_all(self) -> None:
        for o in self.scene.objects:
            self._objects[o.id] = self._object_tree(o.id)
        self._surface = self._surface_tree()

    def _wait(self) -> None:
        if self._made is not None:
            self._made.result()

    def object(self, object_id: str) -> cKDTree:
        """The tree of the samples on one object's surface (m, world frame)."""
        self._wait()
        if object_id not in self._objects:
            self._objects[object_id] = self._object_tree(object_id)
        return self._objects[object_id]

    def surface(self) -> cKDTree:
        """The tree of the samples on every true surface, objects and structure (m, world frame)."""
        self._wait()
        if self._surface is None:
            self._surface = self._surface_tree()
        return self._surface

    def _object_tree(self, object_id: str) -> cKDTree:
        return _tree(_sample(self.scene.world_mesh(object_id), self.config.samples_per_m2 * 4))

    def _surface_tree(self) -> cKDTree:
        meshes = [self.scene.world_mesh(o.id) for o in self.scene.objects] + list(self.scene.structure_meshes.values())
        return _tree(_sample(trimesh.util.concatenate(meshes), self.config.samples_per_m2))


#: Truths kept by `Truth.of` (up to 2 million samples and their tree each), by scene digest and config.
_kept: Kept[Truth] = Kept(2)


def scene_digest(scene: Scene) -> bytes:
    """A digest of what a `Truth` reads of `scene`, in the order it reads it: each object's id, pose
    (float64 bits) and mesh, then each structure mesh (the order decides which face each sample
    falls on)."""
    d = Digest()
    for o in scene.objects:
        d.text(o.id).array(np.asarray(o.T_world_object, np.float64))
        if o.id in scene.object_meshes:
            d.array(scene.object_meshes[o.id].vertices).array(scene.object_meshes[o.id].faces)
    for name, mesh in scene.structure_meshes.items():
        d.text(name).array(mesh.vertices).array(mesh.faces)
    return d.digest()


def score_mesh(scene: Scene, graph: SceneGraph, graph_dir: Path, dataset, config: ScoreConfig,
               truth: Truth | None = None) -> dict | None:
    rel = graph.g.graph.get("mesh")
    if not rel:
        return None
    mesh = _load(graph_dir / rel, "graph.mesh", force="mesh")
    truth = truth or Truth(scene, config)
    pred_pts = _sample(mesh, config.samples_per_m2) if len(mesh.faces) else np.asarray(mesh.vertices)
    acc = _within(truth.surface(), np.asarray(mesh.vertices), config.surface_tolerance)
    out = {"vertices": int(len(mesh.vertices)), "accuracy": acc, "completeness": None}
    if dataset is not None:
        seen = _seen_surface(dataset)
        out["completeness"] = _within(_tree(pred_pts), seen, config.surface_tolerance)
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
    # Clearance is optional in graph.json (null or absent): the least of the places that give one.
    known = [p["clearance"] for p in places if p.get("clearance") is not None]
    return {"places": len(places), "in_free_space": 1.0 - inside / len(places),
            "min_clearance": float(min(known)) if known else None, "connected_per_floor": connected}


def score_rooms(scene: Scene, graph: SceneGraph, config: ScoreConfig, match: ObjectMatch | None = None) -> dict | None:
    """Room segmentation (Hydra's precision and recall), count, labels and object parents."""
    pred = graph.nodes(Layer.ROOMS)
    if not pred:
        return None
    ov = room_overlap(scene, graph, config)
    with np.errstate(invalid="ignore", divide="ignore"):
        prec = np.where(ov.pred_cells > 0, ov.overlap.max(axis=0, initial=0) / np.maximum(ov.pred_cells, 1), 0.0)
        rec = np.where(ov.gt_cells > 0, ov.overlap.max(axis=1, initial=0) / np.maximum(ov.gt_cells, 1), 0.0)
    precision, recall = float(prec.mean()), float(rec.mean()) if len(rec) else 0.0
    best = ov.best_gt()
    gt_by_id = {r.id: r for r in scene.rooms}
    labels = _label_metrics(pred, best, gt_by_id)
    out = {"predicted": len(pred), "ground_truth": len(scene.rooms), "count_error": len(pred) - len(scene.rooms),
           "precision": precision, "recall": recall,
           "f1": 2 * precision * recall / (precision + recall) if precision + recall else 0.0, **labels}
    out["object_parent_accuracy"] = _parent_accuracy(graph, match, best) if match is not None else None
    out["per_room"] = [{"id": r["id"], "gt": best[r["id"]], "precision": float(p), "label": r.get("label"),
                        "direct_label": r.get("direct_label")} for r, p in zip(pred, prec)]
    out["per_gt_room"] = [{"id": g.id, "label": g.label, "recall": float(x)} for g, x in zip(ov.gt, rec)]
    return out


def _label_metrics(pred: list[dict], best: dict, gt_by_id: dict) -> dict:
    out: dict = {}
    confusion: dict[str, dict[str, int]] = {}
    for key, field_ in (("label", "label"), ("direct_label", "direct_label")):
        matched = [r for r in pred if best[r["id"]] is not None]
        labeled = [r for r in matched if r.get(field_)]
        correct = sum(r[field_] == gt_by_id[best[r["id"]]].label for r in labeled)
        out[f"{key}_accuracy"] = correct / len(labeled) if labeled else None
        out[f"{key}_coverage"] = len(labeled) / len(matched) if matched else None
        out[f"{key}ed_rooms"] = len(labeled)
    for r in pred:
        if best[r["id"]] is not None:
            row = confusion.setdefault(gt_by_id[best[r["id"]]].label, {})
            got = r.get("label") or "(none)"
            row[got] = row.get(got, 0) + 1
    out["confusion"] = {k: dict(sorted(v.items())) for k, v in sorted(confusion.items())}
    variants = sorted({c for r in pred for c in (r.get("by_cues") or {})})
    if variants:
        # Each prompt variant's labels on their own (objects only, objects + structure), side by side.
        out["by_cues"] = {c: _label_metrics([{"id": r["id"], **(r.get("by_cues") or {}).get(c, {}),
                                              "label": (r.get("by_cues") or {}).get(c, {}).get("polled_label")}
                                             for r in pred], best, gt_by_id) for c in variants}
        for c in variants:
            out["by_cues"][c].pop("confusion")
    return out


def _parent_accuracy(graph: SceneGraph, match: ObjectMatch, best: dict) -> float | None:
    """Share of matched objects whose parent room stands for the room the object is in."""
    if not match.pairs:
        return None
    ok = 0
    for r, c in match.pairs:
        nid = match.nodes[r]["id"]
        parents = [n for n in graph.g.neighbors(nid) if graph.g.nodes[n]["layer"] == Layer.ROOMS
                   and graph.g.edges[nid, n]["kind"] == "parent"]
        ok += bool(parents) and best.get(parents[0]) == match.gt[c].room
    return ok / len(match.pairs)


def score_floors(scene: Scene, graph: SceneGraph, config: ScoreConfig) -> dict | None:
    floors = graph.nodes(Layer.FLOORS)
    if not floors:
        return None
    fmap = match_floors(scene, graph, config)
    gt_elev = {f.id: f.elevation for f in scene.floors}
    errors = [abs(float(f.get("elevation", f["position"][2])) - gt_elev[fmap[f["id"]]]) for f in floors
              if f["id"] in fmap]
    ov = room_overlap(scene, graph, config)
    best = ov.best_gt()
    gt_floor = {r.id: r.floor for r in scene.rooms}
    rooms = [r for r in ov.pred if best[r["id"]] is not None]
    right = sum(room_floor(graph, r, fmap) == gt_floor[best[r["id"]]] for r in rooms)
    return {"predicted": len(floors), "ground_truth": len(scene.floors), "matched": len(fmap),
            "accuracy": len(fmap) / max(len(floors), len(scene.floors)),
            "room_floor_accuracy": right / len(rooms) if rooms else None,
            "elevation_error": float(np.mean(errors)) if errors else None}


def check_dataset_scene(scene: Scene, dataset_root: str | os.PathLike) -> None:
    """Raise `UsageError` unless the dataset was rendered from `scene` (render.json's scene_sha256).

    A dataset without render.json, or whose render.json predates the hash, is another tool's and
    is taken as it is.
    """
    import json

    from sensors.files import read_bounded
    from simharness.sim.scene_hash import scene_sha256

    path = Path(dataset_root) / "render.json"
    if not path.exists():
        return
    try:
        doc = json.loads(read_bounded(path))
    except (OSError, ValueError) as e:
        raise UsageError(f"{path} is not readable JSON ({e}): the dataset is damaged; render it again") from None
    if not isinstance(doc, dict):
        raise UsageError(f"{path} holds a JSON {type(doc).__name__}, not the render record (an object): the dataset "
                         f"is damaged; render it again")
    recorded = doc.get("scene_sha256")
    if recorded is None:
        return
    if not (isinstance(recorded, str) and len(recorded) == 64):
        raise UsageError(f"{path}: scene_sha256 {recorded!r} is not a sha256 (64 hex digits): the dataset is damaged; "
                         f"render it again")
    if recorded != scene_sha256(scene):
        raise UsageError(f"dataset {dataset_root} was rendered from another scene (render.json scene_sha256 "
                         f"{str(recorded)[:12]}..., seed {doc.get('seed')!r}) than --gt (sha256 "
                         f"{scene_sha256(scene)[:12]}..., seed {scene.seed}): give the dataset of this scene")


#: Threads `score` runs on where its caller gives none: the mesh on a second core beside the other layers.
SCORE_THREADS = 2


def score(scene: Scene, graph_path: str | os.PathLike, dataset_root: str | os.PathLike | None = None,
          config: ScoreConfig = ScoreConfig(), *, truth: Truth | None = None, threads: int = SCORE_THREADS) -> dict:
    """metrics.json: every layer the graph has (rooms and floors are None for a graph without them).

    `truth`: the scene's surface trees made beforehand (`Truth`, of this scene and config).
    `threads`: 1 scores the layers one after another; more score the mesh on a second thread beside
    the others. The metrics do not depend on it, so it is no setting of `config`.
    """
    if isinstance(threads, bool) or not isinstance(threads, int) or threads < 1:
        raise UsageError(f"score threads = {threads!r}: must be an integer >= 1")
    graph_path = Path(graph_path)
    other_scene = truth is not None and truth.scene is not scene and truth.digest != scene_digest(scene)
    if truth is not None and (truth.config != config or other_scene):
        raise HarnessError("score: truth was made for another scene or ScoreConfig than it is asked to score with")
    truth = truth or Truth.of(scene, config)
    if scene.objects and not scene.object_meshes:
        raise UsageError("scoring needs the ground-truth meshes: give --gt a scene.json with its scene.glb beside it")
    graph = SceneGraph.read(graph_path)
    dataset = None
    if dataset_root is not None:
        from sensors.dataset import DatasetReader

        dataset = DatasetReader(dataset_root)
        if not dataset.has("instance"):
            raise UsageError(f"dataset {dataset_root} has no instance images to tell which objects were seen")
        check_dataset_scene(scene, dataset_root)
    # The mesh (sampling millions of surface points, their trees) is scored beside the other layers:
    # its numpy and KD-tree work releases the GIL, so a second core halves the wait.
    with ThreadPoolExecutor(1) if threads > 1 else nullcontext() as pool:
        mesh_args = (scene, graph, graph_path.parent, dataset, config, truth)
        mesh = pool.submit(score_mesh, *mesh_args) if pool is not None else None
        seen = seen_objects(dataset, config) if dataset is not None else None
        match = match_objects(scene, graph, seen, config)
        metrics = {"schema": "simharness.metrics/1", "config": asdict(config),
                   "objects": score_objects(scene, graph, seen, config, graph_path.parent, match, truth),
                   "mesh": mesh.result() if mesh is not None else score_mesh(*mesh_args),
                   "places": score_places(scene, graph),
                   "rooms": score_rooms(scene, graph, config, match),
                   "floors": score_floors(scene, graph, config)}
    if dataset is not None:
        from simharness.evaluation.trajectory_metrics import score_trajectory

        # The poses the pipeline built on (trajectory.txt beside graph.json), where it wrote them.
        metrics["trajectory"] = score_trajectory(graph_path.parent / "trajectory.txt", dataset)
    # A layer the graph does not have is not scored (null), never scored as zero; say which.
    metrics["not_scored"] = [k for k in NOT_SCORED_REASON if metrics[k] is None]
    return metrics


#: Layers that are None in metrics.json when the graph lacks them, and what it lacks then.
NOT_SCORED_REASON = {"mesh": "no mesh file", "places": "no place nodes", "rooms": "no room nodes",
                     "floors": "no floor nodes"}


#: Samples (and faces) handled at once by `_sample`: its temporaries stay a few megabytes, reused
#: chunk after chunk, instead of (n, 3) arrays of fresh memory (on the 2-core VMs measured, the
#: first touch of fresh memory cost more than the arithmetic on it).
_SAMPLE_CHUNK = 1 << 16


def _sample(mesh: trimesh.Trimesh, per_m2: float) -> np.ndarray:
    """(n, 3) float64 points on `mesh`, area-weighted, n from the density (100 to 2 million).

    The same points, bit for bit, as ``trimesh.sample.sample_surface(mesh, n, seed=0)`` (the same
    draws, each point from the same float operations), ordered by face instead of by draw: scoring
    only measures distances to them, so their order is free, and face order makes the face lookups
    and gathers sequential (random ones over a mesh of half a million faces were most of the time).
    """
    v, f = np.asarray(mesh.vertices, np.float64), np.asarray(mesh.faces)
    areas = _face_areas(v, f)
    n = int(np.clip(areas.sum() * per_m2, 100, 2_000_000))
    cum = np.cumsum(areas)
    random = np.random.default_rng(0).random
    draw = random(n)
    draw *= cum[-1]
    r = random((n, 2))
    order = np.argsort(draw)
    origin = np.take(v, f[:, 0], axis=0)
    e1, e2 = np.take(v, f[:, 1], axis=0) - origin, np.take(v, f[:, 2], axis=0) - origin
    out = np.empty((n, 3))
    for start in range(0, n, _SAMPLE_CHUNK):
        pick = order[start:start + _SAMPLE_CHUNK]
        face = np.searchsorted(cum, np.take(draw, pick))
        rc = np.take(r, pick, axis=0)
        # A pair outside the triangle (summing over 1) is folded back into it.
        rc[(rc[:, 0] + rc[:, 1]) > 1.0] -= 1.0
        np.abs(rc, out=rc)
        chunk = out[start:start + len(pick)]
        np.take(e1, face, axis=0, out=chunk)
        chunk *= rc[:, :1]
        edge = np.take(e2, face, axis=0)
        edge *= rc[:, 1:]
        chunk += edge
        chunk += np.take(origin, face, axis=0)
    return out


def _face_areas(v: np.ndarray, f: np.ndarray) -> np.ndarray:
    """trimesh's ``mesh.area_faces`` (its own function, row by row the same operations), a chunk of
    faces at a time instead of through (faces, 3, 3) temporaries."""
    return np.concatenate([trimesh.triangles.area(np.take(v, f[i:i + _SAMPLE_CHUNK], axis=0))
                           for i in range(0, len(f), _SAMPLE_CHUNK)] or [np.zeros(0)])


def _seen_surface(dataset, max_points: int = 400_000) -> np.ndarray:
    """Back-projected clean depth of the dataset's frames: the true surface the robot saw."""
    K = dataset.intrinsics.K
    chunks = []
    step = max(1, len(dataset) // 60)
    for i in range(0, len(dataset), step):
        depth, T = dataset.depth(i)[::4, ::4], dataset.poses[i]
        v, u = np.nonzero(depth > 0)
        z = depth[v, u]
        u, v = u * 4, v * 4
        p = np.stack([(u - K[0, 2]) * z / K[0, 0], (v - K[1, 2]) * z / K[1, 1], z], -1)
        chunks.append(p @ T[:3, :3].T + T[:3, 3])
    pts = np.concatenate(chunks) if chunks else np.zeros((0, 3))
    if len(pts) > max_points:
        pts = pts[np.random.default_rng(0).choice(len(pts), max_points, replace=False)]
    return pts


def _tree(points: np.ndarray) -> cKDTree:
    # Unbalanced, uncompacted trees with leaves of 64 points build about three times faster on
    # millions of surface samples (and query no slower); queries are exact either way, so the
    # metrics do not move. No caller changes the points afterwards, so the tree keeps them uncopied.
    return cKDTree(points, leafsize=64, balanced_tree=False, compact_nodes=False, copy_data=False)


def _within(surface: cKDTree, points: np.ndarray, tolerance: float) -> float:
    """Fraction of `points` within `tolerance` of the nearest of the points of the `surface` tree."""
    # The bound only prunes the search (farther neighbours come back as inf), so the answer is the
    # unbounded one; the tiny margin keeps a distance of exactly `tolerance` inside.
    d = surface.query(points, distance_upper_bound=tolerance * (1 + 1e-9), workers=-1)[0]
    return float(np.mean(d <= tolerance))


def _read_points(path: Path) -> np.ndarray:
    pts = np.asarray(getattr(_load(path, "pointcloud"), "vertices", np.zeros((0, 3))), dtype=float).reshape(-1, 3)
    if not np.isfinite(pts).all():
        raise UsageError(f"pointcloud {path}: holds points that are not finite numbers")
    return pts


def _load(path: Path, what: str, **kwargs):
    """A mesh or point-cloud file that graph.json names; `UsageError` naming it when it cannot be read."""
    if not path.is_file():
        raise UsageError(f"{what} {path}: " + ("not a regular file" if path.exists() else "no such file beside graph.json"))
    try:
        return trimesh.load(path, process=False, **kwargs)
    except Exception as e:  # trimesh raises whatever its parsers do on a damaged file
        raise UsageError(f"{what} {path}: cannot be read as a mesh or point cloud ({type(e).__name__}: {e})") from None
