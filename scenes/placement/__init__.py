"""Furnishing rooms: which objects a room holds, and where each one stands, arranged by use.

A room's interior is any simple rectilinear polygon (an L-shaped living/dining area as well as a
box). Its walls are the polygon's edges less its door openings and its open-plan edges; furniture
that stands against a wall has its back (-y of its frame, see `scenes.meshes`) to one of them and
its front facing into the room, so every yaw is a multiple of 90 degrees on a rectilinear room
(small free things such as plants and bags excepted).

Furniture is arranged in groups, each tried as a whole at several poses and kept at the first pose
where all of it fits (else at the pose where most of it did): a bed with its head to a wall and
nightstands at its sides; a couch against a wall facing a TV (on a stand or wall-mounted) on the
opposite wall across a coffee table, armchairs at the coffee table's ends; a desk against a wall
with its chair; a dining table in the open with its chairs around it, each turned to the table.
Cabinets, shelves, counters, appliances and bathroom fixtures stand against walls (counters and
kitchen appliances side by side where they can). A piece against a wall stretch with a window
stays below the window's sill. Nothing covers a door's approach zone, an open door leaf or a
stairwell, and a robot (a disc of `ROBOT_RADIUS`) can still walk from every door into the room.
Small items stand on the support surfaces that the meshes of tables, shelves and counters expose.
`scenes.collision` then verifies the result in 3D.

The package's modules, lowest first: `site` (what placement knows of a room and of a placed
object: wall runs, poses), `walkability` (the robot's grid), `occupancy` (what stands where so
far, the checks, mark and undo), `contents` (what a room holds, and each instance's look and
mesh), `single` (one item on its own: wall, free, on a support, mounted), the furniture groups
by use (`bed`, `lounge`, `desk`, `dining`), and `arrangement` (`furnish`, `arrange`, `decorate`).
"""

from scenes.placement.arrangement import arrange, decorate, furnish
from scenes.placement.contents import sample_contents, sample_decor
from scenes.placement.dining import CHAIR_KEEP
from scenes.placement.lounge import VIEW, VIEW_BEST
from scenes.placement.occupancy import SILL_GAP
from scenes.placement.site import (CLEAR, DOOR_MARGIN, GAP, GROUP_TRIES, LINE_TOL, MAX_HEADING, ROBOT_RADIUS,
                                   SCAN_STEP, TRIES, WALL_GAP, WINDOW_REACH, Placed, Pose, RoomSite, WallRun,
                                   interior_polygon, wall_runs)
from scenes.placement.walkability import GRID, OPENING_STRIP, PASSAGE, WIDE_OPENING

__all__ = ["CHAIR_KEEP", "CLEAR", "DOOR_MARGIN", "GAP", "GRID", "GROUP_TRIES", "LINE_TOL", "MAX_HEADING",
           "OPENING_STRIP", "PASSAGE", "ROBOT_RADIUS", "SCAN_STEP", "SILL_GAP", "TRIES", "VIEW", "VIEW_BEST",
           "WALL_GAP", "WIDE_OPENING", "WINDOW_REACH", "Placed", "Pose", "RoomSite", "WallRun", "arrange", "decorate",
           "furnish", "interior_polygon", "sample_contents", "sample_decor", "wall_runs"]
