"""Episodes: the query study's queries as tasks for the robot, each with a start and what counts.

One episode per executable query of `simharness.evaluation.queries.generate` (object, attribute,
affordance, relation, hierarchical, task, room, plan; count and none have no place to go), plus
``proximity`` queries ("Find the cup nearest the sink."), made only where the nearest instance of
the class is clearly nearer to the anchor than the second (`PROXIMITY_RATIO`, `PROXIMITY_GAP`). Each
episode starts at a free pose in a room that holds no answer (a route starts in its start room),
drawn from ``default_rng([seed, 22, i])`` for the set's i-th query; it names the target objects
(object types, task, proximity) or rooms (room; plan: its goal room), and the geodesic from the
start into the success zone (`simharness.sim.geodesic`). For a room the zone is its polygon. For
an object it is where a STOP succeeds: within the success distance of a target's footprint, in its
walled space (`targets.object_zone`), with the target in view; the view is tested on a lattice of
0.1 m (`VIEW_PITCH` cells) from the cells nearest the start on, the robot facing the target as
nearly as its 30-degree turns allow, and the zone is the centres of the cells that see it (so the
geodesic ends where a STOP is known to succeed, and is at most about 7 cm, half a cell's
diagonal, longer than one into the true region from which the target is in view). An episode that cannot be done is
left out and counted by reason (`INFEASIBLE`): no room without an answer to start in, every start
drawn lies in the success zone, no path reaches the zone, or no reachable pose in it has a target
in view (`targets.Visibility`; the camera's lowest ray meets the floor about a metre ahead, so a
small object on the floor may be out of view from everywhere within reach).

The set is written as JSON (`EpisodeSet.write`, schema `SCHEMA`); `GENERATOR_VERSION` is bumped
whenever the same scene, seed and config would give other episodes.
"""

from __future__ import annotations

import json
import math
import os
from collections import Counter
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import shapely
from scipy import ndimage
from scipy.sparse import csgraph
from shapely.geometry import Polygon

from scenes.model import Scene
from sensors.camera import camera as camera_preset
from simharness.errors import UsageError, check_range
from simharness.evaluation.queries.generate import Query, generate_queries
from simharness.evaluation.tasks.targets import Visibility, floor_of, object_zone, room_zone
from simharness.sim.actions import TURN_ANGLE
from simharness.sim.geodesic import Geodesic, Zone
from simharness.sim.grid import grid_graph
from simharness.sim.raycast import InstanceRays
from simharness.sim.robot import RobotConfig, wrap_angle
from simharness.sim.stairs import CELL, START_SLACK
from simharness.sim.world import World

SCHEMA = "simharness.episodes/1"
GENERATOR_VERSION = 2
#: The query types an episode can have, in the order of a set.
EPISODE_TYPES = ("object", "attribute", "affordance", "relation", "hierarchical", "task", "room", "plan", "proximity")
#: Why an episode was left out.
INFEASIBLE = ("no_start_room", "start_in_zone", "unreachable", "not_visible")
#: A proximity query needs the second-nearest instance at least this many times, and this many
#: metres, farther from the anchor than the nearest.
PROXIMITY_RATIO, PROXIMITY_GAP = 1.5, 1.0
#: Starts drawn per episode before it counts as infeasible.
_START_TRIES = 8
#: View cells lie on a lattice of this many free cells' pitch (0.1 m).
VIEW_PITCH = 2
#: A path along the 8-connected grid is at most this many times the true one (1 / cos(22.5 deg)).
_GRID_EXCESS = 1.0824
#: Half the side of the square a view cell's centre stands for in a zone (m): a point, to the geodesic.
_POINT = 1e-6


