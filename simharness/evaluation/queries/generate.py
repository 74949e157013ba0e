"""Query sets from the ground truth of a scene, each query with the answers that count as right.

Ten query types (`QUERY_TYPES`), all drawn from scene.json's records (rooms, doors, stairs,
objects with category, room, support, relation, state, colour, affordances):

- ``object``: an object by class ("Find a toaster.").
- ``attribute``: by colour or state where others of its class differ ("Find the red chair.").
- ``affordance``: by what it is for ("Find something to heat food.").
- ``relation``: by what it stands on or in ("Find the book on the nightstand.").
- ``hierarchical``: in a room on a floor, with objects of the same class elsewhere
  ("Find the towel in the bathroom on floor 1.").
- ``count``: how many of a class in a room or the home.
- ``none``: a class that is not there, in the home or in a room: the right answer is none.
- ``task``: a need that takes inference ("I want to wash my hands."): any object that serves it,
  or the room it is in.
- ``room``: go to a room, also by a second function of a multi-functional room.
- ``plan``: a route between two rooms: the rooms passed through, door by door (and stairs).

Every query keeps the `criteria` its answer was selected by, so a test can recompute the answer
from scene.json on its own. A query set is seeded (`numpy.random.default_rng([seed, 15])`) and
versioned (`GENERATOR_VERSION`); fields of scene.json it does not know are ignored.
"""

from __future__ import annotations

import json
import os
from collections import defaultdict
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from simharness.errors import UsageError
from simharness.evaluation.gt_graph import human, room_adjacency

SCHEMA = "simharness.evaluation.queries/1"
#: Bumped whenever the same scene and seed would give other queries.
GENERATOR_VERSION = 1
QUERY_TYPES = ("object", "attribute", "affordance", "relation", "hierarchical", "count", "none", "task", "room",
               "plan")
#: The form of an answer: node ids best first ([] for none), a count, or a path of room ids.
FORMS = ("nodes", "count", "path")

#: Affordances that nearly everything has: a query for them would not ask for anything.
_GENERIC_AFFORDANCES = frozenset({"carry", "move", "open", "put things on", "sit on", "store things"})

#: Needs, and the affordances of scene.json that serve them (the generator's side: what counts as
#: right; the simulated search model has its own, separately written knowledge).
TASKS: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("I want to wash my hands.", ("wash hands in",)),
    ("Where can I read something?", ("read",)),
    ("I am hungry and want to warm up my food.", ("heat food", "cook on", "bake")),
    ("I would like to take a nap.", ("sleep on", "lie on")),
    ("I need to brush my teeth.", ("brush teeth",)),
    ("I want to watch a film.", ("watch",)),
    ("I am thirsty and need something to drink from.", ("drink from",)),
    ("I need to know what time it is.", ("tell time",)),
    ("I want to take a bath.", ("bathe in",)),
    ("Where can I put my clothes away?", ("store clothes",)),
    ("I want to make some toast.", ("toast bread",)),
    ("I need to use the toilet.", ("flush",)),
    ("The plants need watering.", ("water",)),
    ("I want to do some exercise.", ("run on", "walk on", "swing")),
    ("I need to type an email.", ("type on",)),
    ("I need to do the laundry.", ("wash clothes",)),
    ("Where can we have dinner?", ("eat at",)),
    ("The kids want something to play with.", ("play with", "kick", "throw")),
    ("I need to keep the milk cold.", ("store food",)),
    ("I want to make a phone call.", ("call",)),
)


@dataclass(frozen=True)
class Query:
    """One query and what counts as its right answer.

    Attributes
    ----------
    id : str
        ``"q7"``, unique in its set.
    type : str
        One of `QUERY_TYPES`.
    text : str
        The query as a user says it.
    form : str
        One of `FORMS`: what the answer is.
    objects : tuple of str
        Object ids (scene.json) that are a right answer; empty for ``none`` and room queries.
    rooms : tuple of str
        Room ids that are a right answer (``room``, ``task``), or that hold the right objects.
    count : int or None
        The right count of a ``count`` query.
    start, goal : str or None
        Room ids a ``plan`` route starts and ends in.
    distractors : tuple of str
        Objects of the asked class that are not a right answer (the same class elsewhere).
    criteria : dict
        What the answer was selected by (category, color, state, affordances, relation, support,
        room_label, floor, absent, start/goal labels): a test recomputes the answer from these.
    """

    id: str
    type: str
    text: str
    form: str
    objects: tuple[str, ...] = ()
    rooms: tuple[str, ...] = ()
    count: int | None = None
    start: str | None = None
    goal: str | None = None
    distractors: tuple[str, ...] = ()
    criteria: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        d = asdict(self)
        for k in ("objects", "rooms", "distractors"):
            d[k] = list(d[k])
        return d

    @classmethod
    def from_dict(cls, d: dict) -> Query:
        return cls(d["id"], d["type"], d["text"], d["form"], tuple(d.get("objects", ())), tuple(d.get("rooms", ())),
                   d.get("count"), d.get("start"), d.get("goal"), tuple(d.get("distractors", ())),
                   dict(d.get("criteria", {})))


