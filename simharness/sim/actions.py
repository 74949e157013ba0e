"""The actions of the navigation environment (`simharness.sim.nav_env`), for the env and its policies.

Habitat's discrete actions, in Habitat's order, and a change of floor that a staircase room allows:
a forward step of `FORWARD_STEP` metres (refused, the robot left where it stands, when it would
collide), turns of `TURN_ANGLE` radians in place, and `STOP`, which ends the episode. This module
reads nothing of a scene, so a policy may import it.
"""

from __future__ import annotations

import math

STOP, MOVE_FORWARD, TURN_LEFT, TURN_RIGHT, FLOOR_UP, FLOOR_DOWN = range(6)
#: Action names by id.
ACTIONS = ("stop", "move_forward", "turn_left", "turn_right", "floor_up", "floor_down")
#: Metres per forward action.
FORWARD_STEP = 0.25
#: Radians per turn action (counter-clockwise for TURN_LEFT).
TURN_ANGLE = math.radians(30.0)
