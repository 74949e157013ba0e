"""Rerun recordings of a render, a build or a run: ``--rerun FILE.rrd``, opened with ``rerun FILE.rrd``.

Needs the optional rerun SDK (``pip install rerun-sdk``, or this project's ``[rerun]`` extra).
The recording is made from the files the command wrote, so it shows exactly what is on disk. The
world is ours (z up, metres); entities, on the timeline ``frame`` where they change per frame:

=============================  ====================================================  ==========
entity                         what                                                  from
=============================  ====================================================  ==========
world/camera                   the camera pose per frame (T_world_camera) and its    dataset
                               pinhole (OpenCV axes: x right, y down, z forward)
world/camera/rgb, .../depth    colour and depth in metres per frame                  dataset
world/camera_path              the camera centres as one line                        dataset
world/truth/mesh               the scene's meshes (structure and objects)            scene
world/truth/objects            object boxes (world AABBs) labelled by category       scene
world/truth/rooms              room outlines at floor height, labelled               scene
world/graph/mesh               the pipeline's labelled mesh (mesh.ply)               graph
world/graph/objects            object boxes labelled by their label                  graph
world/graph/rooms              room outlines (or positions) labelled, "?" unlabeled  graph
world/graph/nodes              every node, labelled by its id                        graph
world/graph/edges              every edge as a line between its nodes                graph
=============================  ====================================================  ==========

The recording id is derived from the inputs, but an .rrd file holds the time of writing, so two
recordings of the same run differ in those bytes.
"""

from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh

from simharness.errors import UsageError

INSTALL_HINT = "pip install rerun-sdk, or install this project with its [rerun] extra (pip install -e '.[rerun]')"


@dataclass(frozen=True)
class RecordingSummary:
    """What a recording holds.

    Attributes
    ----------
    path : Path
        The .rrd file.
    frames : int
        Frames logged on the ``frame`` timeline (0 without a dataset).
    entities : tuple of str
        The entity paths logged, sorted.
    """

    path: Path
    frames: int
    entities: tuple[str, ...]


def rerun_sdk():
    """The rerun module; `UsageError` saying how to install it when it is missing."""
    try:
        import rerun
    except ImportError as e:
        raise UsageError(f"--rerun needs the rerun SDK ({e}): {INSTALL_HINT}") from None
    return rerun


def check_rrd_path(path: str | os.PathLike) -> Path:
    """`path` if it ends in .rrd and rerun can be imported (checked before the work, not after)."""
    path = Path(path)
    if path.suffix != ".rrd":
        raise UsageError(f"--rerun {path}: must end in '.rrd' (the file rerun opens)")
    rerun_sdk()
    return path


def _mesh_colors(mesh: trimesh.Trimesh) -> np.ndarray | None:
    try:
        colors = np.asarray(mesh.visual.to_color().vertex_colors)
    except (AttributeError, ValueError):
        return None
    return colors[:, :3] if len(colors) == len(mesh.vertices) else None


def _log_mesh(rr, rec, entity: str, mesh: trimesh.Trimesh) -> None:
    rec.log(entity, rr.Mesh3D(vertex_positions=np.asarray(mesh.vertices, np.float32),
                              triangle_indices=np.asarray(mesh.faces, np.uint32),
                              vertex_colors=_mesh_colors(mesh)), static=True)


def _outline(polygon, z: float) -> np.ndarray:
    pts = np.asarray(polygon, np.float64).reshape(-1, 2)
    closed = np.vstack([pts, pts[:1]])
    return np.column_stack([closed, np.full(len(closed), z)])


def _log_dataset(rr, rec, dataset) -> int:
    k = dataset.intrinsics
    rec.log("world/camera", rr.Pinhole(image_from_camera=k.K, width=k.width, height=k.height,
                                       camera_xyz=rr.ViewCoordinates.RDF), static=True)
    rec.log("world/camera_path", rr.LineStrips3D([dataset.poses[:, :3, 3]]), static=True)
    for i in range(len(dataset)):
        rec.set_time("frame", sequence=i)
        T = dataset.poses[i]
        rec.log("world/camera", rr.Transform3D(translation=T[:3, 3], mat3x3=T[:3, :3]))
        rec.log("world/camera/rgb", rr.Image(dataset.rgb(i)))
        rec.log("world/camera/depth", rr.DepthImage(dataset.depth(i), meter=1.0))
    return len(dataset)


