"""The pipeline over a dataset folder or a live robot: all five layers of the scene graph.

Per frame (`Pipeline.add`): segment, fuse depth and mask labels into the semantic TSDF, associate
and fuse the masks' point clouds into object nodes. At the end, two phases (`Pipeline.finish` runs
both): `Pipeline.segment` makes the mesh (PLY), places from the free space, relations between
objects, rooms from the free space split by structure, floors and the building, and the free space
as a 2D map per floor (``free_space.npz``, `sg_pipeline.free_map`); `Pipeline.annotate`
adds what the LLM says, where one is given (object attributes, room labels by polling, floor
descriptions) and writes graph.json with the point clouds beside it. Between the phases a harness
may look at the segmented rooms to build its LLM (the oracle mock answers as the true room a
predicted one overlaps). It reads frames, poses and intrinsics only (and, where the segmenter is
the ``gt`` oracle, the label images it asks for): never scene.json.
"""

from __future__ import annotations

import json
import logging
import os
import time
from collections import defaultdict
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np
import trimesh

from sensors.dataset import DatasetReader, atomic_write
from sensors.errors import DatasetError
from sensors.png import png_bytes
from sensors.stream import DatasetStream
from sensors.tum import read_tum, tum_bytes
from sg_pipeline.attributes import NodeAttributes, annotate as annotate_objects
from sg_pipeline.descriptors.registry import make_descriptor
from sg_pipeline.errors import ConfigError
from sg_pipeline.floors import FloorsConfig
from sg_pipeline.free_map import FILE_NAME as FREE_MAP_FILE, FloorGrid, floor_grids, write_free_map
from sg_pipeline.graph import Layer, SceneGraph
from sg_pipeline.hierarchy import add_hierarchy, annotate_hierarchy
from sg_pipeline.llm.port import LLM
from sg_pipeline.mesh_layer import MeshConfig, SemanticTSDF, VoxelGrid, has_surface, write_ply
from sg_pipeline.objects import OBJECTS_PRESETS, THREADS, ObjectMap, ObjectNode, ObjectsConfig, snapshot_nodes
from sg_pipeline.places import PlacesConfig, build_places, check_resolution, estimate_floors
from sg_pipeline.poses.config import PosesConfig
from sg_pipeline.poses.estimate import correct_poses
from sg_pipeline.relations import is_operable, relations
from sg_pipeline.room_classification import RoomAnnotationConfig
from sg_pipeline.rooms import RoomsConfig, segment_rooms
from sg_pipeline.stairs import StairsConfig, find_stairs
from sg_pipeline.segmentation.base import Segmenter
from sg_pipeline.segmentation.registry import make_segmenter, segmenter_entry

log = logging.getLogger(__name__)
#: Frames without depth a build warns of one by one; the others are only counted.
_SKIPS_WARNED = 5


