"""What the `prior` mock knows of homes: which objects each room type holds, how large and how
shaped it is, how it is joined to the rest of the home.

Written by hand, item by item, from what a person knows about homes (a bathroom has a toilet, a
hallway is long and narrow with many doors, a pantry opens off the kitchen), and from nothing
else: no generator table, no dataset statistic. The generator is calibrated to real homes; a mock
that learnt its knowledge from the generator would grade the generator against itself. Anything
the model does not know (an object category missing here) it ignores, as a model ignores a word
it cannot place.

Every number is a probability a person would guess:

* `OBJECTS`: P(a room of each type holds at least one such object); ``"_"`` is every type not
  named. Objects found in rooms of every kind (pictures, radiators, people) get similar numbers
  everywhere and so weigh little, by the arithmetic of the posterior, not by a rule.
* `ROOM_BASE_RATE`: how common each type is among the rooms of homes; `TWO_FUNCTIONS`, the rooms
  that serve two (a kitchen-diner).
* `AREA`: median floor area (m^2) and the spread of its logarithm.
* `ELONGATION`, `WIDTH`, `CONNECTIONS`, `OPENINGS`, `STAIRS`, `GROUND_FLOOR`: the structure cues,
  as probabilities of their bins per type (``"_"``: the rest), the binned ones blended with an even
  spread (`CUE_FLOOR`).
* `NEXT_TO`: how much likelier a type is next to a room of another type than next to any room.
"""

from __future__ import annotations

#: The room types the model knows (the Stanford 3D Scene Graph's 19 home types).
ROOM_TYPES: tuple[str, ...] = (
    "bathroom", "bedroom", "childs_room", "closet", "corridor", "dining_room", "empty_room", "exercise_room",
    "garage", "home_office", "kitchen", "living_room", "lobby", "pantry_room", "playroom", "staircase",
    "storage_room", "television_room", "utility_room")

#: Bump when any table below changes: it enters the mock's name, so cached answers are not reused.
KNOWLEDGE_VERSION = 2

#: Among the rooms of homes, about how many of each type (a typical flat or house: a couple of
#: bedrooms and bathrooms, one kitchen and living room, hallways, now and then a study or a closet).
ROOM_BASE_RATE: dict[str, float] = {
    "bathroom": 0.13, "bedroom": 0.14, "childs_room": 0.04, "closet": 0.06, "corridor": 0.11,
    "dining_room": 0.06, "empty_room": 0.02, "exercise_room": 0.01, "garage": 0.02, "home_office": 0.05,
    "kitchen": 0.09, "living_room": 0.09, "lobby": 0.04, "pantry_room": 0.02, "playroom": 0.02,
    "staircase": 0.05, "storage_room": 0.03, "television_room": 0.02, "utility_room": 0.03,
}

#: Rooms that serve two functions, and about how many of the rooms of homes do: a kitchen-diner,
#: a living room with a dining corner, a bedroom with a desk to work at, a child's room to play in.
#: A room of two functions holds what either holds; asked for one type, a person names either.
TWO_FUNCTIONS: dict[tuple[str, str], float] = {
    ("kitchen", "dining_room"): 0.03, ("living_room", "dining_room"): 0.03, ("kitchen", "living_room"): 0.01,
    ("living_room", "television_room"): 0.01, ("bedroom", "home_office"): 0.015, ("childs_room", "playroom"): 0.01,
    ("living_room", "home_office"): 0.005, ("home_office", "storage_room"): 0.005, ("lobby", "living_room"): 0.005,
    ("utility_room", "bathroom"): 0.005, ("utility_room", "pantry_room"): 0.003,
}
#: A room of two functions is larger than either alone: its median area is the geometric mean of
#: theirs times this.
TWO_FUNCTIONS_AREA = 1.4

