"""The lights the simulator puts in a scene for the renderer: a lamp per room, daylight per window."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from shapely.geometry import Point, Polygon

from scenes.model import Window
from simharness.sim.scene_render import room_lights


def test_lights_differ_between_rooms_and_repeat_for_a_scene(two_floor):
    lamps = room_lights(two_floor)
    assert len(lamps) == len(two_floor.rooms) + len(two_floor.windows)
    assert room_lights(two_floor) == lamps
    colours = {lamp.color for lamp in lamps[:len(two_floor.rooms)]}
    per_area = {round(lamp.intensity / float(np.clip(r.area / 12.0, 0.6, 2.0)), 6)
                for lamp, r in zip(lamps, two_floor.rooms)}
    assert len(colours) == len(two_floor.rooms) and len(per_area) == len(two_floor.rooms)
    for lamp in lamps[:len(two_floor.rooms)]:
        assert lamp.color[0] >= lamp.color[2]  # warm to neutral, never cool
        assert 0.75 * 0.6 <= lamp.intensity <= 1.3 * 2.0
    rooms = {r.id: r for r in two_floor.rooms}
    for w, light in zip(two_floor.windows, lamps[len(two_floor.rooms):]):
        assert Polygon(rooms[w.room].polygon).contains(Point(light.position[:2])), (w, light)
    other = room_lights(dataclasses.replace(two_floor, seed=two_floor.seed + 1))
    assert [lamp.color for lamp in other] != [lamp.color for lamp in lamps]


def test_a_window_lets_cool_daylight_into_its_room(two_floor):
    room = two_floor.rooms[0]
    x0, y0, x1, y1 = room.bounds
    elevation = next(f.elevation for f in two_floor.floors if f.id == room.floor)
    # A window in the room's south wall (along x at y = y0 - half a wall), and one in its east wall.
    south = Window("W0", room.id, room.floor, ((x0 + x1) / 2, y0 - 0.05, elevation + 1.5), 1.2, 1.2, 0.9, "x")
    east = Window("W1", room.id, room.floor, (x1 + 0.05, (y0 + y1) / 2, elevation + 1.5), 1.0, 1.2, 0.9, "y")
    scene = dataclasses.replace(two_floor, windows=(south, east))
    lights = room_lights(scene)
    daylight = lights[len(scene.rooms):]
    assert len(daylight) == 2
    assert daylight[0].position == pytest.approx(((x0 + x1) / 2, y0 - 0.05 + 0.45, elevation + 1.5))
    assert daylight[1].position == pytest.approx((x1 + 0.05 - 0.45, (y0 + y1) / 2, elevation + 1.5))
    for light in daylight:
        assert light.color[2] > light.color[0] and light.reach == 5.0
    assert daylight[0].intensity > daylight[1].intensity  # the larger opening lets in more
    assert lights[:len(scene.rooms)] == room_lights(two_floor)[:len(scene.rooms)]