@dataclass(frozen=True)
class BuildConfig:
    """The pipeline's settings.

    Attributes
    ----------
    segmenter : str or None
        ``detector`` (the dataset's simulated detections), ``onnx:PATH`` (a YOLOv8-seg model) or
        ``gt`` (an oracle: the dataset's ground-truth instance masks). None (the default) is no
        choice, and a build refuses it: a build names its segmenter, so one that uses the oracle
        says so (and no backend works on every dataset: real robot data has neither masks nor
        detections).
    descriptor : str
        ``builtin`` (no weights) or ``onnx:PATH`` (an image encoder such as a CLIP vision tower).
    frame_stride : int
        Use every k-th frame.
    mesh : MeshConfig
    places : PlacesConfig
    objects : ObjectsConfig or None
        None picks `OBJECTS_PRESETS` by segmenter: ``gt`` masks are exact, detector and model masks
        bleed over edges and include spurious ones.
    rooms : RoomsConfig
    stairs : StairsConfig
        How flights of stairs are found in the map (a room holding one is said to have stairs).
    floors : FloorsConfig
    annotation : RoomAnnotationConfig
        How rooms are labelled where an LLM is given.
    structure_labels : tuple of str
        Class names that are structure, not objects (their voxels may split rooms).
    noisy : bool
        Read the dataset's noisy variants where present (depth_noisy/, rgb_noisy/, poses_noisy.txt:
        what a real robot gives) instead of the clean images and poses.
    poses : PosesConfig
        Whether the build trusts the dataset's poses or corrects them first (`sg_pipeline.poses`);
        its default, ``auto``, corrects the odometry of a noisy build and trusts clean poses.
    """

    segmenter: str | None = None
    descriptor: str = "builtin"
    frame_stride: int = 1
    mesh: MeshConfig = field(default_factory=MeshConfig)
    places: PlacesConfig = field(default_factory=PlacesConfig)
    objects: ObjectsConfig | None = None
    rooms: RoomsConfig = field(default_factory=RoomsConfig)
    stairs: StairsConfig = field(default_factory=StairsConfig)
    floors: FloorsConfig = field(default_factory=FloorsConfig)
    annotation: RoomAnnotationConfig = field(default_factory=RoomAnnotationConfig)
    structure_labels: tuple[str, ...] = ("wall", "floor", "ceiling", "door", "stairs", "window")
    noisy: bool = False
    poses: PosesConfig = field(default_factory=PosesConfig)

    def check(self) -> None:
        """The checks across fields and of the names given, which a complete config passes (each field is
        checked where it is made): `ConfigError` before any frame is read."""
        if self.frame_stride < 1:
            raise ConfigError(f"frame_stride = {self.frame_stride!r}: must be >= 1")
        segmenter_entry(self.segmenter)  # no segmenter named, or a typo
        check_resolution(self.places.resolution, self.mesh.voxel_size)


@dataclass
class BuildResult:
    """What a build wrote: graph.json, the frames read (`skipped`: the indices of those without depth,
    `Pipeline.add`), the nodes per layer and the seconds per step."""

    graph_path: Path
    frames: int
    objects: int
    places: int
    rooms: int
    floors: int
    seconds: dict[str, float]
    skipped: tuple[int, ...] = ()


@dataclass
class Segmented:
    """The pipeline between its two phases: layers 1 to 5 segmented, nothing annotated yet.

    Attributes
    ----------
    graph : SceneGraph
        Places, objects, rooms, floors and the building; object descriptions empty, room labels
        and descriptions None.
    out : Path
        The folder of graph.json; mesh.ply and objects/*.ply are written already.
    nodes : list of ObjectNode
        The object nodes the graph's objects come from (their best views are what an LLM sees).
    meta : dict
        The graph attributes graph.json gets (mesh, labels, config, frames: fused, skipped_frames:
        the indices of those without depth, floor_heights, rooms).
    """

    graph: SceneGraph
    out: Path
    nodes: list[ObjectNode]
    meta: dict


