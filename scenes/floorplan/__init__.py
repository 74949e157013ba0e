"""Floorplans: a room program laid out as rectilinear rooms with walls, doors, windows and stairs.

The ground floor's rectilinear footprint holds the floors above it: a floor above is as long or
shorter, where it and the floors above it need less (a roof terrace over the rest), with its
staircase at the same end. Rooms stand in bands along x: a south band and, for bigger floors, a
north band, with a corridor between them that the band rooms open onto. The north band may be
shorter than the south one and sit at either end or in the middle, so the footprint is an L or a
T; a one-band flat of one floor steps its rooms' depths. A corridor may grow a leg into the north
band (an L- or T-shaped corridor, the ground floor's entrance hall), and it may stop short of
either end of the floor: beyond its end the rooms of one band take the strip's depth (a room
across the end of the hall) and the other band's rooms there open off them or their neighbours.

Rooms are unions of cells (rectangles between wall centre lines). A small room may be carved out
of a corner of its host (a walk-in closet or an en-suite bathroom off a bedroom, a pantry off a
kitchen), which leaves the host L-shaped; the back corner opens only into the host, the front
corner also onto the corridor. Other small rooms are stacked two deep in one slot, so nothing is a
long strip. Doors: every room with a corridor wall opens onto the corridor, except some that open
off a neighbour instead (a dining room off the kitchen, a study off the living room); the rest join
the floor's doors by a growing tree from the corridor or the most public room; then kitchens,
dining and living rooms side by side get an open-plan opening (no wall at all between them), some
of them open wide onto the corridor or hall, and some neighbours get a second door (loops).
Each of these choices is drawn per room or per neighbouring pair (`_second_door_p`), so floors of
one room count rarely share a door graph. Floors whose rooms would fill the shared bands unevenly
are split over the bands again; rooms never stretch past `OVERSIZE` times their type's largest
area: the rest of a band becomes a hall of the corridor beside the staircase (on a floor below a
longer one; a floor above a longer one is shortened instead). The ground floor
gets an entrance from outside, and rooms get windows in their exterior walls. Multi-floor
buildings get a staircase room at the same place on every floor (the west or the east end of the
south band), so its flights line up.

A room's interior polygon is the union of its cells shrunk by half a wall thickness on walled
sides; on an open-plan side it reaches the boundary line itself. All lengths in metres, world frame.

The package's modules, lowest first: `geometry` (rectangles and the wall lines cells share), `plan`
(the records above and their walls and polygons), `bands` (slots, bands and their sizes),
`corridor` (the corridor's strip, its cut ends and halls), `doors`, `windows`, and `building`
(`layout`, which puts them together).
"""

from scenes.floorplan.bands import MIN_PART, NOTCH_MIN
from scenes.floorplan.building import layout
from scenes.floorplan.doors import door_interval
from scenes.floorplan.geometry import Rect, shared
from scenes.floorplan.plan import (DOOR_HEIGHT, DOOR_MARGIN, OVERSIZE, STAIR_BAND_DEPTH, STAIR_HOLE, STAIR_RUN,
                                   STAIR_WIDTH, DoorPlan, FloorLayout, Layout, RoomPlan, StairPlan, WindowPlan,
                                   exterior, outline, room_polygon, shared_between, side_of)

__all__ = ["DOOR_HEIGHT", "DOOR_MARGIN", "MIN_PART", "NOTCH_MIN", "OVERSIZE", "STAIR_BAND_DEPTH", "STAIR_HOLE",
           "STAIR_RUN", "STAIR_WIDTH", "DoorPlan", "FloorLayout", "Layout", "Rect", "RoomPlan", "StairPlan",
           "WindowPlan", "door_interval", "exterior", "layout", "outline", "room_polygon", "shared", "shared_between",
           "side_of"]