@dataclass(frozen=True)
class EpisodeConfig:
    """How episodes are made and what counts as success.

    Attributes
    ----------
    seed : int
        Seed of the queries (`generate_queries`) and of the starts.
    per_type : int
        Queries of each type per scene, at most.
    success_distance : float
        Metres from a target's footprint within which a STOP succeeds (rooms: inside the polygon).
    min_pixels : int
        Pixels of the target the camera must see at the stop pose.
    camera : str
        Camera preset the robot sees through.
    size : (int, int)
        Image size (width, height) the visibility check casts, pixels.
    max_steps : int
        Actions an episode allows.
    drive_tolerance : float
        Metres within which the robot places its centre: it drives in 0.25 m steps and 30-degree
        turns, so it neither threads a gap that leaves it less than this beyond the collision test's
        margin, nor stops more exactly. Starts and view cells keep this clearance, view cells lie
        this far inside the success distance, and their ways from the start keep it (the geodesic
        scored is still the exact one).
    """

    seed: int = 0
    per_type: int = 8
    success_distance: float = 1.0
    min_pixels: int = 10
    camera: str = "femto-bolt"
    size: tuple[int, int] = (160, 120)
    max_steps: int = 500
    drive_tolerance: float = 0.03

    def __post_init__(self) -> None:
        object.__setattr__(self, "size", tuple(self.size))
        # Each bound keeps a study's time and memory finite; all are checked before any episode is made.
        for name, lo, hi in (("seed", 0, float("inf")), ("per_type", 1, 1000), ("max_steps", 1, 100_000)):
            check_range(f"episodes {name}", getattr(self, name), lo, hi, integer=True)
        check_range("episodes success_distance", self.success_distance, 0.0, 100.0, above=True, unit="m")
        camera_preset(self.camera, self.size)  # a camera preset and a size in [8, 8192] pixels
        check_range("episodes min_pixels", self.min_pixels, 1, self.size[0] * self.size[1], integer=True)
        if not 0 <= self.drive_tolerance < self.success_distance:
            raise UsageError(f"episode drive_tolerance = {self.drive_tolerance!r}: must be >= 0 metres and below "
                             f"the success distance ({self.success_distance})")


@dataclass(frozen=True)
class Episode:
    """One task for the robot.

    Attributes
    ----------
    id : str
        ``"<scene>/<query id>"``, unique in a study.
    scene : str
        The scene's key (``"seed3"``).
    query : str
        The query's id in the scene's query set (``"q7"``; ``"p2"`` for proximity).
    type : str
        One of `EPISODE_TYPES`.
    text, form : str
        The goal as the agent is told it, and the answer form its search asks for.
    objects : tuple of str
        Target object ids (scene.json); empty for room goals.
    rooms : tuple of str
        Target room ids (room, plan); empty for object goals.
    start : (int, float, float, float)
        (floor index, x, y, yaw): metres and radians, world.
    geodesic : float
        Metres of the shortest path from the start into the nearest success zone.
    viewpoint : (int, float, float, float) or None
        The pose in the zone nearest the start with a target in view (object goals).
    criteria : dict
        What the answer was selected by (the query's criteria).
    view_cells : tuple of (int, float, float)
        (floor, x, y) of the view cells near the start (object goals): `view_zones` makes the zone the
        geodesic goes to from them.
    """

    id: str
    scene: str
    query: str
    type: str
    text: str
    form: str
    objects: tuple[str, ...]
    rooms: tuple[str, ...]
    start: tuple[int, float, float, float]
    geodesic: float
    viewpoint: tuple[int, float, float, float] | None = None
    criteria: dict = field(default_factory=dict)
    view_cells: tuple[tuple[int, float, float], ...] = ()

    def to_dict(self) -> dict:
        d = asdict(self)
        d.update(objects=list(self.objects), rooms=list(self.rooms), start=list(self.start),
                 viewpoint=list(self.viewpoint) if self.viewpoint else None,
                 view_cells=[list(c) for c in self.view_cells])
        return d

    @classmethod
    def from_dict(cls, d: dict) -> Episode:
        vp = d.get("viewpoint")
        return cls(d["id"], d["scene"], d["query"], d["type"], d["text"], d["form"], tuple(d["objects"]),
                   tuple(d["rooms"]), (int(d["start"][0]), *map(float, d["start"][1:])), float(d["geodesic"]),
                   (int(vp[0]), *map(float, vp[1:])) if vp else None, dict(d.get("criteria") or {}),
                   tuple((int(c[0]), float(c[1]), float(c[2])) for c in d.get("view_cells") or ()))