class Pipeline:
    """The pipeline fed frame by frame: from a dataset folder (`build`) or a live robot.

    Parameters
    ----------
    intrinsics : sensors.camera.Intrinsics
    segmenter : Segmenter
        Any backend of `sg_pipeline.segmentation`; its `class_names` are the vocabulary (mesh
        labels are their sorted index + 1; 0 is none).
    config : BuildConfig
    threads : int
        Threads of the parts that run on several (the objects layer, the LLM's crops); the graph
        does not depend on it, so it is no setting of the build.
    """

    def __init__(self, intrinsics, segmenter: Segmenter, config: BuildConfig, *, threads: int = THREADS) -> None:
        self.config = config
        self.threads = threads
        self.segmenter = segmenter
        self.names = sorted(set(segmenter.class_names))
        self.index = {n: i + 1 for i, n in enumerate(self.names)}
        self.tsdf = SemanticTSDF(config.mesh, intrinsics, len(self.names) + 1)
        objects_config = config.objects or OBJECTS_PRESETS["gt" if config.segmenter == "gt" else "detector"]
        self.objects = ObjectMap(objects_config, make_descriptor(config.descriptor), threads)
        self.seconds: dict[str, float] = defaultdict(float)
        self.frames = 0
        #: Indices of the frames skipped for want of depth (`add`).
        self.skipped: list[int] = []

    def add(self, frame) -> bool:
        """Segment one `sensors.frame.Frame` and fuse it into both layers; False where it has no depth
        within the mesh's range (a sensor dropout: all zeros, or all beyond it), which adds nothing to
        any layer: it is skipped, with a warning, and counted in `skipped`."""
        if not has_surface(frame.depth, self.config.mesh):
            self.skipped.append(int(frame.index))
            if len(self.skipped) <= _SKIPS_WARNED:
                log.warning("frame %d: no depth within [%g, %g] m (a sensor dropout?): skipped%s", frame.index,
                            self.config.mesh.depth_min, self.config.mesh.depth_max,
                            "; further ones are skipped quietly (graph.json skipped_frames lists every one)"
                            if len(self.skipped) == _SKIPS_WARNED else "")
            return False
        t1 = time.perf_counter()
        masks = self.segmenter.segment(frame)
        t2 = time.perf_counter()
        labels = np.zeros(frame.depth.shape, np.int32)
        for m in masks:
            labels[m.mask] = self.index.get(m.label, 0)
        self.tsdf.integrate(frame, labels)
        t3 = time.perf_counter()
        self.objects.update(frame, masks)
        t4 = time.perf_counter()
        self.seconds["segmentation"] += t2 - t1
        self.seconds["tsdf"] += t3 - t2
        self.seconds["objects"] += t4 - t3
        self.frames += 1
        return True

    def segment(self, out_dir: str | os.PathLike, floor_heights: Sequence[float] | None = None) -> Segmented:
        """Phase one of the end: layers 1 to 5 without annotation; writes mesh.ply and objects/ to `out_dir`.

        `floor_heights` (metres) are the floors' elevations where the caller knows them; by default
        they are found from the surface below the cameras (`sg_pipeline.places.estimate_floors`)."""
        out = Path(out_dir)
        (out / "objects").mkdir(parents=True, exist_ok=True)
        with _timed(self.seconds, "objects"):
            nodes = self.objects.finalize()
        # The mesh is an output only: it is extracted and written on a second thread while the
        # places and rooms are made (both read the finished TSDF; Open3D and numpy leave the GIL).
        with ThreadPoolExecutor(1, thread_name_prefix="mesh") as pool:
            meshing = pool.submit(self._write_mesh, out / "mesh.ply")
            with _timed(self.seconds, "places"):
                free = self.tsdf.free_space()
                places = build_places(free, floor_heights, self.config.places)
                # Where the robot can drive, for acting on the graph later (an extra output: graph.json
                # does not change).
                write_free_map(out / FREE_MAP_FILE, floor_grids(free, places.floor_heights, self.config.places))
            with _timed(self.seconds, "rooms"):
                object_voxels = self._object_voxels()
                seg = segment_rooms(free, object_voxels, places.floor_heights, self.config.rooms)
                flights = find_stairs(free, object_voxels, places.floor_heights, self.config.stairs)
            with _timed(self.seconds, "graph"):
                graph = _graph(nodes, places, out)
                summary = add_hierarchy(graph, seg, places.floor_heights, self.config.floors, flights,
                                        self.config.stairs)
            meshing.result()
        meta = dict(mesh="mesh.ply", labels=["none"] + self.names, config=_plain_config(self.config),
                    frames=self.frames, skipped_frames=list(self.skipped),
                    floor_heights=[float(h) for h in places.floor_heights],
                    rooms={"rule": self.config.rooms.rule, "dropped": summary.dropped_rooms,
                           "thresholds": [f.threshold for f in seg.floors]})
        return Segmented(graph, out, nodes, meta)

    def free_map(self, free: VoxelGrid | None = None, camera_height: float | None = None) -> tuple[FloorGrid, ...]:
        """The free/occupied/unknown grid of every floor the frames so far show (what `segment` saves
        as ``free_space.npz``); `free` is the TSDF's `free_space` where the caller has it already.

        Floors are found as `segment` finds them, from the occupied surface below the cameras, or,
        with `camera_height` (metres above the floor: a robot knows its own mount), from the
        cameras' heights alone, which holds from the first frame on (a camera looking ahead does
        not see the floor under itself)."""
        if free is None and camera_height is not None:
            # Floors from the cameras alone: each floor's grid needs only its band's slab of voxels.
            lo, hi = self.config.places.band
            grids = []
            for k, h in enumerate(np.sort(estimate_floors(self.tsdf.camera_poses, camera_height))):
                slab = self.tsdf.free_space(z_range=(h + lo, h + hi))
                grids.append(replace(floor_grids(slab, [h], self.config.places)[0], index=k))
            return tuple(grids)
        free = self.tsdf.free_space() if free is None else free
        heights = estimate_floors(free.camera_poses, camera_height, free_space=free)
        return floor_grids(free, heights, self.config.places)

    def snapshot(self, free: VoxelGrid | None = None, camera_height: float | None = None) -> SceneGraph:
        """The graph of the frames so far as `segment` would make it (layers 1 to 5, no annotation),
        the pipeline left as it is: nothing is written, and the objects are merged and pruned on
        copies, so later frames and the final graph are the same with or without snapshots. Floors
        as `free_map` finds them."""
        nodes = snapshot_nodes(self.objects)
        free = self.tsdf.free_space() if free is None else free
        heights = estimate_floors(free.camera_poses, camera_height, free_space=free)
        places = build_places(free, heights, self.config.places)
        seg = segment_rooms(free, self._object_voxels(), places.floor_heights, self.config.rooms)
        graph = _graph(nodes, places, None)
        add_hierarchy(graph, seg, places.floor_heights, self.config.floors)
        return graph

    def annotate(self, segmented: Segmented, llm: LLM | None = None,
                 crops: Callable[[ObjectNode], list[bytes]] | None = None, *,
                 progress: Callable[[str, int], Callable[[int], None]] | None = None, **meta) -> SceneGraph:
        """Phase two: what `llm` says of the segmented graph, in place; writes graph.json and timing.json.

        `llm` describes objects (where `crops` gives their best views), labels rooms and describes
        floors; without an LLM, objects keep empty descriptions and rooms ``label`` None. `meta`
        goes into graph.json's graph attributes.
        """
        graph, out = segmented.graph, segmented.out
        if llm is not None and crops is not None and segmented.nodes:
            with _timed(self.seconds, "attributes"):
                attrs = annotate_objects(llm, segmented.nodes, crops)
            for n in segmented.nodes:
                if n.id in attrs:
                    graph.g.nodes[n.id].update(_attribute_fields(n, attrs[n.id]))
        if llm is not None:
            rooms = graph.nodes(Layer.ROOMS)
            a = self.config.annotation
            calls = len(rooms) * len(a.variants) * ((a.polling.rounds if a.method == "polling" or a.compare else 0)
                                                    + (1 if a.method == "direct" or a.compare else 0))
            tick = progress("rooms", calls) if progress else None
            with _timed(self.seconds, "room_labels"):
                annotate_hierarchy(graph, llm, a, progress=tick)
        graph.g.graph.update(**segmented.meta, **meta)
        graph.write(out / "graph.json")
        # Timings beside the graph, not in it: the same frames give the same graph.json bytes.
        _write_json(out / "timing.json", {"frames": self.frames,
                                          "seconds": {k: round(v, 4) for k, v in sorted(self.seconds.items())}})
        return graph

    def finish(self, out_dir: str | os.PathLike, llm: LLM | None = None,
               crops: Callable[[ObjectNode], list[bytes]] | None = None, *,
               progress: Callable[[str, int], Callable[[int], None]] | None = None, **meta) -> SceneGraph:
        """Both phases with one LLM (`segment`, then `annotate`): the graph written to `out_dir`."""
        return self.annotate(self.segment(out_dir), llm, crops, progress=progress, **meta)

    def _write_mesh(self, path: Path) -> None:
        t0 = time.perf_counter()
        write_ply(self.tsdf.mesh(), path)
        self.seconds["mesh"] += time.perf_counter() - t0

    def _object_voxels(self) -> np.ndarray:
        """(k, 3) lattice indices of the voxels whose label is an object class (not structure)."""
        index, label, _, weight = self.tsdf.voxel_labels()
        structure = np.array([0] + [self.index[n] for n in self.config.structure_labels if n in self.index])
        keep = (weight >= self.config.mesh.min_label_weight) & ~np.isin(label, structure)
        return index[keep]