def _log_scene(rr, rec, scene) -> None:
    meshes = list(scene.structure_meshes.values()) + [scene.world_mesh(o.id) for o in scene.objects
                                                      if o.id in scene.object_meshes]
    if meshes:
        _log_mesh(rr, rec, "world/truth/mesh", trimesh.util.concatenate(meshes))
    if scene.objects:
        lo = np.array([o.aabb[0] for o in scene.objects], float)
        hi = np.array([o.aabb[1] for o in scene.objects], float)
        rec.log("world/truth/objects", rr.Boxes3D(centers=(lo + hi) / 2, half_sizes=(hi - lo) / 2,
                                                  labels=[o.category for o in scene.objects]), static=True)
    elevation = {f.id: f.elevation for f in scene.floors}
    rec.log("world/truth/rooms", rr.LineStrips3D([_outline(r.polygon, elevation[r.floor]) for r in scene.rooms],
                                                 labels=[f"{r.id} {r.label}" for r in scene.rooms]), static=True)


def _log_graph(rr, rec, graph_path: Path) -> None:
    from sg_pipeline.graph import Layer, SceneGraph

    graph = SceneGraph.read(graph_path)
    g = graph.g
    if g.graph.get("mesh"):
        _log_mesh(rr, rec, "world/graph/mesh", trimesh.load(graph_path.parent / g.graph["mesh"], force="mesh",
                                                             process=False))
    objects = [n for n in graph.nodes(Layer.OBJECTS) if (n.get("bbox") or {}).get("aabb")]
    if objects:
        box = np.array([n["bbox"]["aabb"] for n in objects], float)
        rec.log("world/graph/objects", rr.Boxes3D(centers=box.mean(axis=1), half_sizes=(box[:, 1] - box[:, 0]) / 2,
                                                  labels=[str(n.get("label")) for n in objects]), static=True)
    rooms = graph.nodes(Layer.ROOMS)
    outlined = [r for r in rooms if r.get("polygon")]
    if outlined:
        rec.log("world/graph/rooms", rr.LineStrips3D([_outline(r["polygon"], r["position"][2]) for r in outlined],
                                                     labels=[f"{r['id']} {r.get('label') or '?'}" for r in outlined]),
                static=True)
    elif rooms:
        rec.log("world/graph/rooms", rr.Points3D([r["position"] for r in rooms], radii=0.15,
                                                 labels=[f"{r['id']} {r.get('label') or '?'}" for r in rooms]),
                static=True)
    nodes = list(g.nodes(data=True))
    rec.log("world/graph/nodes", rr.Points3D([d["position"] for _, d in nodes], radii=0.05,
                                             labels=[n for n, _ in nodes], class_ids=[d["layer"] for _, d in nodes]),
            static=True)
    rec.log("world/graph/edges", rr.LineStrips3D([[g.nodes[a]["position"], g.nodes[b]["position"]]
                                                  for a, b in g.edges()]), static=True)


def write_recording(path: str | os.PathLike, *, scene=None, dataset: str | os.PathLike | None = None,
                    graph: str | os.PathLike | None = None) -> RecordingSummary:
    """Write an .rrd recording of whichever of a scene (`scenes.model.Scene`), a dataset folder and a
    graph.json are given."""
    rr = rerun_sdk()
    path = check_rrd_path(path)
    from sensors.dataset import DatasetReader

    reader = DatasetReader(dataset) if dataset is not None else None
    key = f"{getattr(scene, 'seed', None)}|{Path(dataset).resolve() if dataset else ''}|{graph or ''}"
    rec = rr.RecordingStream("simharness", recording_id=hashlib.sha256(key.encode()).hexdigest()[:32])
    path.parent.mkdir(parents=True, exist_ok=True)
    rec.save(path)
    rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    frames = _log_dataset(rr, rec, reader) if reader is not None else 0
    if scene is not None:
        _log_scene(rr, rec, scene)
    if graph is not None:
        _log_graph(rr, rec, Path(graph))
    rec.flush()
    rec.disconnect()
    return RecordingSummary(path, frames, tuple(sorted(read_entities(path))))


def read_entities(path: str | os.PathLike) -> dict[str, set[str]]:
    """Entity path -> the component columns logged to it, read back with rerun's own RRD reader."""
    rr = rerun_sdk()
    out: dict[str, set[str]] = {}
    for chunk in rr.chunk.RrdReader(str(path)).stream():
        if chunk.entity_path.startswith("/__"):
            continue  # rerun's own properties
        columns = out.setdefault(chunk.entity_path.lstrip("/"), set())
        columns.update(str(name) for name in chunk.to_record_batch().schema.names)
    return out