@dataclass(frozen=True)
class EpisodeSet:
    """The episodes of one scene, and those left out.

    Attributes
    ----------
    scene : str
    config : EpisodeConfig
    episodes : tuple of Episode
    infeasible : dict
        Reason (`INFEASIBLE`) -> episodes left out for it.
    infeasible_by_type : dict
        Query type -> reason -> count.
    """

    scene: str
    config: EpisodeConfig
    episodes: tuple[Episode, ...]
    infeasible: dict[str, int]
    infeasible_by_type: dict[str, dict[str, int]]

    def to_dict(self) -> dict:
        return {"schema": SCHEMA, "generator": GENERATOR_VERSION, "scene": self.scene, "config": asdict(self.config),
                "episodes": [e.to_dict() for e in self.episodes], "infeasible": self.infeasible,
                "infeasible_by_type": self.infeasible_by_type}

    def write(self, path: str | os.PathLike) -> None:
        from scenes.io import atomic_write

        atomic_write(path, (json.dumps(self.to_dict(), indent=1) + "\n").encode())

    @classmethod
    def read(cls, path: str | os.PathLike) -> EpisodeSet:
        try:
            doc = json.loads(Path(path).read_text())
        except (OSError, ValueError) as e:
            raise UsageError(f"{path}: not an episode set ({e})") from None
        if doc.get("schema") != SCHEMA:
            raise UsageError(f"{path}: schema {doc.get('schema')!r} is not {SCHEMA!r}")
        c = dict(doc["config"])
        return cls(doc["scene"], EpisodeConfig(**{**c, "size": tuple(c["size"])}),
                   tuple(Episode.from_dict(e) for e in doc["episodes"]), dict(doc["infeasible"]),
                   {k: dict(v) for k, v in doc["infeasible_by_type"].items()})


def make_episodes(scene: Scene, doc: dict, world: World, config: EpisodeConfig = EpisodeConfig(), *,
                  key: str | None = None, robot: RobotConfig = RobotConfig(), geodesic: Geodesic | None = None,
                  rays: InstanceRays | None = None) -> EpisodeSet:
    """The episodes of `scene` (its scene.json document `doc`, its `world`; see the module docstring).
    `geodesic` and `rays` may be given to share them with the study."""
    key = key or f"seed{doc.get('seed')}"
    maker = _Maker(scene, world, config, robot, geodesic or Geodesic(world, robot), rays or InstanceRays(scene))
    queries = [q for q in generate_queries(doc, config.seed, per_type=config.per_type, scene=key).queries
               if q.type in EPISODE_TYPES]
    queries += proximity_queries(scene, config.seed, config.per_type)
    episodes, left = [], []
    for i, q in enumerate(queries):
        made = maker.episode(q, key, np.random.default_rng([config.seed, 22, i]))
        (left if isinstance(made, str) else episodes).append((q.type, made))
    by_type: dict[str, Counter] = {}
    for t, reason in left:
        by_type.setdefault(t, Counter())[reason] += 1
    counts = Counter(reason for _, reason in left)
    return EpisodeSet(key, config, tuple(e for _, e in episodes), {r: counts.get(r, 0) for r in INFEASIBLE},
                      {t: dict(sorted(c.items())) for t, c in sorted(by_type.items())})


def proximity_queries(scene: Scene, seed: int, per_type: int) -> list[Query]:
    """"Find the A nearest the B." for every anchor B whose class is the only one of its kind in the
    home and every class A of two or more instances whose nearest to B (centre to centre) is clearly
    nearer than the second; up to `per_type` of them, drawn from ``default_rng([seed, 23])``."""
    by_cat: dict[str, list] = {}
    for o in scene.objects:
        by_cat.setdefault(o.category, []).append(o)
    made = []
    for anchor in sorted((v[0] for v in by_cat.values() if len(v) == 1), key=lambda o: o.id):
        a = np.asarray(anchor.aabb, float).mean(axis=0)
        for cat in sorted(c for c, v in by_cat.items() if len(v) >= 2 and c != anchor.category):
            d = sorted((float(np.linalg.norm(np.asarray(o.aabb, float).mean(axis=0) - a)), o.id) for o in by_cat[cat])
            if d[1][0] >= max(PROXIMITY_RATIO * d[0][0], d[0][0] + PROXIMITY_GAP):
                made.append((cat, anchor, d[0][1], [i for _, i in d[1:]]))
    rng = np.random.default_rng([seed, 23])
    if len(made) > per_type:
        made = [made[i] for i in sorted(rng.choice(len(made), per_type, replace=False).tolist())]
    room = {o.id: o.room for o in scene.objects}
    return [Query(f"p{n}", "proximity", f"Find the {cat} nearest the {anchor.category}.", "nodes", (nearest,),
                  (room[nearest],), distractors=tuple(others),
                  criteria={"category": cat, "near": anchor.category, "anchor": anchor.id})
            for n, (cat, anchor, nearest, others) in enumerate(made)]


