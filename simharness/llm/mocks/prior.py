"""`prior`: a simulated LLM with its own common-sense knowledge of which objects point to which room.

Its knowledge (`KNOWLEDGE`) is written from what people know about homes, independently of the
generator's sampling tables, so its accuracy on generated apartments is a measurement, not a
tautology. It reads the object list from the prompt and scores every room type by the evidence of
the objects it recognises (the sum of their association with the type, as a model weighs clues),
and samples its answer at temperature T from ``softmax(score / (temperature_scale * T))``: rooms
whose clues point one way get the same answer every round, ambiguous ones (a bedroom with a desk
and a laptop) split their votes, as an LLM's do.
It also hallucinates labels outside the allowed set and gives malformed answers at configured
rates, and words its answers in the many ways real models do.
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass

import numpy as np

from sg_pipeline.llm.port import ChatRequest, ChatResponse
from simharness.errors import UsageError
from simharness.llm.mocks.reading import ReadPrompt, read, request_rng, respond

KNOWLEDGE_VERSION = 1

#: How strongly an object suggests a room type (about P(object in room | type)). Unlisted pairs: 0.
KNOWLEDGE: dict[str, dict[str, float]] = {
    "toilet": {"bathroom": 0.95},
    "bathtub": {"bathroom": 0.9},
    "toothbrush": {"bathroom": 0.8},
    "hair drier": {"bathroom": 0.6, "bedroom": 0.25},
    "sink": {"bathroom": 0.85, "kitchen": 0.6, "utility_room": 0.45},
    "bed": {"bedroom": 0.95, "childs_room": 0.85},
    "nightstand": {"bedroom": 0.7, "childs_room": 0.35},
    "wardrobe": {"bedroom": 0.6, "childs_room": 0.35, "closet": 0.3},
    "refrigerator": {"kitchen": 0.9, "pantry_room": 0.15, "garage": 0.1, "utility_room": 0.1},
    "oven": {"kitchen": 0.9},
    "microwave": {"kitchen": 0.8, "pantry_room": 0.15},
    "toaster": {"kitchen": 0.7},
    "counter": {"kitchen": 0.85, "utility_room": 0.2, "pantry_room": 0.15},
    "dining table": {"dining_room": 0.9, "kitchen": 0.4, "living_room": 0.15},
    "chair": {"dining_room": 0.85, "home_office": 0.7, "kitchen": 0.4, "living_room": 0.35, "lobby": 0.3,
              "childs_room": 0.3, "playroom": 0.3, "bedroom": 0.25, "television_room": 0.25},
    "couch": {"living_room": 0.9, "television_room": 0.6, "lobby": 0.3, "playroom": 0.2},
    "coffee table": {"living_room": 0.7, "television_room": 0.5, "lobby": 0.2},
    "tv": {"television_room": 0.75, "living_room": 0.65, "bedroom": 0.2, "exercise_room": 0.2, "playroom": 0.15},
    "tv stand": {"television_room": 0.7, "living_room": 0.5},
    "remote": {"television_room": 0.55, "living_room": 0.5, "bedroom": 0.1},
    "desk": {"home_office": 0.9, "childs_room": 0.4, "bedroom": 0.2},
    "laptop": {"home_office": 0.7, "bedroom": 0.25, "living_room": 0.15},
    "keyboard": {"home_office": 0.85},
    "mouse": {"home_office": 0.8},
    "bookshelf": {"home_office": 0.55, "living_room": 0.4, "childs_room": 0.3, "playroom": 0.2},
    "book": {"home_office": 0.5, "living_room": 0.4, "bedroom": 0.4, "childs_room": 0.4, "playroom": 0.2},
    "teddy bear": {"childs_room": 0.8, "playroom": 0.8, "bedroom": 0.1},
    "sports ball": {"playroom": 0.6, "exercise_room": 0.5, "childs_room": 0.4, "garage": 0.3},
    "skateboard": {"garage": 0.4, "childs_room": 0.35, "playroom": 0.3},
    "treadmill": {"exercise_room": 0.95},
    "bench": {"exercise_room": 0.5, "lobby": 0.5, "corridor": 0.2, "garage": 0.1},
    "tennis racket": {"exercise_room": 0.5, "storage_room": 0.3, "garage": 0.3},
    "baseball bat": {"exercise_room": 0.4, "garage": 0.3, "storage_room": 0.3},
    "bicycle": {"garage": 0.7, "storage_room": 0.4, "exercise_room": 0.3},
    "car": {"garage": 0.99},
    "motorcycle": {"garage": 0.95},
    "shelf": {"storage_room": 0.7, "pantry_room": 0.7, "garage": 0.5, "utility_room": 0.4, "closet": 0.3},
    "box": {"storage_room": 0.8, "garage": 0.5, "closet": 0.3, "empty_room": 0.3},
    "washing machine": {"utility_room": 0.95, "bathroom": 0.15},
    "suitcase": {"closet": 0.6, "storage_room": 0.5, "bedroom": 0.3},
    "backpack": {"closet": 0.4, "childs_room": 0.4, "bedroom": 0.3, "lobby": 0.2, "corridor": 0.1},
    "handbag": {"closet": 0.4, "bedroom": 0.4, "lobby": 0.2},
    "umbrella": {"lobby": 0.5, "corridor": 0.4, "closet": 0.4, "storage_room": 0.2},
    "potted plant": {"living_room": 0.5, "lobby": 0.5, "dining_room": 0.3, "corridor": 0.3, "home_office": 0.2,
                     "bedroom": 0.15, "kitchen": 0.15, "staircase": 0.15},
    "clock": {"living_room": 0.3, "kitchen": 0.3, "lobby": 0.3, "corridor": 0.2, "bedroom": 0.2,
              "dining_room": 0.2, "staircase": 0.1},
    "vase": {"living_room": 0.4, "dining_room": 0.4, "lobby": 0.3},
    "bowl": {"kitchen": 0.6, "dining_room": 0.6, "pantry_room": 0.3},
    "cup": {"kitchen": 0.6, "dining_room": 0.5, "home_office": 0.2, "living_room": 0.2, "bathroom": 0.1},
    "bottle": {"kitchen": 0.5, "pantry_room": 0.5, "dining_room": 0.3, "bathroom": 0.3, "utility_room": 0.3,
               "exercise_room": 0.25},
    "wine glass": {"dining_room": 0.7, "kitchen": 0.4},
    "banana": {"kitchen": 0.6, "pantry_room": 0.5, "dining_room": 0.3},
    "apple": {"kitchen": 0.6, "pantry_room": 0.5, "dining_room": 0.3},
    "orange": {"kitchen": 0.6, "pantry_room": 0.5, "dining_room": 0.3},
    "cake": {"dining_room": 0.5, "kitchen": 0.5},
    "cell phone": {"bedroom": 0.3, "home_office": 0.3, "living_room": 0.3},
    "scissors": {"home_office": 0.4, "kitchen": 0.3},
    "cabinet": {"kitchen": 0.4, "bathroom": 0.3, "dining_room": 0.3, "utility_room": 0.3, "storage_room": 0.3,
                "home_office": 0.2},
}

CLUES = 3  # objects that decide a room type

#: How often a home has each room type (a mild prior; the objects decide).
ROOM_PRIOR: dict[str, float] = {
    "bathroom": 1.5, "bedroom": 1.5, "kitchen": 1.2, "living_room": 1.2, "corridor": 1.0, "dining_room": 1.0,
    "closet": 0.8, "home_office": 0.8, "staircase": 0.8, "storage_room": 0.7, "childs_room": 0.6,
    "television_room": 0.6, "utility_room": 0.6, "lobby": 0.5, "garage": 0.5, "playroom": 0.5, "pantry_room": 0.5,
    "exercise_room": 0.4, "empty_room": 0.4,
}

_SYNONYM = {"living_room": "lounge", "bathroom": "washroom", "home_office": "study", "corridor": "hallway",
            "exercise_room": "home gym", "utility_room": "laundry room", "television_room": "TV room"}
_OUT_OF_SET = ("conference room", "attic", "basement", "balcony", "sunroom", "wine cellar", "library")
_MALFORMED = ("", "I'm not sure.", "Room type:", "{", "As an AI, I cannot see the room.", "###",
              "The answer depends on the context.")
_OPERABLE = {"cup", "bowl", "bottle", "book", "laptop", "remote", "cell phone", "vase", "backpack", "handbag",
             "teddy bear", "sports ball", "umbrella", "scissors", "toothbrush", "hair drier", "wine glass",
             "banana", "apple", "orange", "cake", "keyboard", "mouse", "potted plant", "suitcase", "box",
             "tennis racket", "baseball bat", "skateboard", "toaster"}


@dataclass(frozen=True)
class PriorConfig:
    """Settings of the `prior` mock.

    Attributes
    ----------
    hallucination_rate : float
        Probability that an answer names a room type outside the allowed set, in [0, 1].
    malformed_rate : float
        Probability that an answer is malformed (empty, evasive, broken JSON), in [0, 1].
    temperature_scale : float
        At temperature T answers are drawn from ``softmax(relative score / (temperature_scale * T))``;
        0.7 makes a temperature-0.1 model about as consistent across rounds as the paper's LLMs.
    off_list_rate : float
        Probability that the model names the room type it believes in even when the prompt does
        not offer it, in [0, 1].
    hedge_rate : float
        Probability of hedging between the two best types when their evidence is comparable.
    hedge_ratio : float
        Evidence of the second type, relative to the first, from which the model may hedge.
    """

    hallucination_rate: float = 0.02
    malformed_rate: float = 0.02
    temperature_scale: float = 0.7
    off_list_rate: float = 0.6
    hedge_rate: float = 0.3
    hedge_ratio: float = 0.75

    def __post_init__(self) -> None:
        for name in ("hallucination_rate", "malformed_rate", "off_list_rate", "hedge_rate", "hedge_ratio"):
            v = getattr(self, name)
            if not 0.0 <= v <= 1.0:
                raise UsageError(f"prior mock {name} = {v!r}: must be in [0, 1]")
        if self.temperature_scale <= 0:
            raise UsageError(f"prior mock temperature_scale = {self.temperature_scale!r}: must be > 0")


class PriorLLM:
    """The `prior` mock (see the module docstring)."""

    model = "simharness-prior"

    def __init__(self, config: PriorConfig = PriorConfig()) -> None:
        self.config = config

    @property
    def name(self) -> str:
        c = self.config
        return (f"mock:prior@{KNOWLEDGE_VERSION}(h={c.hallucination_rate:g},m={c.malformed_rate:g},"
                f"t={c.temperature_scale:g},o={c.off_list_rate:g},e={c.hedge_rate:g}/{c.hedge_ratio:g})")

    @staticmethod
    def scores(objects, labels) -> dict[str, float]:
        """Evidence for each of `labels`: the sum of its `CLUES` most telling objects present.

        Like a person, the model decides from a few strong clues (a toilet, a bed), not from how
        many cups there are, so a room with the furniture of two functions reads as both.
        """
        out = {}
        for label in labels:
            strengths = sorted((KNOWLEDGE.get(cat, {}).get(label, 0.0) for cat in set(objects)), reverse=True)
            out[label] = 0.05 * math.log(ROOM_PRIOR.get(label, 0.5)) + sum(strengths[:CLUES])
        return out

    def distribution(self, objects, labels, temperature: float) -> dict[str, float]:
        """Probability of answering each of `labels` at `temperature` (argmax at 0).

        Scores are taken relative to the best one: a model hesitates between two types when
        their evidence is comparable, however much of it there is.
        """
        s = self.scores(objects, labels)
        top = max(s.values())
        rel = {k: v / top for k, v in s.items()} if top > 0 else s
        if temperature <= 1e-6:
            best = max(sorted(rel), key=lambda k: rel[k])
            return {k: float(k == best) for k in rel}
        best = max(rel.values())
        w = {k: math.exp((v - best) / (self.config.temperature_scale * temperature)) for k, v in rel.items()}
        z = sum(w.values())
        return {k: v / z for k, v in w.items()}

    def chat(self, request: ChatRequest) -> ChatResponse:
        rng = request_rng(request, self.name)
        p = read(request.prompt)
        if p.task in ("classify", "vote"):
            text = self._choose(p, request.temperature, rng)
        elif p.task == "describe_room":
            text = self._describe_room(p)
        elif p.task == "describe_object":
            text = _describe_object(p)
        elif p.task == "summarise_object":
            text = _summarise_object(p)
        elif p.task == "describe_floor":
            text = _describe_floor(p)
        else:
            text = "I can help with questions about rooms and objects in a home."
        return respond(text, request, self.model)

    def _choose(self, p: ReadPrompt, temperature: float, rng: np.random.Generator) -> str:
        c = self.config
        if rng.random() < c.malformed_rate:
            return str(rng.choice(_MALFORMED))
        labels = p.labels or tuple(ROOM_PRIOR)
        if rng.random() < c.hallucination_rate:
            return _word(str(rng.choice(_OUT_OF_SET)), rng)
        # The model first forms its own view over every room type; when that type is not on
        # offer it often names it anyway (an invalid vote), else it settles for an allowed one.
        free = self.distribution(p.objects, tuple(ROOM_PRIOR), temperature)
        names = sorted(free)
        own = names[int(rng.choice(len(names), p=np.array([free[n] for n in names])))]
        rel = self.scores(p.objects, tuple(ROOM_PRIOR))
        ranked = sorted(rel, key=lambda k: (-rel[k], k))
        if rel[ranked[0]] > 0 and rel[ranked[1]] >= c.hedge_ratio * rel[ranked[0]] and rng.random() < c.hedge_rate:
            # Two functions in one room: the model hedges, naming both in either order.
            a, b = ranked[:2] if rng.random() < 0.5 else ranked[1::-1]
            return f"It could be either a {a.replace('_', ' ')} or a {b.replace('_', ' ')}."
        if own in labels:
            return _word(own, rng)
        if rng.random() < c.off_list_rate:
            return _word(own, rng)
        dist = self.distribution(p.objects, labels, temperature)
        names = sorted(dist)
        probs = np.array([dist[n] for n in names])
        return _word(names[int(rng.choice(len(names), p=probs / probs.sum()))], rng)

    def _describe_room(self, p: ReadPrompt) -> str:
        s = self.scores(p.objects, tuple(ROOM_PRIOR))
        top = sorted(s.items(), key=lambda kv: (-kv[1], kv[0]))[:2]
        things = ", ".join(sorted(p.objects)) or "nothing in particular"
        if len(top) > 1 and top[1][1] > 0.6 * top[0][1] > 0:
            return (f"A room with {things} that serves both as a {top[0][0].replace('_', ' ')} "
                    f"and as a {top[1][0].replace('_', ' ')}.")
        return f"A {top[0][0].replace('_', ' ')} with {things}."


def _word(label: str, rng: np.random.Generator) -> str:
    """One of the ways models phrase a one-label answer."""
    human = label.replace("_", " ")
    style = int(rng.integers(10))
    if style == 0:
        return human.title() + "."
    if style == 1:
        return f"The room is most likely a {human}."
    if style == 2:
        return f"**{human.title()}**"
    if style == 3:
        return json.dumps({"room_type": human})
    if style == 4 and label in _SYNONYM:
        return _SYNONYM[label]
    if style == 5:
        return "_".join(w.capitalize() for w in label.split("_"))
    if style == 6:
        return f'"{human}"'
    return human


def _describe_floor(p: ReadPrompt) -> str:
    # The rooms' line only: the instruction that follows it in the prompt is not the floor's content.
    m = re.search(r"has these rooms: (.*?)\.?$", p.text, re.M)
    rooms = m.group(1).strip() if m else ""
    return f"A floor of the home with {rooms or 'rooms'}."


def _describe_object(p: ReadPrompt) -> str:
    label = p.subject or "object"
    nearby = p.text.split("Objects near it:", 1)[-1].split(".", 1)[0].strip() if "Objects near it:" in p.text else ""
    preds = [f"the {label} is near the {n.strip()}" for n in nearby.split(",") if n.strip() and n.strip() != "none"]
    return json.dumps({"state": "closed" if label in ("wardrobe", "cabinet", "refrigerator") else "normal",
                       "predicates": preds[:2], "affordances": ["pick up"] if label in _OPERABLE else ["use"],
                       "attributes": [label]})


def _summarise_object(p: ReadPrompt) -> str:
    label = p.subject or "object"
    preds: list[str] = []
    for line in p.text.splitlines():
        try:
            doc = json.loads(line.strip().lstrip("-").strip())
        except (json.JSONDecodeError, ValueError):
            continue
        if isinstance(doc, dict):
            preds += [x for x in doc.get("predicates", []) if isinstance(x, str) and x not in preds]
    return json.dumps({"state": "normal", "predicates": preds, "affordances": ["pick up"] if label in _OPERABLE
                       else ["use"], "attributes": [label], "operable": label in _OPERABLE})
