"""`prior` for semantic search: a simulated LLM that searches the scene graph it is shown.

It reads only the prompt: the query, the answer form, the graph JSON (what is expanded so far,
with or without descriptions) and the steps left. It understands the query with its own language
rules, and searches like a careful model would: rooms that the query names (by label, or by
description where descriptions are shown) or, failing that, the rooms its common sense
(`simharness.llm.mocks.knowledge.OBJECTS`: the room types it names for the object) associates
with the object, best first, one expansion per step, answering as soon as it sees a match and "none" once the likely rooms are exhausted or the
steps run out. Colour, state and affordances it can only check where object descriptions are
shown; without them it guesses among the objects of the class, and for needs and affordances it
falls back on its own, separately written knowledge of which classes serve them (`AFFORDS`,
`NEEDS`), which is right often but not always. So descriptions change its results as they change
an LLM's. Like `prior` it slips at a rate that grows with temperature, and answers malformed or
hallucinated replies at configured rates.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from sg_pipeline.llm.parsing import ROOM_SYNONYMS, normalize
from sg_pipeline.llm.port import ChatRequest, ChatResponse
from sg_pipeline.room_classification import HOME_ROOM_TYPES
from simharness.errors import UsageError
from simharness.llm.mocks.knowledge import OBJECTS
from simharness.llm.mocks.reading import request_rng, respond, singular

SEARCH_KNOWLEDGE_VERSION = 3

#: Which classes the model believes serve an affordance, most likely first (for graphs without
#: object descriptions). Written from common sense, not from the generator's catalog.
AFFORDS: dict[str, tuple[str, ...]] = {
    "cook on": ("oven", "stove", "microwave"), "heat food": ("microwave", "oven"), "bake": ("oven",),
    "toast bread": ("toaster",), "sleep on": ("bed", "couch"), "lie on": ("couch", "bed"),
    "wash hands in": ("sink",), "fill water from": ("sink", "bathtub"), "fill water": ("bathtub", "sink"),
    "tell time": ("clock", "cell phone"), "hug": ("teddy bear",), "play with": ("teddy bear", "sports ball"),
    "prepare food on": ("counter", "dining table"), "water": ("potted plant",), "read": ("book",),
    "watch": ("tv", "laptop"), "drink from": ("cup", "wine glass", "bottle"), "store food": ("refrigerator",),
    "store clothes": ("wardrobe",), "bathe in": ("bathtub",), "flush": ("toilet",), "brush teeth": ("toothbrush",),
    "type on": ("keyboard", "laptop"), "eat at": ("dining table",), "eat from": ("bowl",), "work at": ("desk",),
    "turn on": ("tv", "oven"), "store books": ("bookshelf",), "throw": ("sports ball",), "kick": ("sports ball",),
    "wear": ("backpack",), "hold flowers": ("vase",), "call": ("cell phone",), "ride": ("bicycle", "skateboard"),
    "run on": ("treadmill",), "wash clothes": ("washing machine",), "swing": ("baseball bat", "tennis racket"),
    "roll": ("suitcase",), "pack": ("suitcase", "backpack"), "dry hair": ("hair drier",), "cut": ("scissors",),
}

#: Needs the model recognises by their words: (key words, affordance words to look for in object
#: descriptions, classes it would pick without them, a room type to go to when nothing fits).
NEEDS: tuple[tuple[tuple[str, ...], tuple[str, ...], tuple[str, ...], str | None], ...] = (
    (("wash my hands",), ("wash hands",), ("sink",), "bathroom"),
    (("read",), ("read",), ("book", "bookshelf"), "home_office"),
    (("warm up", "hungry"), ("heat", "cook", "bake"), ("microwave", "oven", "toaster"), "kitchen"),
    (("nap", "sleep"), ("sleep", "lie on"), ("bed", "couch"), "bedroom"),
    (("brush my teeth",), ("brush teeth",), ("toothbrush", "sink"), "bathroom"),
    (("film", "movie"), ("watch",), ("tv",), "living_room"),
    (("thirsty", "drink"), ("drink",), ("cup", "bottle", "wine glass", "refrigerator"), "kitchen"),
    (("what time",), ("tell time",), ("clock",), None),
    (("take a bath",), ("bathe",), ("bathtub",), "bathroom"),
    (("clothes",), ("store clothes",), ("wardrobe",), "bedroom"),
    (("toast",), ("toast",), ("toaster",), "kitchen"),
    (("toilet",), ("flush",), ("toilet",), "bathroom"),
    (("plants", "watering"), ("water",), ("potted plant",), None),
    (("exercise",), ("run on", "walk on", "swing"), ("treadmill", "bench", "sports ball"), "exercise_room"),
    (("email",), ("type on",), ("laptop", "keyboard", "desk"), "home_office"),
    (("laundry",), ("wash clothes",), ("washing machine",), "utility_room"),
    (("dinner",), ("eat at",), ("dining table",), "dining_room"),
    (("play",), ("play with", "kick", "throw"), ("teddy bear", "sports ball"), "playroom"),
    (("milk", "cold"), ("store food",), ("refrigerator",), "kitchen"),
    (("phone call",), ("call",), ("cell phone",), None),
)

_ROOM_WORDS: dict[str, str] = {normalize(k): v for k, v in ROOM_SYNONYMS.items()}
_ROOM_WORDS.update({normalize(t): t for t in HOME_ROOM_TYPES})
_ROOM_RE = re.compile(r"(?<![a-z])(" + "|".join(sorted(map(re.escape, _ROOM_WORDS), key=len, reverse=True))
                      + r")(?![a-z])")
_MALFORMED = ("I think the object you are looking for is probably in the kitchen.", "{\"action\": \"answer\", ",
              "Sure! Let me look through the rooms first.", "")


@dataclass(frozen=True)
class SearchPriorConfig:
    """Settings of the simulated search model.

    Attributes
    ----------
    hallucination_rate : float
        Share of answers that name a node the graph does not have.
    malformed_rate : float
        Share of replies that are not the JSON asked for.
    slip_scale : float
        At temperature T, a share ``slip_scale * T`` of answers picks the second-best match.
    """

    hallucination_rate: float = 0.02
    malformed_rate: float = 0.02
    slip_scale: float = 0.5

    def __post_init__(self) -> None:
        for name in ("hallucination_rate", "malformed_rate"):
            v = getattr(self, name)
            if not 0.0 <= v <= 1.0:
                raise UsageError(f"search prior mock {name} = {v!r}: must be in [0, 1]")
        if self.slip_scale < 0:
            raise UsageError(f"search prior mock slip_scale = {self.slip_scale!r}: must be >= 0")


@dataclass
class Intent:
    """What the model takes a query to ask."""

    kind: str  # "path", "count", "room", "object", "affordance", "need"
    category: str | None = None
    color: str | None = None
    state: str | None = None
    affordance: str | None = None
    need: tuple | None = None
    room_type: str | None = None
    floor: int | None = None
    relation: tuple[str, str] | None = None
    start: tuple[str | None, int | None] = (None, None)
    goal: tuple[str | None, int | None] = (None, None)
    home: bool = False


@lru_cache(maxsize=4096)
def types_named(description: str) -> frozenset[str]:
    """The room types a room description names."""
    return frozenset(_ROOM_WORDS[w] for w in _ROOM_RE.findall(normalize(description)))


def room_type(words: str) -> str | None:
    """The room type that `words` name ("the living room", "lounge"), or None."""
    w = normalize(re.sub(r"^(the|a|an)\s+", "", words.strip()))
    return _ROOM_WORDS.get(w)


def _place(text: str) -> tuple[str | None, int | None]:
    m = re.fullmatch(r"\s*(.+?)(?: on floor (\d+))?\s*", text)
    if not m:
        return None, None
    return room_type(m.group(1)), int(m.group(2)) if m.group(2) else None


def understand(query: str) -> Intent:
    """The model's reading of a query."""
    q = query.strip()
    if m := re.match(r"Plan a route from (.+?) to (.+?)[:.]", q):
        return Intent("path", start=_place(m.group(1)), goal=_place(m.group(2)))
    if m := re.match(r"How many (.+?) are there in (.+?)\?", q):
        where = m.group(2).strip()
        rt, fl = _place(where)
        return Intent("count", category=singular(m.group(1).strip()), room_type=rt, floor=fl,
                      home=where in ("the home", "the house", "the apartment"))
    if m := re.match(r"(?:Find the room that serves as an?|Go to the|Go to) (.+?)\.$", q):
        rt, fl = _place(m.group(1))
        return Intent("room", room_type=rt, floor=fl)
    if m := re.match(r"Find something to (.+?)\.$", q):
        return Intent("affordance", affordance=m.group(1).strip())
    if m := re.match(r"Find (?:the|an?) (.+?)\.$", q):
        phrase = m.group(1)
        it = Intent("object")
        if mm := re.search(r" in (the .+?)$", phrase):
            rt, fl = _place(mm.group(1))
            if rt is not None:
                it.room_type, it.floor = rt, fl
                phrase = phrase[:mm.start()]
        if mm := re.search(r" (?:that is|with its) (.+)$", phrase):
            it.state = mm.group(1).strip()
            phrase = phrase[:mm.start()]
        if mm := re.search(r" (on|in) the (.+)$", phrase):
            it.relation = (mm.group(1), mm.group(2).strip())
            phrase = phrase[:mm.start()]
        words = phrase.split()
        # A leading adjective is its colour ("the dark grey chair" keeps two words of it).
        for n in (2, 1):
            if len(words) > n and " ".join(words[:n]) in _COLOURS:
                it.color = " ".join(words[:n])
                words = words[n:]
                break
        it.category = " ".join(words)
        return it
    low = q.lower()
    for need in NEEDS:
        if any(k in low for k in need[0]):
            return Intent("need", need=need)
    return Intent("unknown")


