"""Known answers of the task study's scoring: SPL of the shortest path, of a detour, the success
distance's edge, no STOP, a target behind a wall; and the episodes themselves (format, starts,
zones, proximity, the nearest of several targets)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import shapely
from shapely.geometry import Point, Polygon

from scenes import ApartmentSpec
from scenes.io import dumps
from sensors.camera import camera
from simharness.agents.protocol import AgentReport
from simharness.evaluation.gt_graph import gt_graph
from simharness.evaluation.queries.score import Resolver
from simharness.evaluation.tasks.episodes import (EPISODE_TYPES, PROXIMITY_GAP, PROXIMITY_RATIO, EpisodeSet,
                                                  make_episodes, view_zones)
from simharness.evaluation.tasks.score import FAILURES, Outcome, TaskTruth, score_episode
from simharness.evaluation.tasks.targets import Visibility, footprint
from simharness.sim.geodesic import Geodesic
from simharness.sim.raycast import InstanceRays
from simharness.sim.robot import RobotConfig
from simharness.sim.world import World

SPEC = ApartmentSpec(seed=1, floors=1, rooms=3)  # the session's flat (tests/conftest.py)


@pytest.fixture(scope="module")
def flat(generated):
    scene = generated.one(SPEC)
    doc = json.loads(dumps(scene))
    world = World(scene)
    rays, geo = InstanceRays(scene), Geodesic(world)
    episodes = make_episodes(scene, doc, world, rays=rays, geodesic=geo)
    truth = TaskTruth(scene, Visibility(scene, rays, camera("femto-bolt", (160, 120)), RobotConfig(), 10), geo, 1.0)
    yield scene, doc, world, geo, episodes, truth
    world.close()


def facing(episode, scene, xy) -> float:
    """The start heading's turn nearest to facing the nearest target from `xy`."""
    o = min((o for o in scene.objects if o.id in episode.objects), key=lambda o: footprint(o).distance(Point(*xy)))
    c = np.asarray(o.aabb).mean(axis=0)
    headings = episode.start[3] + np.radians(30) * np.arange(12)
    bearing = math.atan2(c[1] - xy[1], c[0] - xy[0])
    return float(headings[np.argmin(np.abs((headings - bearing + np.pi) % (2 * np.pi) - np.pi))])


def score(flat, episode, final, length, stopped=True, report=AgentReport()):
    scene, doc, *_, truth = flat
    return score_episode(episode, Outcome(stopped, 10, 0, length, final, report), truth, gt_graph(doc),
                         Resolver.identity(doc))


def test_the_shortest_path_then_stop_has_spl_one_and_a_detour_has_l_over_p(flat):
    scene, doc, world, geo, episodes, truth = flat
    objects = [e for e in episodes.episodes if e.objects]
    assert len(objects) >= 30
    for e in objects:
        path = geo.path(e.start[0], np.array(e.start[1:3]), view_zones(e.view_cells))
        length = float(sum(np.hypot(*np.diff(line, axis=0).T).sum() for _, line in path.legs))
        assert length == pytest.approx(e.geodesic, abs=1e-9)
        k, end = path.end
        row = score(flat, e, (k, *end, facing(e, scene, end)), length)
        assert row["success"] and abs(row["spl"] - 1.0) < 1e-9 and row["failure"] is None, e.id
        detour = score(flat, e, (k, *end, facing(e, scene, end)), length + 2.0)
        assert detour["spl"] == pytest.approx(e.geodesic / (e.geodesic + 2.0), abs=1e-9)
    rooms = [e for e in episodes.episodes if e.rooms]
    e = rooms[0]
    path = geo.path(e.start[0], np.array(e.start[1:3]), [shapely_room(scene, e.rooms[0])])
    k, end = path.end
    assert score(flat, e, (k, *end, 0.0), path.length)["spl"] == pytest.approx(1.0, abs=1e-9)


def shapely_room(scene, room):
    from simharness.evaluation.tasks.targets import room_zone

    return room_zone(scene, scene.room(room))