_TOY = {"childs_room": 0.04, "playroom": 0.06, "_": 0.001}
_ABSENT = {"_": 0.001}  # animals and street furniture: no room of a home expects them
_FOOD = {"kitchen": 0.4, "dining_room": 0.25, "pantry_room": 0.35, "living_room": 0.03, "_": 0.003}
_MEAL = {"kitchen": 0.15, "dining_room": 0.15, "living_room": 0.04, "television_room": 0.05, "_": 0.003}
_CUTLERY = {"kitchen": 0.3, "dining_room": 0.3, "_": 0.003}  # mostly in drawers, seldom in view
_SPORT = {"exercise_room": 0.3, "garage": 0.25, "storage_room": 0.25, "childs_room": 0.15, "playroom": 0.1,
          "closet": 0.1, "_": 0.003}
_WINTER = {"garage": 0.3, "storage_room": 0.3, "closet": 0.05, "_": 0.002}
_STRUCTURE = {"_": 0.9}  # walls, floors, doors, windows: every room has them

#: P(at least one in a room of the type); "_" for every type not named.
OBJECTS: dict[str, dict[str, float]] = {
    # Sleeping and dressing.
    "bed": {"bedroom": 0.95, "childs_room": 0.9, "home_office": 0.08, "storage_room": 0.03, "_": 0.005},
    "nightstand": {"bedroom": 0.75, "childs_room": 0.4, "_": 0.005},
    "wardrobe": {"bedroom": 0.6, "childs_room": 0.5, "closet": 0.4, "storage_room": 0.1, "lobby": 0.1,
                 "corridor": 0.05, "_": 0.01},
    "tie": {"closet": 0.3, "bedroom": 0.15, "_": 0.003},
    # Sitting, eating, watching.
    "chair": {"dining_room": 0.9, "home_office": 0.85, "kitchen": 0.5, "childs_room": 0.4, "living_room": 0.3,
              "playroom": 0.3, "bedroom": 0.25, "television_room": 0.15, "lobby": 0.15, "exercise_room": 0.05,
              "_": 0.03},
    "couch": {"living_room": 0.9, "television_room": 0.85, "playroom": 0.2, "lobby": 0.1, "home_office": 0.1,
              "bedroom": 0.05, "_": 0.01},
    "coffee table": {"living_room": 0.75, "television_room": 0.6, "lobby": 0.05, "_": 0.01},
    "dining table": {"dining_room": 0.95, "kitchen": 0.35, "living_room": 0.08, "_": 0.005},
    "tv": {"television_room": 0.95, "living_room": 0.6, "bedroom": 0.2, "exercise_room": 0.2, "playroom": 0.2,
           "childs_room": 0.1, "kitchen": 0.05, "_": 0.01},
    "tv stand": {"television_room": 0.8, "living_room": 0.55, "bedroom": 0.1, "playroom": 0.1, "_": 0.01},
    "remote": {"television_room": 0.6, "living_room": 0.4, "bedroom": 0.1, "_": 0.01},
    # Working and reading.
    "desk": {"home_office": 0.9, "childs_room": 0.5, "bedroom": 0.2, "playroom": 0.1, "_": 0.01},
    "laptop": {"home_office": 0.75, "bedroom": 0.25, "living_room": 0.15, "childs_room": 0.15,
               "dining_room": 0.05, "kitchen": 0.03, "_": 0.01},
    "keyboard": {"home_office": 0.85, "childs_room": 0.1, "bedroom": 0.05, "_": 0.005},
    "mouse": {"home_office": 0.8, "childs_room": 0.1, "bedroom": 0.05, "_": 0.005},
    "cell phone": {"bedroom": 0.25, "home_office": 0.25, "living_room": 0.2, "kitchen": 0.1, "_": 0.05},
    "book": {"home_office": 0.65, "living_room": 0.5, "childs_room": 0.5, "bedroom": 0.45, "playroom": 0.3,
             "television_room": 0.2, "dining_room": 0.1, "lobby": 0.05, "_": 0.03},
    "bookshelf": {"home_office": 0.6, "living_room": 0.45, "childs_room": 0.4, "playroom": 0.25, "bedroom": 0.15,
                  "storage_room": 0.1, "lobby": 0.05, "corridor": 0.05, "_": 0.02},
    "scissors": {"home_office": 0.35, "kitchen": 0.2, "childs_room": 0.15, "utility_room": 0.1, "playroom": 0.1,
                 "_": 0.01},
    # Storing.
    "shelf": {"pantry_room": 0.85, "storage_room": 0.7, "garage": 0.6, "closet": 0.5, "utility_room": 0.45,
              "playroom": 0.3, "kitchen": 0.25, "bathroom": 0.2, "childs_room": 0.2, "exercise_room": 0.2,
              "home_office": 0.2, "_": 0.05},
    "cabinet": {"kitchen": 0.5, "bathroom": 0.45, "utility_room": 0.4, "dining_room": 0.3, "storage_room": 0.3,
                "garage": 0.3, "pantry_room": 0.3, "home_office": 0.25, "living_room": 0.2, "lobby": 0.2,
                "corridor": 0.1, "_": 0.08},
    "box": {"storage_room": 0.8, "garage": 0.5, "closet": 0.35, "empty_room": 0.25, "pantry_room": 0.2,
            "utility_room": 0.15, "_": 0.04},
    "suitcase": {"storage_room": 0.4, "closet": 0.35, "bedroom": 0.15, "lobby": 0.05, "corridor": 0.03,
                 "_": 0.005},
    # Coming and going.
    "console table": {"lobby": 0.6, "corridor": 0.3, "living_room": 0.1, "staircase": 0.05, "_": 0.01},
    "coat rack": {"lobby": 0.65, "corridor": 0.35, "closet": 0.1, "staircase": 0.03, "_": 0.005},
    "shoe rack": {"lobby": 0.65, "corridor": 0.4, "closet": 0.25, "staircase": 0.03, "_": 0.01},
    "umbrella stand": {"lobby": 0.5, "corridor": 0.25, "_": 0.003},
    "umbrella": {"lobby": 0.4, "corridor": 0.2, "closet": 0.15, "storage_room": 0.05, "_": 0.005},
    "keys": {"lobby": 0.45, "corridor": 0.15, "kitchen": 0.05, "living_room": 0.03, "_": 0.01},
    "bench": {"lobby": 0.45, "exercise_room": 0.4, "corridor": 0.15, "garage": 0.15, "dining_room": 0.1,
              "_": 0.01},
    "backpack": {"childs_room": 0.3, "closet": 0.25, "lobby": 0.2, "bedroom": 0.2, "corridor": 0.1,
                 "home_office": 0.1, "_": 0.02},
    "handbag": {"lobby": 0.25, "closet": 0.25, "bedroom": 0.2, "corridor": 0.1, "living_room": 0.05, "_": 0.01},
    "stairs": {"staircase": 0.95, "lobby": 0.15, "corridor": 0.1, "living_room": 0.05, "_": 0.01},
    # Decor and fittings of many rooms.
    "picture": {"living_room": 0.75, "dining_room": 0.6, "bedroom": 0.55, "corridor": 0.55, "lobby": 0.5,
                "staircase": 0.45, "television_room": 0.45, "home_office": 0.4, "childs_room": 0.4,
                "playroom": 0.3, "kitchen": 0.2, "bathroom": 0.15, "empty_room": 0.1, "_": 0.05},
    "mirror": {"bathroom": 0.8, "lobby": 0.45, "bedroom": 0.4, "exercise_room": 0.4, "closet": 0.3,
               "corridor": 0.2, "childs_room": 0.1, "_": 0.05},
    "radiator": {"closet": 0.1, "pantry_room": 0.15, "storage_room": 0.15, "garage": 0.1, "_": 0.45},
    "potted plant": {"living_room": 0.5, "lobby": 0.35, "dining_room": 0.3, "home_office": 0.25,
                     "television_room": 0.2, "corridor": 0.15, "kitchen": 0.15, "bedroom": 0.15, "staircase": 0.1,
                     "_": 0.05},
    "clock": {"kitchen": 0.3, "living_room": 0.3, "dining_room": 0.2, "lobby": 0.2, "home_office": 0.2,
              "bedroom": 0.2, "corridor": 0.15, "_": 0.05},
    "vase": {"living_room": 0.35, "dining_room": 0.35, "lobby": 0.2, "bedroom": 0.1, "corridor": 0.05, "_": 0.03},
    "waste bin": {"kitchen": 0.6, "bathroom": 0.55, "home_office": 0.55, "utility_room": 0.3, "garage": 0.3,
                  "childs_room": 0.2, "bedroom": 0.15, "playroom": 0.15, "_": 0.05},
    "person": {"_": 0.1},
    "cat": {"living_room": 0.08, "_": 0.04},
    "dog": {"living_room": 0.08, "lobby": 0.06, "_": 0.04},
    "bird": {"living_room": 0.05, "_": 0.01},
    # Washing.
    "toilet": {"bathroom": 0.85, "_": 0.002},
    "bathtub": {"bathroom": 0.55, "_": 0.001},
    "sink": {"bathroom": 0.95, "kitchen": 0.9, "utility_room": 0.5, "garage": 0.05, "_": 0.005},
    "toothbrush": {"bathroom": 0.6, "_": 0.003},
    "hair drier": {"bathroom": 0.35, "bedroom": 0.1, "_": 0.003},
    "towel": {"bathroom": 0.85, "kitchen": 0.3, "exercise_room": 0.3, "utility_room": 0.2, "_": 0.01},
    "bath mat": {"bathroom": 0.75, "_": 0.003},
    "toilet paper": {"bathroom": 0.85, "storage_room": 0.05, "utility_room": 0.05, "pantry_room": 0.05,
                     "_": 0.003},
    "washing machine": {"utility_room": 0.9, "bathroom": 0.2, "kitchen": 0.1, "garage": 0.1, "_": 0.002},
    "laundry basket": {"utility_room": 0.65, "bathroom": 0.35, "bedroom": 0.2, "closet": 0.2, "childs_room": 0.1,
                       "_": 0.01},
    # Cooking.
    "refrigerator": {"kitchen": 0.95, "pantry_room": 0.2, "garage": 0.1, "utility_room": 0.1, "_": 0.005},
    "oven": {"kitchen": 0.9, "_": 0.002},
    "microwave": {"kitchen": 0.8, "pantry_room": 0.1, "_": 0.005},
    "toaster": {"kitchen": 0.55, "pantry_room": 0.05, "_": 0.002},
    "counter": {"kitchen": 0.95, "utility_room": 0.3, "pantry_room": 0.2, "bathroom": 0.15, "_": 0.005},
    "bowl": {"kitchen": 0.55, "dining_room": 0.45, "pantry_room": 0.2, "living_room": 0.05, "_": 0.02},
    "cup": {"kitchen": 0.6, "dining_room": 0.45, "home_office": 0.3, "living_room": 0.25, "television_room": 0.2,
            "bedroom": 0.1, "bathroom": 0.1, "_": 0.04},
    "bottle": {"kitchen": 0.55, "pantry_room": 0.5, "dining_room": 0.3, "bathroom": 0.3, "utility_room": 0.3,
               "exercise_room": 0.25, "storage_room": 0.1, "garage": 0.1, "living_room": 0.1, "_": 0.04},
    "wine glass": {"dining_room": 0.5, "kitchen": 0.35, "living_room": 0.1, "_": 0.005},
    "fork": _CUTLERY, "knife": _CUTLERY, "spoon": _CUTLERY,
    "banana": _FOOD, "apple": _FOOD, "orange": _FOOD,
    "broccoli": {"kitchen": 0.3, "pantry_room": 0.2, "_": 0.002},
    "carrot": {"kitchen": 0.3, "pantry_room": 0.2, "_": 0.002},
    "cake": {"dining_room": 0.25, "kitchen": 0.2, "_": 0.003},
    "sandwich": _MEAL, "pizza": _MEAL, "hot dog": _MEAL, "donut": _MEAL,
    # Play and sport.
    "teddy bear": {"childs_room": 0.8, "playroom": 0.7, "bedroom": 0.1, "_": 0.005},
    "sports ball": {"playroom": 0.5, "childs_room": 0.4, "exercise_room": 0.35, "garage": 0.3,
                    "storage_room": 0.15, "_": 0.005},
    "tennis racket": _SPORT, "baseball bat": _SPORT, "baseball glove": _SPORT,
    "skateboard": {"garage": 0.3, "childs_room": 0.2, "playroom": 0.2, "storage_room": 0.15, "lobby": 0.05,
                   "corridor": 0.03, "_": 0.003},
    "skis": _WINTER, "snowboard": _WINTER, "surfboard": _WINTER,
    "frisbee": {"playroom": 0.2, "childs_room": 0.2, "garage": 0.15, "storage_room": 0.1, "_": 0.003},
    "kite": {"playroom": 0.2, "childs_room": 0.2, "garage": 0.15, "storage_room": 0.1, "_": 0.003},
    "treadmill": {"exercise_room": 0.85, "garage": 0.05, "_": 0.002},
    # Vehicles (a toy one in a child's room).
    "bicycle": {"garage": 0.6, "storage_room": 0.2, "exercise_room": 0.15, "lobby": 0.05, "corridor": 0.03,
                "_": 0.003},
    "car": {"garage": 0.9, "_": 0.0005},
    "motorcycle": {"garage": 0.6, "_": 0.0005},
    "truck": {"garage": 0.02, "childs_room": 0.03, "playroom": 0.04, "_": 0.001},
    "airplane": _TOY, "bus": _TOY, "train": _TOY, "boat": _TOY,
    "horse": _ABSENT, "sheep": _ABSENT, "cow": _ABSENT, "elephant": _ABSENT, "bear": _ABSENT, "zebra": _ABSENT,
    "giraffe": _ABSENT, "traffic light": _ABSENT, "fire hydrant": _ABSENT, "stop sign": _ABSENT,
    "parking meter": _ABSENT,
    # Structure, where a detector reports it as an object.
    "wall": _STRUCTURE, "floor": _STRUCTURE, "ceiling": _STRUCTURE, "door": _STRUCTURE, "window": _STRUCTURE,
}