_COLOURS = frozenset({"white", "black", "grey", "gray", "blue", "oak", "walnut", "red", "silver", "green", "dark grey",
                      "light grey", "brown", "cream", "terracotta", "navy", "orange", "beige", "yellow", "pink", "teal",
                      "purple"})


class SearchPriorLLM:
    """The simulated search model (see the module docstring)."""

    model = "simharness-search-prior"

    def __init__(self, config: SearchPriorConfig = SearchPriorConfig()) -> None:
        self.config = config

    @property
    def name(self) -> str:
        c = self.config
        return (f"mock:search-prior@{SEARCH_KNOWLEDGE_VERSION}(h={c.hallucination_rate:g},m={c.malformed_rate:g},"
                f"s={c.slip_scale:g})")

    def chat(self, request: ChatRequest) -> ChatResponse:
        rng = request_rng(request, self.name)
        return respond(self._reply(request, rng), request, self.model)

    def _reply(self, request: ChatRequest, rng: np.random.Generator) -> str:
        text = request.prompt
        query = _field(text, "Query")
        graph_text = _field(text, "Scene graph")
        if query is None or graph_text is None:
            return "I can only help with searching a scene graph."
        if rng.random() < self.config.malformed_rate:
            return str(rng.choice(_MALFORMED))
        try:
            graph = json.loads(graph_text)
        except json.JSONDecodeError:
            return "The scene graph is not readable."
        steps = int(_field(text, "Steps left") or 1)
        action = _Searcher(graph, understand(query), rng, request.temperature * self.config.slip_scale).act(steps)
        if action.get("action") == "answer" and rng.random() < self.config.hallucination_rate:
            action = {**action, "nodes": [f"O{900 + int(rng.integers(100))}"], "path": ["R99"]}
        return json.dumps(action)