def test_stopping_at_0999_m_succeeds_at_1001_m_fails_and_no_stop_fails(flat):
    scene, *_ = flat
    e, edge, out = _edge_case(flat)
    p1, p2 = edge + 0.999 * out, edge + 1.001 * out
    near = score(flat, e, (0, *p1, facing(e, scene, p1)), 5.0)
    far = score(flat, e, (0, *p2, facing(e, scene, p2)), 5.0)
    assert near["distance"] == pytest.approx(0.999, abs=1e-6) and far["distance"] == pytest.approx(1.001, abs=1e-6)
    assert near["success"] and near["success_without_visibility"] and near["visible_pixels"] >= 10
    assert not far["success"] and not far["success_without_visibility"] and far["failure"] == "stopped_outside"
    assert far["success_at"] == {"0.5": False, "1": False, "1.5": True}
    never = score(flat, e, (0, *p1, facing(e, scene, p1)), 5.0, stopped=False)
    assert not never["success"] and never["failure"] == "budget" and never["spl"] == 0.0


def _edge_case(flat):
    """(episode of one target, a point of its footprint, unit outward direction) where 0.999 m and
    1.001 m out lie in free space and see the target."""
    scene, doc, world, geo, episodes, truth = flat
    for e in (e for e in episodes.episodes if len(e.objects) == 1):
        o = next(o for o in scene.objects if o.id == e.objects[0])
        fp = footprint(o)
        for a in np.linspace(0, 2 * np.pi, 16, endpoint=False):
            d = np.array([math.cos(a), math.sin(a)])
            far = np.asarray(o.aabb).mean(axis=0)[:2] + 3.0 * d
            edge = np.asarray(shapely.shortest_line(fp, Point(*far)).coords[0])
            out = np.asarray(Point(*far).coords[0]) - edge
            out /= np.linalg.norm(out)
            p1, p2 = edge + 0.999 * out, edge + 1.001 * out
            if any(world.robot_collides(*p, 0.0, 0, RobotConfig()) for p in (p1, p2)):
                continue
            if abs(fp.distance(Point(*p1)) - 0.999) > 1e-6 or abs(fp.distance(Point(*p2)) - 1.001) > 1e-6:
                continue
            if all(truth.visibility.visible(0, *p, facing(e, scene, p), o) for p in (p1, p2)):
                return e, edge, out
    raise AssertionError("no target with free, seeing poses just inside and outside 1 m")


def test_a_target_behind_a_wall_within_a_metre_is_not_seen(flat):
    scene, doc, world, geo, episodes, truth = flat
    rooms = {r.id: Polygon(r.polygon) for r in scene.rooms}
    for e in (e for e in episodes.episodes if e.objects):
        o = next(o for o in scene.objects if o.id == e.objects[0])
        fp = footprint(o)
        ring = fp.buffer(0.9).exterior
        for t in np.linspace(0, 1, 60, endpoint=False):
            p = np.asarray(ring.interpolate(t, normalized=True).coords[0])
            other = [r for r, poly in rooms.items() if r != o.room and poly.contains(Point(*p))]
            if other and not world.robot_collides(*p, 0.0, 0, RobotConfig()):
                row = score(flat, e, (0, *p, facing(e, scene, p)), 5.0)
                assert row["distance"] <= 1.0 and row["success_without_visibility"]
                assert not row["success"] and row["visible_pixels"] < 10 and row["failure"] == "not_visible"
                return
    raise AssertionError("no free pose behind a wall within a metre of a target")


def test_failure_classes_come_in_the_documented_order(flat):
    scene, doc, *_ = flat
    e = next(e for e in flat[4].episodes if e.objects)
    k, x, y, yaw = e.start
    cases = [(AgentReport(answer=(), search_failure="no_json: 'x'"), "search_failed"),
             (AgentReport(answer=("R0",), target="R0"), "wrong_answer"),
             (AgentReport(answer=("O9999",), target="O9999"), "hallucinated_node"),
             (AgentReport(answer=(e.objects[0],), target=e.objects[0], gave_up="no_path"), "no_path"),
             (AgentReport(answer=(e.objects[0],), target=e.objects[0], gave_up="stuck"), "stuck"),
             (AgentReport(), "stopped_outside")]
    for report, want in cases:
        assert score(flat, e, (k, x, y, yaw), 1.0, report=report)["failure"] == want
    assert FAILURES[:3] == ("search_failed", "wrong_answer", "hallucinated_node")