class _Maker:
    """The making of one scene's episodes: free cells, their connected parts, the geodesic, the camera."""

    def __init__(self, scene: Scene, world: World, config: EpisodeConfig, robot: RobotConfig, geodesic: Geodesic,
                 rays: InstanceRays):
        self.scene, self.world, self.config, self.robot, self.geo = scene, world, config, robot, geodesic
        self.floor_of = floor_of(scene)
        self.polygons = {r.id: Polygon(r.polygon) for r in scene.rooms}
        self.objects = {o.id: o for o in scene.objects}
        self.view = Visibility(scene, rays, camera_preset(config.camera, config.size), robot, config.min_pixels)
        self._grids: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        self._cells: dict[str, np.ndarray] = {}
        self._graphs: dict[int, object] = {}

    def grid(self, k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(free cells (ny, nx), their connected parts (ny, nx) int, origin (2,)) of floor `k`."""
        if k not in self._grids:
            slack = max(START_SLACK, self.config.drive_tolerance)
            occupied, origin = self.world.occupancy(k, CELL, self.robot.radius + self.world.margin + slack,
                                                    robot=self.robot)
            parts, _ = ndimage.label(~occupied)
            self._grids[k] = (~occupied, parts, origin)
        return self._grids[k]

    def cells_in(self, room: str) -> np.ndarray:
        """(n, 2) world xy of the free cell centres inside `room`."""
        if room not in self._cells:
            free, _, origin = self.grid(self.floor_of[room])
            i, j = np.nonzero(free)
            xy = np.stack([origin[0] + (j + 0.5) * CELL, origin[1] + (i + 0.5) * CELL], axis=1)
            self._cells[room] = xy[shapely.contains_xy(self.polygons[room], xy[:, 0], xy[:, 1])]
        return self._cells[room]

    def episode(self, q: Query, key: str, rng: np.random.Generator) -> Episode | str:
        """The episode of query `q`, or the reason it is infeasible (`INFEASIBLE`)."""
        room_goal = q.type in ("room", "plan")
        objects = () if room_goal else tuple(q.objects)
        rooms = ((q.goal,) if q.type == "plan" else tuple(q.rooms)) if room_goal else ()
        zones = [room_zone(self.scene, self.scene.room(r)) for r in rooms] or \
            [object_zone(self.scene, self.objects[o], self.config.success_distance) for o in objects]
        starts = [q.start] if q.type == "plan" else \
            [r.id for r in self.scene.rooms if r.id not in set(q.rooms) | set(rooms)]
        starts = [r for r in starts if len(self.cells_in(r))]
        if not starts:
            return "no_start_room"
        reason = "start_in_zone"
        for _ in range(_START_TRIES):
            room = starts[int(rng.integers(len(starts)))]
            cells = self.cells_in(room)
            x, y = cells[int(rng.integers(len(cells)))]
            yaw = float(wrap_angle(rng.uniform(-math.pi, math.pi)))
            k = self.floor_of[room]
            start = (k, float(x), float(y), yaw)
            viewpoint, view_cells = None, ()
            if not room_goal:
                view = self.in_view(start, [self.objects[o] for o in objects])
                if isinstance(view, str):
                    return view
                viewpoint, view_cells = view
                zones = view_zones(view_cells)
            path = self.geo.path(k, np.array([x, y]), zones)
            if path is None:
                reason = "unreachable"
                continue
            if path.length <= 0.0:
                continue
            return Episode(f"{key}/{q.id}", key, q.id, q.type, q.text, q.form, objects, rooms, start,
                           float(path.length), viewpoint, dict(q.criteria), view_cells)
        return reason

    def in_view(self, start, targets) -> tuple[tuple[int, float, float, float], tuple] | str:
        """(a view pose, the view cells): the cells of a `VIEW_PITCH` lattice within a target's
        success zone, reachable, from which it is in view (the robot facing it as nearly as its turns
        from the start heading allow), nearest the start by the grid's path length (all within
        `_GRID_EXCESS` of the nearest: the grid's paths may be that much longer than the true ones);
        ``"unreachable"`` when no cell of a zone can be reached, ``"not_visible"`` when none sees a target."""
        headings = start[3] + TURN_ANGLE * np.arange(12)
        cand = []
        for k in sorted({self.floor_of[o.room] for o in targets}):
            lead = self.geo.arrival(start[0], np.array(start[1:3]), k)
            if lead is None:
                continue
            dist, origin = self.distances(k, lead[1])
            free, _, _ = self.grid(k)
            i, j = np.nonzero(free & np.isfinite(dist))
            lattice = (i % VIEW_PITCH == 0) & (j % VIEW_PITCH == 0)
            i, j = i[lattice], j[lattice]
            xy = np.stack([origin[0] + (j + 0.5) * CELL, origin[1] + (i + 0.5) * CELL], axis=1)
            for o in (o for o in targets if self.floor_of[o.room] == k):
                reach = self.config.success_distance - self.config.drive_tolerance
                inside = shapely.contains_xy(object_zone(self.scene, o, reach).region, *xy.T)
                cand += [(lead[0] + float(dist[a, b]), k, o.id, float(p[0]), float(p[1]))
                         for a, b, p in zip(i[inside], j[inside], xy[inside])]
        cand.sort()
        seen: dict[tuple[int, float, float], None] = {}
        first = viewpoint = None
        for cost, k, oid, x, y in cand:
            if first is not None and cost > first * _GRID_EXCESS + 2 * CELL:
                break
            if (k, x, y) in seen:
                continue
            c = np.asarray(self.objects[oid].aabb, float).mean(axis=0)
            bearing = math.atan2(c[1] - y, c[0] - x)
            yaw = float(wrap_angle(headings[np.argmin(np.abs(wrap_angle(headings - bearing)))]))
            if self.view.visible(k, x, y, yaw, self.objects[oid]):
                if first is None:
                    first, viewpoint = cost, (k, x, y, yaw)
                seen[(k, x, y)] = None
        if first is None:
            return "not_visible" if cand else "unreachable"
        return viewpoint, tuple(seen)

    def distances(self, k: int, at: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(metres along the free grid of floor `k` from the point `at` to every cell (ny, nx), inf where
        unreachable; the grid's origin)."""
        free, _, origin = self.grid(k)
        if k not in self._graphs:
            self._graphs[k] = grid_graph(free, CELL)
        i, j = (np.floor((np.asarray(at) - origin) / CELL).astype(int))[::-1]
        if not free[i, j]:
            # A landing keeps only the collision test's slack: on from the nearest cell that keeps more.
            near = ndimage.distance_transform_edt(~free, return_distances=False, return_indices=True)
            i, j = int(near[0][i, j]), int(near[1][i, j])
            if math.hypot(i - (np.asarray(at)[1] - origin[1]) / CELL + 0.5,
                          j - (np.asarray(at)[0] - origin[0]) / CELL + 0.5) * CELL > 2 * CELL:
                return np.full(free.shape, np.inf), origin
        d = csgraph.dijkstra(self._graphs[k], directed=False, indices=int(i * free.shape[1] + j))
        return d.reshape(free.shape), origin


def view_zones(cells: tuple) -> list[Zone]:
    """The success zone an object episode's geodesic goes to: its view cells' centres (each a square
    of `_POINT` metres), from every one of which a target is in view."""
    out = []
    for k in sorted({c[0] for c in cells}):
        out.append(Zone(k, shapely.union_all([shapely.box(x - _POINT, y - _POINT, x + _POINT, y + _POINT)
                                              for f, x, y in cells if f == k])))
    return out