@contextmanager
def _timed(seconds: dict[str, float], stage: str):
    """Adds the wall time of the ``with`` block to ``seconds[stage]``."""
    t0 = time.perf_counter()
    try:
        yield
    finally:
        seconds[stage] += time.perf_counter() - t0


@dataclass
class SegmentedBuild:
    """A dataset's build between its two phases (`segment_dataset`, then `annotate_dataset`).

    Attributes
    ----------
    pipeline : Pipeline
        Fed with every frame used.
    segmented : Segmented
        Its graph, segmented and not yet annotated.
    reader : DatasetReader
        The dataset (the LLM's object crops come from it).
    frames : int
        Frames used.
    meta : dict
        graph.json's ``dataset`` (relative to graph.json's folder) and ``poses``.
    """

    pipeline: Pipeline
    segmented: Segmented
    reader: DatasetReader
    frames: int
    meta: dict

    @property
    def graph(self) -> SceneGraph:
        return self.segmented.graph


def segment_dataset(dataset: str | os.PathLike | DatasetStream, out_dir: str | os.PathLike, config: BuildConfig, *,
                    progress: Callable[[str, int], Callable[[int], None]] | None = None,
                    class_names=None, threads: int = THREADS) -> SegmentedBuild:
    """Phase one of `build`: every frame through the pipeline and layers 1 to 5 segmented, into
    `out_dir` (mesh.ply, objects/, trajectory.txt: the TUM poses the layers were built on).

    `dataset` is a dataset folder, or a `sensors.stream.DatasetStream` of one being rendered: its
    frames are fused as they come (the same bytes as from the finished folder), which needs poses
    known before the frames, so a stream cannot be built with corrected poses (`ConfigError`).
    Where `config.poses` corrects the poses, a pose pass over every frame comes first (a loop
    closure moves earlier poses, so no frame can be fused before all are seen). `threads`: the
    `Pipeline`'s."""
    config.check()  # said before the dataset is read
    reader = dataset if isinstance(dataset, DatasetStream) else DatasetReader(dataset)
    pipe = Pipeline(reader.intrinsics, make_segmenter(config.segmenter, reader, class_names=class_names), config,
                    threads=threads)
    frames = list(range(0, len(reader), config.frame_stride))
    poses, pose_info = _poses(reader, frames, config, pipe.seconds, Path(out_dir) / "trajectory.txt")
    tick = progress("build", len(frames)) if progress else None
    streamed = isinstance(reader, DatasetStream)
    for i, T in zip(frames, poses):
        t0, waited = time.perf_counter(), reader.waited if streamed else 0.0
        frame = reader.frame(i, noisy=config.noisy)
        frame.T_world_camera = T.copy()
        # Time spent waiting for a stream's renderer is no reading.
        wait = reader.waited - waited if streamed else 0.0
        pipe.seconds["read"] += time.perf_counter() - t0 - wait
        if wait:
            pipe.seconds["wait"] += wait
        pipe.add(frame)
        if tick:
            tick(1)
    if not pipe.frames:
        mesh = config.mesh
        raise DatasetError(f"{reader.root}: none of its {len(frames)} frames has depth within [{mesh.depth_min:g}, "
                           f"{mesh.depth_max:g}] m (mesh.depth_min, mesh.depth_max), so there is nothing to build; "
                           f"check its depth images and the depth_scale of intrinsics.json")
    # The dataset is named relative to graph.json's folder: the bytes do not depend on where a run
    # lives, and a run folder moved whole still points at its dataset.
    meta = {"dataset": Path(os.path.relpath(reader.root, out_dir)).as_posix(), "poses": pose_info}
    return SegmentedBuild(pipe, pipe.segment(out_dir), reader, len(frames), meta)