def test_episodes_start_away_from_their_answers_and_round_trip(flat, tmp_path):
    scene, doc, world, geo, episodes, truth = flat
    es = episodes
    assert {e.type for e in es.episodes} <= set(EPISODE_TYPES) and {"object", "room", "plan"} <= {e.type for e in es.episodes}
    room_of = {o.id: o.room for o in scene.objects}
    polys = {r.id: Polygon(r.polygon) for r in scene.rooms}
    for e in es.episodes:
        k, x, y, yaw = e.start
        start_room = next(r for r, p in polys.items() if p.covers(Point(x, y)))
        assert start_room not in {room_of[o] for o in e.objects} | set(e.rooms)
        assert not world.robot_collides(x, y, yaw, k, RobotConfig()) and e.geodesic > 0
    es.write(tmp_path / "e.json")
    back = EpisodeSet.read(tmp_path / "e.json")
    assert back == es and (tmp_path / "e.json").read_text().startswith('{\n "schema": "simharness.episodes/1"')
    again = make_episodes(scene, doc, world, geodesic=geo)
    assert json.dumps(again.to_dict()) == json.dumps(es.to_dict())  # seeded: the same set


def test_proximity_queries_name_the_clearly_nearest_and_the_nearest_target_sets_the_geodesic(flat):
    scene, doc, world, geo, episodes, truth = flat
    objs = {o.id: o for o in scene.objects}
    prox = [e for e in episodes.episodes if e.type == "proximity"]
    assert prox
    for e in prox:
        anchor = np.asarray(objs[e.criteria["anchor"]].aabb).mean(axis=0)
        same = sorted(np.linalg.norm(np.asarray(o.aabb).mean(axis=0) - anchor) for o in scene.objects
                      if o.category == e.criteria["category"])
        assert np.linalg.norm(np.asarray(objs[e.objects[0]].aabb).mean(axis=0) - anchor) == same[0]
        assert same[1] >= max(PROXIMITY_RATIO * same[0], same[0] + PROXIMITY_GAP)
    many = next(e for e in episodes.episodes if len(e.objects) >= 2)
    alone = [geo.path(many.start[0], np.array(many.start[1:3]),
                      view_zones(tuple(c for c in many.view_cells if _sees(flat, many, c, o)))) for o in many.objects]
    lengths = [p.length for p in alone if p is not None]
    assert many.geodesic == pytest.approx(min(lengths), abs=1e-9)


def _sees(flat, e, cell, oid) -> bool:
    scene, *_, truth = flat
    o = next(o for o in scene.objects if o.id == oid)
    k, x, y = cell
    return footprint(o).distance(Point(x, y)) <= 1.0 and truth.visibility.visible(k, x, y, facing_obj(e, o, (x, y)), o)


def facing_obj(e, o, xy) -> float:
    c = np.asarray(o.aabb).mean(axis=0)
    headings = e.start[3] + np.radians(30) * np.arange(12)
    bearing = math.atan2(c[1] - xy[1], c[0] - xy[0])
    return float(headings[np.argmin(np.abs((headings - bearing + np.pi) % (2 * np.pi) - np.pi))])


def test_starts_and_view_cells_keep_the_drive_tolerance(flat):
    """The robot places its centre to about 3 cm: starts and view cells keep that clearance beyond the
    collision margin, and view cells lie that far inside the success distance of a target."""
    from simharness.evaluation.tasks.episodes import EpisodeConfig
    from simharness.errors import UsageError

    scene, doc, world, geo, episodes, truth = flat
    tol, robot = episodes.config.drive_tolerance, RobotConfig()
    assert tol == 0.03
    keep = robot.radius + world.margin + tol
    objs = {o.id: o for o in scene.objects}
    walls = world.footprints(0, robot)
    for e in episodes.episodes:
        assert walls.distance(Point(*e.start[1:3])) >= keep - 1e-9
        for k, x, y in e.view_cells:
            assert walls.distance(Point(x, y)) >= keep - 1e-9
            assert min(footprint(objs[o]).distance(Point(x, y)) for o in e.objects) <= 1.0 - tol + 1e-9
    assert sum(len(e.view_cells) for e in episodes.episodes) >= 20
    with pytest.raises(UsageError, match="drive_tolerance = 1.0: must be >= 0 metres and below the success distance"):
        EpisodeConfig(drive_tolerance=1.0)