#: Categories an object list seldom names even where they are (structure: the stairs are the
#: staircase itself): named, they are evidence; missing, they are no evidence against a type.
UNLISTED = frozenset({"stairs", "wall", "floor", "ceiling", "door", "window"})

#: Median floor area in square metres and the standard deviation of its natural logarithm.
AREA: dict[str, tuple[float, float]] = {
    "bathroom": (5.0, 0.45), "bedroom": (12.0, 0.35), "childs_room": (10.0, 0.35), "closet": (2.5, 0.5),
    "corridor": (7.0, 0.6), "dining_room": (13.0, 0.4), "empty_room": (10.0, 0.6), "exercise_room": (14.0, 0.4),
    "garage": (20.0, 0.4), "home_office": (10.0, 0.4), "kitchen": (11.0, 0.45), "living_room": (22.0, 0.4),
    "lobby": (8.0, 0.5), "pantry_room": (3.0, 0.5), "playroom": (13.0, 0.4), "staircase": (8.0, 0.5),
    "storage_room": (5.0, 0.6), "television_room": (15.0, 0.4), "utility_room": (5.0, 0.5),
}

#: Share of every binned structure cue's distribution (shape, width, connections) spread evenly over
#: its bins: a person is never sure of a room's shape or doors (homes vary, maps mismeasure), so no
#: value is ruled out.
CUE_FLOOR = 0.15

