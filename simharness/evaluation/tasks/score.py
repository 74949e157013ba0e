"""One executed episode against the exact ground truth: success, SPL, SoftSPL and why it failed.

Success is a STOP on the floor of a true target within `success_distance` of its footprint
(inside the polygon for a room), with that target in view at the stop pose (`targets.Visibility`:
at least `min_pixels` of it in the instance image cast there); the flags at 0.5, 1.0 and 1.5 m and
the one without the visibility check are reported beside it. SPL is success times
``geodesic / max(path length, geodesic)`` with the episode's exact geodesic; SoftSPL replaces
success by the progress made, ``max(0, 1 - d_end / geodesic)``, where ``d_end`` is the geodesic
from the stop (or the last pose) into the episode's success zone (for an object, its view cells'
centres: `episodes.view_zones`).

A failed episode gets the first class of `FAILURES` that holds: the search gave no answer
(``search_failed``); the node driven to stands for a true object or room that is no target
(``wrong_answer``) or for nothing true (``hallucinated_node``); it is a target, but the graph has
it more than `LOCALISATION_M` from where it is (``localisation``); the agent found no way there on
its map (``no_path``) or was blocked over and over (``stuck``); it never stopped (``budget``); it
stopped outside the success distance or on another floor (``stopped_outside``); or within it with
no target in view (``not_visible``). The first four need the agent's report (`AgentReport`); an
agent that says nothing is classed by what it did.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from shapely.geometry import Point, Polygon

from scenes.model import Scene
from sg_pipeline.graph import SceneGraph
from simharness.agents.protocol import AgentReport
from simharness.evaluation.queries.score import Resolver
from simharness.evaluation.tasks.episodes import Episode, view_zones
from simharness.evaluation.tasks.targets import Visibility, floor_of, footprint, room_zone
from simharness.sim.geodesic import Geodesic

#: Failure classes, in the order they are tested.
FAILURES = ("search_failed", "wrong_answer", "hallucinated_node", "localisation", "no_path", "stuck", "budget",
            "stopped_outside", "not_visible")
#: Success distances reported beside the episode's own (m).
THRESHOLDS = (0.5, 1.0, 1.5)
#: A target node further than this from the true target (m) is a localisation error.
LOCALISATION_M = 1.0


@dataclass
class Outcome:
    """What happened in one episode, as the study recorded it.

    Attributes
    ----------
    stopped : bool
        The agent called STOP (else the step budget ran out).
    steps, collisions : int
        Actions taken, and forward steps refused by a collision.
    path_length : float
        Metres driven (a floor change adds nothing).
    final : (int, float, float, float)
        The true (floor, x, y, yaw) at the end.
    report : AgentReport
    calls, prompt_tokens, completion_tokens : int
        LLM use of the episode, counted at the port.
    trajectory : list of (int, float, float)
        The true (floor, x, y) after every step, the start first.
    """

    stopped: bool
    steps: int
    collisions: int
    path_length: float
    final: tuple[int, float, float, float]
    report: AgentReport
    calls: int = 0
    prompt_tokens: int = 0
    completion_tokens: int = 0
    trajectory: list[tuple[int, float, float]] = field(default_factory=list)


class TaskTruth:
    """What scoring needs of a scene: targets' footprints and floors, rooms, visibility, geodesics."""

    def __init__(self, scene: Scene, visibility: Visibility, geodesic: Geodesic, success_distance: float) -> None:
        self.scene, self.visibility, self.geodesic = scene, visibility, geodesic
        self.success_distance = success_distance
        self.floor_of = floor_of(scene)
        self.objects = {o.id: o for o in scene.objects}
        self.footprints = {o.id: footprint(o) for o in scene.objects}
        self.polygons = {r.id: Polygon(r.polygon) for r in scene.rooms}

    def distance(self, episode: Episode, floor: int, x: float, y: float) -> float | None:
        """Metres from (x, y) on `floor` to the nearest target footprint on that floor (0 inside a
        target room); None when no target lies on that floor."""
        p = Point(x, y)
        if episode.rooms:
            d = [self.polygons[r].distance(p) for r in episode.rooms if self.floor_of[r] == floor]
        else:
            d = [self.footprints[o].distance(p) for o in episode.objects
                 if self.floor_of[self.objects[o].room] == floor]
        return min(d) if d else None

    def views(self, episode: Episode, final, within: float) -> list[tuple[float, int]]:
        """(distance, pixels in view) of every target object within `within` metres of the stop."""
        k, x, y, yaw = final
        out = []
        for o in episode.objects:
            if self.floor_of[self.objects[o].room] == k:
                d = self.footprints[o].distance(Point(x, y))
                if d <= within + 1e-12:
                    out.append((d, self.visibility.pixels(k, x, y, yaw, self.objects[o])))
        return out

    def remaining(self, episode: Episode, final) -> float:
        """The geodesic from the final pose into the episode's success zone (its own if unreachable)."""
        zones = [room_zone(self.scene, self.scene.room(r)) for r in episode.rooms] or \
            view_zones(episode.view_cells)
        path = self.geodesic.path(final[0], np.array(final[1:3]), zones)
        return episode.geodesic if path is None else path.length