@dataclass(frozen=True)
class QuerySet:
    """The queries of one scene.

    Attributes
    ----------
    scene : str
        A name for the scene (``"seed7"``).
    seed : int
        Seed of the sampling.
    queries : tuple of Query
    """

    scene: str
    seed: int
    queries: tuple[Query, ...]

    def to_dict(self) -> dict:
        return {"schema": SCHEMA, "generator": GENERATOR_VERSION, "scene": self.scene, "seed": self.seed,
                "queries": [q.to_dict() for q in self.queries]}

    def write(self, path: str | os.PathLike) -> None:
        from scenes.io import atomic_write

        atomic_write(path, (json.dumps(self.to_dict(), indent=1) + "\n").encode())

    @classmethod
    def read(cls, path: str | os.PathLike) -> QuerySet:
        doc = json.loads(Path(path).read_text())
        if doc.get("schema") != SCHEMA:
            raise UsageError(f"{path}: schema {doc.get('schema')!r} is not {SCHEMA!r}")
        return cls(doc["scene"], doc["seed"], tuple(Query.from_dict(q) for q in doc["queries"]))


def article(noun: str) -> str:
    return "an" if noun[:1] in "aeiou" and not noun.startswith(("uti", "uni", "use")) else "a"


def plural(noun: str) -> str:
    from prompts import pluralize

    return pluralize(noun)


class _Scene:
    """Indexes over a scene.json document."""

    def __init__(self, doc: dict) -> None:
        self.objects = list(doc["objects"])
        self.by_id = {o["id"]: o for o in self.objects}
        self.rooms = {r["id"]: r for r in doc["rooms"]}
        self.floor_index = {f["id"]: f["index"] for f in doc["floors"]}
        self.many_floors = len(doc["floors"]) > 1
        self.room_floor = {r["id"]: self.floor_index[r["floor"]] for r in doc["rooms"]}
        self.adjacency = room_adjacency(doc)
        present = {o["category"] for o in self.objects}
        self.absent = sorted(c["name"] for c in doc.get("categories", [])
                             if c.get("kind") == "object" and c["name"] not in present)

    def labels(self, room_id: str) -> tuple[str, ...]:
        r = self.rooms[room_id]
        return tuple(r.get("labels") or [r["label"]])

    def rooms_named(self, label: str, floor: int | None) -> list[str]:
        return sorted((rid for rid in self.rooms if label in self.labels(rid)
                       and (floor is None or self.room_floor[rid] == floor)), key=_id_order)

    def phrase(self, label: str, floor: int | None) -> str:
        return f"the {human(label)}" + (f" on floor {floor}" if self.many_floors and floor is not None else "")

    def support_category(self, o: dict) -> str | None:
        s = self.by_id.get(o.get("support"))
        return s["category"] if s is not None and o.get("relation") else None


def _id_order(i: str) -> tuple[str, int]:
    return (i[:1], int(i[1:]) if i[1:].isdigit() else -1)


def select(doc: dict, criteria: dict) -> list[str]:
    """Object ids of `doc` that meet `criteria` (the keys a `Query.criteria` may hold), sorted."""
    return _select(_Scene(doc), criteria)


def _select(s: _Scene, criteria: dict) -> list[str]:
    out = []
    for o in s.objects:
        if "category" in criteria and o["category"] != criteria["category"]:
            continue
        if "color" in criteria and o.get("color") != criteria["color"]:
            continue
        if "state" in criteria and o.get("state") != criteria["state"]:
            continue
        if "affordances" in criteria and not set(criteria["affordances"]) & set(o.get("affordances") or ()):
            continue
        if "relation" in criteria and (o.get("relation") != criteria["relation"]
                                       or s.support_category(o) != criteria["support"]):
            continue
        if "room_label" in criteria and (criteria["room_label"] not in s.labels(o["room"])
                                         or ("floor" in criteria and s.room_floor[o["room"]] != criteria["floor"])):
            continue
        out.append(o["id"])
    return sorted(out, key=_id_order)


def _sample(rng: np.random.Generator, items: Sequence, k: int) -> list:
    if len(items) <= k:
        return list(items)
    idx = sorted(rng.choice(len(items), size=k, replace=False).tolist())
    return [items[i] for i in idx]