#: Elongation (length over width) below 1.8 (compact), up to 3 (oblong), from 3 (long).
ELONGATION_BINS = (1.8, 3.0)
ELONGATION: dict[str, tuple[float, float, float]] = {
    "corridor": (0.1, 0.3, 0.6), "staircase": (0.35, 0.4, 0.25), "lobby": (0.55, 0.3, 0.15),
    "closet": (0.6, 0.3, 0.1), "pantry_room": (0.55, 0.35, 0.1), "utility_room": (0.6, 0.3, 0.1),
    "bathroom": (0.6, 0.32, 0.08), "kitchen": (0.6, 0.3, 0.1), "storage_room": (0.6, 0.3, 0.1),
    "_": (0.7, 0.27, 0.03),
}

#: Width in metres below 1.6 (narrow), up to 2.4, from 2.4 (wide).
WIDTH_BINS = (1.6, 2.4)
WIDTH: dict[str, tuple[float, float, float]] = {
    "corridor": (0.7, 0.25, 0.05), "staircase": (0.35, 0.45, 0.2), "closet": (0.45, 0.4, 0.15),
    "pantry_room": (0.45, 0.4, 0.15), "bathroom": (0.15, 0.5, 0.35), "utility_room": (0.2, 0.45, 0.35),
    "storage_room": (0.2, 0.4, 0.4), "lobby": (0.2, 0.4, 0.4), "kitchen": (0.08, 0.35, 0.57),
    "_": (0.03, 0.2, 0.77),
}