def score_episode(episode: Episode, outcome: Outcome, truth: TaskTruth, graph: SceneGraph, resolver: Resolver) -> dict:
    """The row of episodes.jsonl for one executed episode (see the module docstring)."""
    k, x, y, yaw = outcome.final
    main = truth.success_distance
    dist = truth.distance(episode, k, x, y) if outcome.stopped else None
    if episode.rooms:  # inside the room, whatever the threshold; a room needs no view
        views = [(0.0, truth.visibility.min_pixels)] if dist is not None and dist <= 1e-9 else []
    else:
        views = truth.views(episode, outcome.final, max(*THRESHOLDS, main)) if dist is not None else []

    def success(t: float, visible: bool = True) -> bool:
        return any(d <= t + 1e-12 and (not visible or p >= truth.visibility.min_pixels) for d, p in views)

    ok = success(main)
    geo, path = episode.geodesic, outcome.path_length
    efficiency = geo / max(path, geo) if geo > 0 else 1.0
    progress = 1.0 if ok else max(0.0, 1.0 - truth.remaining(episode, outcome.final) / geo) if geo > 0 else 0.0
    r = outcome.report
    return {
        "episode": episode.id, "scene": episode.scene, "query": episode.query, "type": episode.type,
        "text": episode.text, "start": list(episode.start), "final": [int(k), float(x), float(y), float(yaw)],
        "objects": list(episode.objects), "rooms": list(episode.rooms), "stopped": outcome.stopped,
        "success": ok, "success_at": {f"{t:g}": success(t) for t in THRESHOLDS},
        "success_without_visibility": success(main, visible=False),
        "distance": None if dist is None else round(float(dist), 6),
        "visible_pixels": None if episode.rooms else max((p for _, p in views), default=0),
        "path_length": round(path, 6), "geodesic": round(geo, 6), "spl": round(float(ok) * efficiency, 9),
        "soft_spl": round(progress * efficiency, 9), "steps": outcome.steps, "collisions": outcome.collisions,
        "failure": None if ok else failure_class(episode, outcome, truth, graph, resolver, dist),
        "answer": None if r.answer is None else list(r.answer), "target": r.target,
        "search_failure": r.search_failure, "calls": outcome.calls, "prompt_tokens": outcome.prompt_tokens,
        "completion_tokens": outcome.completion_tokens,
    }


def failure_class(episode: Episode, outcome: Outcome, truth: TaskTruth, graph: SceneGraph, resolver: Resolver,
                  dist: float | None) -> str:
    """The first class of `FAILURES` that holds for a failed episode."""
    r = outcome.report
    if r.search_failure is not None or (r.answer is not None and not r.answer):
        return "search_failed"
    if r.target is not None:
        truth_of = _resolved(r.target, episode, resolver)
        if truth_of is None:
            return "hallucinated_node"
        if truth_of not in (episode.rooms or episode.objects):
            return "wrong_answer"
        if _off(graph, r.target, truth_of, episode, truth):
            return "localisation"
    if r.gave_up in ("no_path", "stuck"):
        return r.gave_up
    if not outcome.stopped:
        return "budget"
    if dist is None or dist > truth.success_distance + 1e-12:
        return "stopped_outside"
    return "not_visible"


def _resolved(node: str, episode: Episode, resolver: Resolver) -> str | None:
    """The true object or room a graph node stands for (None: nothing true)."""
    if node in resolver.objects:
        return resolver.objects[node]
    if node in resolver.rooms:
        return resolver.rooms[node]
    return None


def _off(graph: SceneGraph, node: str, true_id: str, episode: Episode, truth: TaskTruth) -> bool:
    """Whether the graph puts `node` more than `LOCALISATION_M` from the true target it stands for,
    or on another floor."""
    d = graph.g.nodes[node]
    pos = np.asarray(d.get("position") or [math.nan] * 3, float)
    box = (d.get("bbox") or {}).get("aabb")
    if box is not None:
        pos = np.asarray(box, float).mean(axis=0)
    if true_id in truth.polygons:
        region, floor = truth.polygons[true_id], truth.floor_of[true_id]
        z_floor = next(f.elevation for f in truth.scene.floors if f.index == floor)
        height = next(f.height for f in truth.scene.floors if f.index == floor)
        return not (z_floor - 0.5 <= pos[2] <= z_floor + height) or region.distance(Point(*pos[:2])) > LOCALISATION_M
    o = truth.objects[true_id]
    lo, hi = np.asarray(o.aabb, float)
    gap_z = max(lo[2] - pos[2], pos[2] - hi[2], 0.0)
    return bool(truth.footprints[true_id].distance(Point(*pos[:2])) > LOCALISATION_M or gap_z > LOCALISATION_M)


def summarise(rows: list[dict]) -> dict:
    """Success, SPL, SoftSPL, steps, collisions, LLM use and failure classes over `rows`."""
    n = len(rows)

    def mean(key):
        return round(sum(float(r[key]) for r in rows) / n, 6) if n else None

    return {
        "episodes": n, "success": mean("success"),
        "success_at": {f"{t:g}": round(sum(r["success_at"][f"{t:g}"] for r in rows) / n, 6) if n else None
                       for t in THRESHOLDS},
        "success_without_visibility": mean("success_without_visibility"), "spl": mean("spl"),
        "soft_spl": mean("soft_spl"), "steps": mean("steps"), "collisions": mean("collisions"),
        "path_length": mean("path_length"), "geodesic": mean("geodesic"), "calls": mean("calls"),
        "tokens": round(sum(r["prompt_tokens"] + r["completion_tokens"] for r in rows) / n, 3) if n else None,
        "failures": {c: sum(r["failure"] == c for r in rows) for c in FAILURES},
    }