def generate_queries(doc: dict, seed: int = 0, *, per_type: int = 8, scene: str | None = None) -> QuerySet:
    """Up to `per_type` queries of every type for the scene.json document `doc`."""
    if per_type < 1:
        raise UsageError(f"per_type = {per_type!r}: must be >= 1")
    m = _Maker(_Scene(doc))
    # One stream for every sample, drawn in this order: a change of order changes every query set.
    rng = np.random.default_rng([seed, 15])
    half = per_type // 2
    made: dict[str, list[dict]] = {"object": [m.q("object", f"Find {article(c)} {c}.", {"category": c})
                                              for c in m.cats]}
    colour, state = _attribute_queries(m)
    made["attribute"] = _sample(rng, state, half) + _sample(rng, colour, per_type - min(half, len(state)))
    affs = sorted({a for o in m.s.objects for a in o.get("affordances") or ()} - _GENERIC_AFFORDANCES)
    made["affordance"] = [m.q("affordance", f"Find something to {a}.", {"affordances": [a]}) for a in affs]
    made["relation"] = _relation_queries(m)
    made["hierarchical"], counts, room_absent = _room_object_queries(m)
    home = [m.q("count", f"How many {plural(c)} are there in the home?", {"category": c}, "count",
                count=len(m.by_cat[c])) for c in m.cats]
    made["count"] = _sample(rng, counts, per_type - per_type // 3) + _sample(rng, home, per_type // 3)
    absent = [m.q("none", f"Find {article(c)} {c}.", {"category": c, "absent": True}, objects=(), rooms=())
              for c in m.s.absent]
    made["none"] = _sample(rng, absent, half) + _sample(rng, room_absent, per_type - min(half, len(absent)))
    made["task"] = [d for d in (m.q("task", text, {"affordances": list(task_affs)}) for text, task_affs in TASKS)
                    if d["objects"]]
    made["room"] = _room_queries(m, rng, per_type)
    made["plan"] = _plan_queries(m)

    out: list[Query] = []
    seen: set[str] = set()
    for t in QUERY_TYPES:
        items = [d for d in made[t] if d["text"] not in seen]
        for d in _sample(rng, items, per_type):
            seen.add(d["text"])
            out.append(Query(id=f"q{len(out)}", **d))
    return QuerySet(scene or f"seed{doc.get('seed')}", seed, tuple(out))


class _Maker:
    """A scene's objects by category and its room names, and the making of one query's fields."""

    def __init__(self, s: _Scene) -> None:
        self.s = s
        self.by_cat: dict[str, list[dict]] = defaultdict(list)
        for o in s.objects:
            self.by_cat[o["category"]].append(o)
        self.cats = sorted(self.by_cat)
        # Every (room label, floor) a room can be named by, main and second functions alike.
        self.named = sorted({(lab, s.room_floor[rid]) for rid in s.rooms for lab in s.labels(rid)})

    def q(self, type_: str, text: str, criteria: dict, form: str = "nodes", **kw) -> dict:
        """The fields of a `Query`; its objects (unless given) are those that meet `criteria`."""
        ids = kw.pop("objects", None)
        if ids is None:
            ids = tuple(_select(self.s, criteria))
        ids = tuple(ids or ())
        cat = criteria.get("category")
        distractors = tuple(o["id"] for o in self.by_cat.get(cat, []) if o["id"] not in ids) if cat else ()
        rooms = kw.pop("rooms", None) or tuple(sorted({self.s.by_id[i]["room"] for i in ids}, key=_id_order))
        return {"type": type_, "text": text, "form": form, "objects": ids, "rooms": tuple(rooms),
                "distractors": distractors, "criteria": criteria, **kw}


def _attribute_queries(m: _Maker) -> tuple[list[dict], list[dict]]:
    """(colour, state) queries of the categories with two objects or more that differ in it."""
    colour, state = [], []
    for c in m.cats:
        group = m.by_cat[c]
        colours = sorted({o.get("color") for o in group if o.get("color")})
        if len(group) >= 2 and len(colours) >= 2:
            colour += [m.q("attribute", f"Find the {k} {c}.", {"category": c, "color": k}) for k in colours]
        states = sorted({o.get("state") for o in group if o.get("state")})
        if len(group) >= 2 and len(states) >= 2:
            for st in states:
                text = f"Find {article(c)} {c} with its {st}." if " " in st else f"Find {article(c)} {c} that is {st}."
                state.append(m.q("attribute", text, {"category": c, "state": st}))
    return colour, state


def _relation_queries(m: _Maker) -> list[dict]:
    s = m.s
    rel_keys = sorted({(o["category"], o["relation"], s.support_category(o)) for o in s.objects
                       if s.support_category(o)})
    rels = [m.q("relation", f"Find the {c} {r} the {sc}.", {"category": c, "relation": r, "support": sc})
            for c, r, sc in rel_keys]
    # Prefer relations that tell the object apart from others of its class.
    rels.sort(key=lambda d: not d["distractors"])
    return rels


def _room_object_queries(m: _Maker) -> tuple[list[dict], list[dict], list[dict]]:
    """Per room name: (hierarchical, count, none) queries of the categories in it and not in it."""
    s = m.s
    hier, counts, room_absent = [], [], []
    for lab, fl in m.named:
        rooms_here = s.rooms_named(lab, fl)
        here = {o["category"] for o in s.objects if o["room"] in rooms_here}
        for c in sorted(here):
            crit = {"category": c, "room_label": lab, "floor": fl}
            d = m.q("hierarchical", f"Find the {c} in {s.phrase(lab, fl)}.", crit)
            if d["distractors"]:
                hier.append(d)
            n = len(d["objects"])
            counts.append(m.q("count", f"How many {plural(c)} are there in {s.phrase(lab, fl)}?", crit, "count",
                              count=n))
        for c in sorted(set(m.cats) - here):
            room_absent.append(m.q("none", f"Find the {c} in {s.phrase(lab, fl)}.",
                                   {"category": c, "room_label": lab, "floor": fl, "absent": True}, objects=(),
                                   rooms=()))
    return hier, counts, room_absent


def _room_queries(m: _Maker, rng: np.random.Generator, per_type: int) -> list[dict]:
    """Every room by a second function, then a sample of those by their main one."""
    s = m.s
    second = [(lab, fl) for lab, fl in m.named
              if any(lab != s.rooms[r]["label"] for r in s.rooms_named(lab, fl))]
    rooms_q = [m.q("room", f"Find the room that serves as {article(lab)} {human(lab)}"
                   + (f" on floor {fl}." if s.many_floors else "."), {"room_label": lab, "floor": fl},
                   rooms=tuple(s.rooms_named(lab, fl)), objects=()) for lab, fl in second]
    main = [(lab, fl) for lab, fl in m.named if (lab, fl) not in second]
    rooms_q += _sample(rng, [m.q("room", f"Go to {s.phrase(lab, fl)}.", {"room_label": lab, "floor": fl},
                                 rooms=tuple(s.rooms_named(lab, fl)), objects=()) for lab, fl in main],
                       max(per_type - len(rooms_q), 0))
    return rooms_q


def _plan_queries(m: _Maker) -> list[dict]:
    """A route between every two connected rooms that their names tell apart."""
    s = m.s
    unique = [rid for rid in sorted(s.rooms, key=_id_order)
              if len(s.rooms_named(s.rooms[rid]["label"], s.room_floor[rid])) == 1]
    plans = []
    for a in unique:
        for b in unique:
            if a == b or shortest_path(s.adjacency, a, b) is None:
                continue
            ra, rb = s.rooms[a], s.rooms[b]
            fa, fb = s.room_floor[a], s.room_floor[b]
            plans.append(m.q("plan", f"Plan a route from {s.phrase(ra['label'], fa)} to {s.phrase(rb['label'], fb)}: "
                                     "list the rooms to pass through, in order.",
                             {"start_label": ra["label"], "start_floor": fa, "goal_label": rb["label"],
                              "goal_floor": fb},
                             "path", start=a, goal=b, rooms=(a, b), objects=()))
    return plans


def shortest_path(adjacency: dict[str, set[str]], a: str, b: str) -> list[str] | None:
    """Rooms from `a` to `b` through the fewest moves (breadth first, ids in order), or None."""
    prev: dict[str, str | None] = {a: None}
    frontier = [a]
    while frontier:
        nxt = []
        for r in frontier:
            for n in sorted(adjacency.get(r, ()), key=_id_order):
                if n not in prev:
                    prev[n] = r
                    nxt.append(n)
        if b in prev:
            path = [b]
            while prev[path[-1]] is not None:
                path.append(prev[path[-1]])
            return path[::-1]
        frontier = nxt
    return None


def is_path(adjacency: dict[str, set[str]], path: Sequence[str], start: str, goal: str) -> bool:
    """Whether `path` runs from `start` to `goal`, each step to a room one move away."""
    if not path or path[0] != start or path[-1] != goal:
        return False
    return all(b in adjacency.get(a, ()) for a, b in zip(path, path[1:]))