def annotate_dataset(state: SegmentedBuild, llm: LLM | None = None, *,
                     progress: Callable[[str, int], Callable[[int], None]] | None = None) -> BuildResult:
    """Phase two of `build`: `llm`'s object attributes, room labels and floor descriptions (none
    without an LLM), and graph.json written."""
    crops = _crops(state.reader, state.pipeline.config.noisy, state.segmented.nodes, state.pipeline.threads)
    graph = state.pipeline.annotate(state.segmented, llm, crops,
                                    progress=progress, **state.meta)
    return BuildResult(state.segmented.out / "graph.json", state.frames, len(graph.nodes(Layer.OBJECTS)),
                       len(graph.nodes(Layer.PLACES)), len(graph.nodes(Layer.ROOMS)), len(graph.nodes(Layer.FLOORS)),
                       dict(state.pipeline.seconds), tuple(state.pipeline.skipped))


def build(dataset_root: str | os.PathLike, out_dir: str | os.PathLike, config: BuildConfig, llm: LLM | None = None,
          *, progress: Callable[[str, int], Callable[[int], None]] | None = None, class_names=None,
          threads: int = THREADS) -> BuildResult:
    """Build the scene graph of `dataset_root` into `out_dir` with one LLM (or none): both phases,
    `segment_dataset` then `annotate_dataset` (graph.json, mesh.ply, objects/, timing.json,
    trajectory.txt); `threads`: the `Pipeline`'s."""
    state = segment_dataset(dataset_root, out_dir, config, progress=progress, class_names=class_names, threads=threads)
    return annotate_dataset(state, llm, progress=progress)