#: Rooms it is joined to (doors and openings): 0, 1, 2, 3, 4 or more.
CONNECTIONS: dict[str, tuple[float, ...]] = {
    "corridor": (0.02, 0.08, 0.2, 0.3, 0.4), "lobby": (0.02, 0.15, 0.3, 0.3, 0.23),
    "staircase": (0.05, 0.4, 0.35, 0.15, 0.05), "closet": (0.05, 0.85, 0.08, 0.015, 0.005),
    "pantry_room": (0.05, 0.8, 0.12, 0.025, 0.005), "bathroom": (0.03, 0.75, 0.18, 0.035, 0.005),
    "bedroom": (0.03, 0.7, 0.22, 0.045, 0.005), "childs_room": (0.03, 0.7, 0.22, 0.045, 0.005),
    "utility_room": (0.05, 0.75, 0.15, 0.045, 0.005), "storage_room": (0.05, 0.75, 0.15, 0.045, 0.005),
    "living_room": (0.02, 0.3, 0.35, 0.2, 0.13), "kitchen": (0.02, 0.4, 0.35, 0.15, 0.08),
    "dining_room": (0.02, 0.25, 0.45, 0.2, 0.08), "garage": (0.1, 0.7, 0.15, 0.045, 0.005),
    "empty_room": (0.05, 0.6, 0.25, 0.08, 0.02), "_": (0.03, 0.7, 0.22, 0.045, 0.005),
}