def _field(text: str, name: str) -> str | None:
    m = re.search(rf"^{name}: (.*)$", text, re.M)
    return m.group(1).strip() if m else None


class _Searcher:
    """One step of the simulated model's search over the graph it was shown."""

    def __init__(self, graph: dict, intent: Intent, rng: np.random.Generator, slip: float) -> None:
        self.intent = intent
        self.rng = rng
        self.slip = slip
        self.rooms: list[dict] = []
        self.floor_of: dict[str, int | None] = {}
        self.floor_id: dict[int, str] = {}
        for f in graph.get("floors", []):
            m = re.search(r"(\d+)", str(f.get("label") or ""))
            index = int(m.group(1)) if m else None
            if index is not None and f.get("id"):
                self.floor_id[index] = f["id"]
            for r in f.get("rooms", []):
                self.rooms.append(r)
                self.floor_of[r["id"]] = index
        self.by_id = {r["id"]: r for r in self.rooms}
        self.objects = {o["id"]: o for r in self.rooms if isinstance(r.get("objects"), list) for o in r["objects"]}

    # -- rooms --------------------------------------------------------------------------------
    def names(self, room: dict, rtype: str) -> bool:
        """Whether the room's label, or its description where shown, names `rtype`."""
        return room.get("label") == rtype or rtype in types_named(room.get("description") or "")

    def matching_rooms(self, rtype: str | None, floor: int | None) -> list[dict]:
        return [r for r in self.rooms if (floor is None or self.floor_of[r["id"]] == floor)
                and (rtype is None or self.names(r, rtype))]

    def association(self, room: dict, categories: tuple[str, ...]) -> float:
        """How likely the room holds one of `categories`: by its label and, where a description is
        shown, by every room type the description names (a bedroom that also serves as storage)."""
        types = set(types_named(room.get("description") or ""))
        if room.get("label"):
            types.add(room["label"])
        if not types:
            return 0.2  # a room it knows nothing about: worth a look before the unlikely ones
        # The rooms the knowledge names for an object; "_", every other type, is no association.
        return max(OBJECTS.get(c, {}).get(t, 0.0) for c in categories for t in types) if categories else 0.0

    # -- objects ------------------------------------------------------------------------------
    def _support_is(self, o: dict, rel: str, support: str) -> bool:
        s = self.objects.get(o.get(rel) or "")
        return s is not None and s.get("label") == support

    def score(self, o: dict) -> float:
        """How well an object fits the intent: > 0 a match (higher better), 0 no match."""
        it = self.intent
        label = o.get("label")
        desc = (o.get("description") or "").lower()
        affs = [a.lower() for a in o.get("affordances") or []]
        shown = bool(desc or affs or o.get("state") or o.get("attributes"))
        if it.kind in ("affordance", "need"):
            words, known = ((it.affordance,), AFFORDS.get(it.affordance, ())) if it.kind == "affordance" \
                else it.need[1:3]
            guess = 1.0 - 0.1 * known.index(label) if label in known else 0.0
            if not shown:
                return guess
            if it.kind == "affordance":
                said = it.affordance in affs if affs else it.affordance in desc
            else:
                said = any(w in a for w in words for a in (affs or [desc]))
            # What the graph says wins; where it is silent or vague the model still knows what a
            # microwave is for, but trusts that less.
            return 2.0 if said else 0.5 * guess
        if label != it.category:
            return 0.0
        if it.relation and not self._support_is(o, *it.relation):
            return 0.0
        score = 1.0
        if shown:
            said = " ".join(o.get("attributes") or []).lower() + " " + desc
            if it.color:
                if re.search(rf"(?<![a-z]){re.escape(it.color)}(?![a-z])", said):
                    score = 2.0
                elif any(re.search(rf"(?<![a-z]){re.escape(c)}(?![a-z])", said) for c in _COLOURS):
                    return 0.0  # another colour: not this one
            if it.state:
                state = (o.get("state") or "").lower()
                if state == it.state.lower() or it.state.lower() in desc:
                    score = 2.0
                elif state:
                    return 0.0
        return score

    def classes(self) -> tuple[str, ...]:
        it = self.intent
        if it.kind == "affordance":
            return AFFORDS.get(it.affordance, ())
        if it.kind == "need":
            return it.need[2]
        return (it.category,) if it.category else ()

    def ranked(self, matches: list[dict]) -> list[str]:
        """Matches best first; equally good ones in the order the model happens to consider them."""
        order = self.rng.permutation(len(matches))
        ids = [matches[i]["id"] for i in order]
        ids.sort(key=lambda i: -self.score(self.objects[i]))
        if len(ids) > 1 and self.rng.random() < self.slip:
            ids[0], ids[1] = ids[1], ids[0]
        return ids

    # -- the step -----------------------------------------------------------------------------
    def act(self, steps_left: int) -> dict:
        it = self.intent
        if it.kind == "path":
            return self.route()
        if it.kind == "room":
            rooms = self.matching_rooms(it.room_type, it.floor) if it.room_type else []
            return {"action": "answer", "nodes": [r["id"] for r in rooms]}
        if it.kind == "count":
            return self.count(steps_left)
        if it.kind == "unknown":
            return {"action": "answer", "nodes": []}
        return self.find(steps_left)

    def scope(self) -> list[dict]:
        it = self.intent
        if it.room_type:
            named = self.matching_rooms(it.room_type, it.floor)
            if named:
                return named
        return self.matching_rooms(None, it.floor)

    def find(self, steps_left: int) -> dict:
        scope = self.scope()
        cats = self.classes()
        matches = [o for r in scope if isinstance(r.get("objects"), list) for o in r["objects"] if self.score(o) > 0]
        todo = [r for r in scope if not isinstance(r.get("objects"), list)]
        todo.sort(key=lambda r: (-self.association(r, cats), self.rooms.index(r)))
        # Only guesses against what the graph says: look on while there are likely rooms and steps.
        unsure = matches and max(self.score(o) for o in matches) < 1.0
        if matches and not (unsure and todo and steps_left > 2 and self.association(todo[0], cats) > 0):
            return {"action": "answer", "nodes": self.ranked(matches)}
        if self.intent.kind == "need" and self.intent.need[3] and (not todo or steps_left <= 1):
            rooms = self.matching_rooms(self.intent.need[3], None)
            if rooms:
                return {"action": "answer", "nodes": [rooms[0]["id"]]}
        if todo and steps_left > 1:
            return {"action": "expand", "node": todo[0]["id"]}
        return {"action": "answer", "nodes": []}

    def count(self, steps_left: int) -> dict:
        it = self.intent
        scope = self.rooms if it.home else self.scope()
        todo = [r for r in scope if not isinstance(r.get("objects"), list)]
        if todo and steps_left > 1:
            floors = sorted({self.floor_of[r["id"]] for r in todo}, key=lambda f: (f is None, f))
            # A whole floor at once when the question is about more than one room of it.
            if len(todo) > 1 and floors[0] is not None and floors[0] in self.floor_id:
                return {"action": "expand", "node": self.floor_id[floors[0]]}
            return {"action": "expand", "node": todo[0]["id"]}
        found = [o["id"] for r in scope if isinstance(r.get("objects"), list) for o in r["objects"]
                 if o.get("label") == it.category]
        return {"action": "answer", "count": len(found), "nodes": found}

    def route(self) -> dict:
        it = self.intent
        starts = self.matching_rooms(*it.start) if it.start[0] else []
        goals = {r["id"] for r in self.matching_rooms(*it.goal)} if it.goal[0] else set()
        if not starts or not goals:
            return {"action": "answer", "path": [r["id"] for r in starts[:1]] or ["R0"]}
        prev: dict[str, str | None] = {starts[0]["id"]: None}
        frontier = [starts[0]["id"]]
        while frontier:
            nxt = []
            for rid in frontier:
                for n in self.by_id[rid].get("adjacent", []):
                    if n in self.by_id and n not in prev:
                        prev[n] = rid
                        nxt.append(n)
            hit = next((g for g in sorted(goals) if g in prev), None)
            if hit:
                path = [hit]
                while prev[path[-1]] is not None:
                    path.append(prev[path[-1]])
                return {"action": "answer", "path": path[::-1]}
            frontier = nxt
        # No way through the rooms it can see: it names the two ends, as a model guesses.
        return {"action": "answer", "path": [starts[0]["id"], sorted(goals)[0]]}