def _poses(reader: DatasetReader, frames: list[int], config: BuildConfig, seconds: dict[str, float],
           path: Path) -> tuple[np.ndarray, dict]:
    """((N, 4, 4) `T_world_camera` the layers are built on, graph.json ``poses``): the given poses,
    or the pose pass's (its stage times added to `seconds` as poses_odometry, poses_loop_closure,
    poses_optimisation); written to `path` (TUM) first."""
    path.parent.mkdir(parents=True, exist_ok=True)
    stamps = reader.timestamps[frames]
    odometry = config.noisy and reader.has("poses_noisy.txt")
    given = reader.noisy_poses() if odometry else reader.poses
    # "auto" corrects odometry, not exact poses: a build on noisy depth with the true poses keeps them.
    if not config.poses.corrects(odometry):
        atomic_write(path, tum_bytes(stamps, given[frames]))
        return given[frames], {"mode": config.poses.mode, "used": "given"}
    if isinstance(reader, DatasetStream):
        raise ConfigError(f"poses {config.poses.mode!r} correct the odometry from every frame first: build the "
                          f"finished dataset {reader.root}, not its stream, or give poses 'given'")
    est = correct_poses(reader, frames, config.poses, noisy=config.noisy)
    for stage, s in est.seconds.items():
        seconds[f"poses_{stage}"] += s
    atomic_write(path, tum_bytes(stamps, est.poses))
    # Built on the poses as written: the optimiser's last-bit noise (Open3D's threads sum in any order)
    # is far below the file's micrometres, so the same frames give the same mesh bytes.
    return read_tum(path, path.name)[1], {"mode": config.poses.mode, "used": "corrected", **est.stats}