#: P(at least one open-plan opening to another room).
OPENINGS: dict[str, float] = {
    "living_room": 0.35, "kitchen": 0.35, "dining_room": 0.45, "lobby": 0.3, "corridor": 0.25,
    "television_room": 0.15, "staircase": 0.15, "playroom": 0.1, "bedroom": 0.01, "bathroom": 0.01, "closet": 0.01,
    "_": 0.03,
}

#: P(a flight of stairs stands in the room, or arrives in it).
STAIRS: dict[str, float] = {"staircase": 0.95, "lobby": 0.12, "corridor": 0.08, "living_room": 0.04, "_": 0.005}
#: P(the map sees no stairs | the room has them): maps miss things, so "none seen" counts softly.
STAIRS_MISSED = 0.1

#: P(on the ground floor), for homes of more than one floor.
GROUND_FLOOR: dict[str, float] = {
    "garage": 0.95, "lobby": 0.85, "kitchen": 0.7, "living_room": 0.7, "dining_room": 0.7, "pantry_room": 0.7,
    "utility_room": 0.55, "exercise_room": 0.5, "storage_room": 0.5, "television_room": 0.5, "playroom": 0.45,
    "bedroom": 0.3, "childs_room": 0.3, "_": 0.5,
}

#: How much likelier a room is of the first type when a neighbour looks like the second.
NEXT_TO: dict[str, dict[str, float]] = {
    "pantry_room": {"kitchen": 4.0},
    "closet": {"bedroom": 3.0, "childs_room": 2.0, "corridor": 1.3},
    "dining_room": {"kitchen": 2.5, "living_room": 1.8},
    "kitchen": {"dining_room": 2.0, "pantry_room": 3.0},
    "bathroom": {"bedroom": 1.5},
    "utility_room": {"kitchen": 1.8, "bathroom": 1.5, "garage": 1.5},
    "living_room": {"dining_room": 1.8, "kitchen": 1.3},
    "garage": {"utility_room": 1.5, "lobby": 1.3},
}


def value(table: dict, room_type: str):
    """A table's entry for `room_type`, or its ``"_"`` entry."""
    return table.get(room_type, table.get("_"))