def _graph(nodes: list[ObjectNode], places, out: Path | None) -> SceneGraph:
    """The graph of layers 1 and 2 (and the objects' relations); each object's point cloud is written
    into `out` (None: a snapshot, nothing is written)."""
    g = SceneGraph()
    for i, (p, c, f) in enumerate(zip(places.positions, places.clearance, places.floor)):
        g.add_node(SceneGraph.node_id(Layer.PLACES, i), Layer.PLACES, "place", p, clearance=float(c), floor=int(f))
    for (a, b), c in zip(places.edges, places.edge_clearance):
        g.add_edge(SceneGraph.node_id(Layer.PLACES, int(a)), SceneGraph.node_id(Layer.PLACES, int(b)), "adjacent",
                   clearance=float(c))
    for n in nodes:
        rel = f"objects/{n.id}.ply"
        if out is not None:
            trimesh.PointCloud(n.points, colors=n.colors).export(out / rel)
        center = (n.aabb[0] + n.aabb[1]) / 2
        g.add_node(n.id, Layer.OBJECTS, "object", center, label=n.label,
                   class_distribution=dict(sorted(n.class_distribution.items())),
                   bbox={"aabb": np.asarray(n.aabb).tolist(), "center": np.asarray(n.obb.center).tolist(),
                         "extents": np.asarray(n.obb.extents).tolist(), "yaw": float(n.obb.yaw)},
                   centroid=np.asarray(n.centroid).tolist(), pointcloud=rel, frames=list(n.frames),
                   observations=n.observations, descriptor=np.asarray(n.descriptor).tolist(),
                   best_views=[{"frame": v.frame, "box": list(v.box), "score": v.score} for v in n.best_views],
                   **_attribute_fields(n, None))
    for r in relations(nodes):
        g.add_edge(r.a, r.b, r.kind)
    return g


def _attribute_fields(n: ObjectNode, a: NodeAttributes | None) -> dict:
    """An object node's description, attributes, operable and errors: the LLM's `a`, or none yet."""
    if a is None:
        return {"description": "", "attributes": {}, "operable": is_operable(n.label, np.asarray(n.obb.extents)),
                "errors": []}
    return {"description": a.description,
            "attributes": {"state": a.state, "predicates": list(a.predicates), "affordances": list(a.affordances),
                           "attributes": list(a.attributes)},
            "operable": a.operable, "errors": list(a.errors)}


def _crops(reader: DatasetReader, noisy: bool, nodes: list[ObjectNode], threads: int
           ) -> Callable[[ObjectNode], list[bytes]]:
    """`crops(node)`: PNG crops of `node`'s best views, all cut on the first call.

    A frame holds the best views of several objects (378 views lie in 147 frames of the 2-floor
    demo), so each frame is decoded once, on `threads` threads (PNG decoding and encoding leave the
    GIL); the bytes are those of one crop at a time.
    """
    views: dict[int, list[tuple[str, int, tuple[int, int, int, int]]]] = defaultdict(list)
    for n in nodes:
        for k, v in enumerate(n.best_views):
            views[v.frame].append((n.id, k, tuple(v.box)))
    done: dict[str, dict[int, bytes]] = {}

    def cut(frame: int) -> list[tuple[str, int, bytes]]:
        # The LLM sees the colour the pipeline saw: noisy where the build reads noisy frames.
        rgb = reader.rgb(frame, noisy=noisy)
        return [(node_id, k, png_bytes(rgb[y0:y1, x0:x1])) for node_id, k, (x0, y0, x1, y1) in views[frame]]

    def crops(node: ObjectNode) -> list[bytes]:
        if not done:
            with ThreadPoolExecutor(threads, thread_name_prefix="crops") as pool:
                for items in pool.map(cut, sorted(views)):
                    for node_id, k, data in items:
                        done.setdefault(node_id, {})[k] = data
        return [done[node.id][k] for k in range(len(node.best_views))]

    return crops


def _write_json(path: Path, doc: dict) -> None:
    atomic_write(path, (json.dumps(doc, indent=1) + "\n").encode())


def _plain_config(config: BuildConfig) -> dict:
    return json.loads(json.dumps(asdict(config), default=str))
