"""`prior`: a simulated LLM that answers from a posterior over room types, so that its agreement
over polling rounds means what a real model's does.

For every room type it knows (`knowledge.ROOM_TYPES`), the model weighs, like a person reasoning
about a home (`knowledge` holds what it knows, written by hand from common sense):

* how common the type is (`ROOM_BASE_RATE`);
* each object it recognises, for and against: ``P(object | type)`` for every type, so a toilet
  argues for a bathroom and against a kitchen, and a picture, found everywhere, hardly moves it
  (scaled by `PriorConfig.object_weight`, as clues in one room are not independent);
* the things a type is expected to hold (at least even odds) that the room lacks, softly
  (`absence_weight`: a bedroom without a bed is odd, but maps miss things), but for the structure
  an object list seldom names (`UNLISTED`: stairs);
* with the structure prompt, the room's area, shape, doors and openings, stairs, floor and what
  its neighbours look like (`structure_weight`, `neighbour_weight`).

It weighs rooms of two functions too (`TWO_FUNCTIONS`: a kitchen-diner holds what either holds),
and asked for one type it names either function of such a room, as a person would. These
log-probabilities make its posterior over the readings of the room (`HYPOTHESES`). At
temperature T it answers a type drawn with
probability proportional to ``posterior ** (1 / (temperature_scale * T))`` (temperature applied
to log-probabilities), so at the paper's 0.1 it samples its posterior, a little sharpened: a room
whose clues point one way gets the same answer in every round, and one it is unsure of splits its
votes about as often as it is unsure, so unanimous rooms are the ones it is right about.

Invalid votes, at rates a user can set from a recorded model (`rates.measure_rates`): a hedge
between its two best types when they are close (`hedge_rate`, `hedge_ratio`), a type it believes
in but the prompt does not offer (`off_list_rate`), a room type outside any home list
(`hallucination_rate`) and a malformed answer (`malformed_rate`). It words valid answers in the
many ways real models do. Profiles (`PROFILES`) simulate a weaker and a stronger model.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass, fields, replace
from functools import lru_cache

import numpy as np

from sg_pipeline.llm.port import ChatRequest, ChatResponse
from sg_pipeline.room_structure import RoomStructure
from simharness.errors import UsageError, did_you_mean
from simharness.llm.mocks import knowledge as kb
from simharness.llm.mocks.reading import ReadPrompt, read, request_rng, respond

KNOWLEDGE_VERSION = kb.KNOWLEDGE_VERSION
TYPES: tuple[str, ...] = kb.ROOM_TYPES

_SYNONYM = {"living_room": "lounge", "bathroom": "washroom", "home_office": "study", "corridor": "hallway",
            "exercise_room": "home gym", "utility_room": "laundry room", "television_room": "TV room",
            "lobby": "entrance hall", "staircase": "stairwell"}
_OUT_OF_SET = ("conference room", "attic", "basement", "balcony", "sunroom", "wine cellar", "library")
_MALFORMED = ("", "I'm not sure.", "Room type:", "{", "As an AI, I cannot see the room.", "###",
              "The answer depends on the context.")
_HEDGES = ("It could be either a {a} or a {b}.", "Either a {a} or a {b}.", "{A} or {b}, hard to say.",
           "Probably a {a}, but it might be a {b}.")
_OPERABLE = {"cup", "bowl", "bottle", "book", "laptop", "remote", "cell phone", "vase", "backpack", "handbag",
             "teddy bear", "sports ball", "umbrella", "scissors", "toothbrush", "hair drier", "wine glass",
             "banana", "apple", "orange", "cake", "keyboard", "mouse", "potted plant", "suitcase", "box",
             "tennis racket", "baseball bat", "skateboard", "toaster"}
#: A type's absence term counts the objects it expects at least this likely.
_EXPECTED = 0.5


@dataclass(frozen=True)
class PriorConfig:
    """Settings of the `prior` mock.

    Attributes
    ----------
    hallucination_rate : float
        Share of answers naming a room type outside any home list ("attic"), in [0, 1].
    malformed_rate : float
        Share of malformed answers (empty, evasive, broken JSON), in [0, 1].
    hedge_rate : float
        Share of answers that hedge between the two best types when they are close, in [0, 1].
    hedge_ratio : float
        The second type's probability, relative to the first's, from which the model may hedge.
    off_list_rate : float
        Share of answers naming the type the model believes in when the prompt does not offer it
        (else it picks among the offered ones), in [0, 1].
    temperature_scale : float
        Answers are drawn from ``posterior ** (1 / (temperature_scale * T))`` at temperature T:
        at the paper's T = 0.1 the default 7 samples the posterior a little sharpened, as a model
        at a low temperature is more decisive than its doubts (10 samples it as it is).
    object_weight : float
        Weight of each object's log-likelihood (below 1: clues of one room are not independent).
    absence_weight : float
        Weight of the expected objects a room lacks (0: absence says nothing).
    structure_weight : float
        Weight of the structure cues (area, shape, doors, openings, stairs, floor).
    neighbour_weight : float
        Weight of what the neighbouring rooms look like.
    knowledge_blur : float
        Share by which every object's probabilities are pulled towards their mean over the types,
        in [0, 1): a model that knows homes less well.
    """

    hallucination_rate: float = 0.005
    malformed_rate: float = 0.005
    hedge_rate: float = 0.3
    hedge_ratio: float = 0.6
    off_list_rate: float = 0.6
    temperature_scale: float = 7.0
    object_weight: float = 0.8
    absence_weight: float = 0.5
    structure_weight: float = 1.0
    neighbour_weight: float = 0.5
    knowledge_blur: float = 0.0

    def __post_init__(self) -> None:
        for name in ("hallucination_rate", "malformed_rate", "hedge_rate", "hedge_ratio", "off_list_rate"):
            v = getattr(self, name)
            if not 0.0 <= v <= 1.0:
                raise UsageError(f"prior mock {name} = {v!r}: must be in [0, 1]")
        for name in ("temperature_scale", "object_weight"):
            if not getattr(self, name) > 0:
                raise UsageError(f"prior mock {name} = {getattr(self, name)!r}: must be > 0")
        for name in ("absence_weight", "structure_weight", "neighbour_weight"):
            if not getattr(self, name) >= 0:
                raise UsageError(f"prior mock {name} = {getattr(self, name)!r}: must be >= 0")
        if not 0.0 <= self.knowledge_blur < 1.0:
            raise UsageError(f"prior mock knowledge_blur = {self.knowledge_blur!r}: must be in [0, 1)")


#: Profiles by name (``--llm prior:NAME``), named after the model each simulates.
PROFILES: dict[str, PriorConfig] = {
    "default": PriorConfig(),
    # A small, fast model: it knows homes more vaguely, weighs clues less, slips more often.
    "weak": PriorConfig(hallucination_rate=0.03, malformed_rate=0.03, hedge_rate=0.4, object_weight=0.5,
                        absence_weight=0.2, structure_weight=0.5, neighbour_weight=0.2, knowledge_blur=0.4),
    # A large model: sharper use of every clue, almost no format slips.
    "strong": PriorConfig(hallucination_rate=0.003, malformed_rate=0.003, hedge_rate=0.2, object_weight=1.0,
                          absence_weight=0.6, structure_weight=1.2, neighbour_weight=0.6),
}


#: What the model considers a room may be: one type, or two functions in one room.
HYPOTHESES: tuple[tuple[str, ...], ...] = tuple((t,) for t in TYPES) + tuple(kb.TWO_FUNCTIONS)
#: (h, t) float64: the share of each hypothesis's answers that name each type (a room of two
#: functions is named as either).
_NAMES = np.array([[h.count(t) / len(h) for t in TYPES] for h in HYPOTHESES])


@dataclass(frozen=True)
class _Tables:
    """The knowledge as arrays over `HYPOTHESES`: log P(object | h) and log P(no such object | h)
    per category, each hypothesis's summed absence term over the objects it expects, and its log
    base rate."""

    index: dict[str, int]
    present: np.ndarray  # (c, h) float64
    absent: np.ndarray  # (c, h) float64, 0 where h does not expect the object
    absent_total: np.ndarray  # (h,) float64
    base: np.ndarray  # (h,) float64


@lru_cache(maxsize=8)
def _tables(blur: float) -> _Tables:
    names = sorted(kb.OBJECTS)
    single = np.array([[kb.value(kb.OBJECTS[c], t) for t in TYPES] for c in names], np.float64)
    single = (1 - blur) * single + blur * single.mean(axis=1, keepdims=True)
    col = {t: i for i, t in enumerate(TYPES)}
    # A room of two functions holds an object where either function would.
    p = np.column_stack([1 - np.prod([1 - single[:, col[t]] for t in h], axis=0) for h in HYPOTHESES])
    expected = (p >= _EXPECTED) & ~np.isin(names, sorted(kb.UNLISTED))[:, None]
    absent = np.where(expected, np.log1p(-np.minimum(p, 0.999)), 0.0)
    two = sum(kb.TWO_FUNCTIONS.values())
    base = np.log([kb.ROOM_BASE_RATE[h[0]] * (1 - two) if len(h) == 1 else kb.TWO_FUNCTIONS[h] for h in HYPOTHESES])
    return _Tables({c: i for i, c in enumerate(names)}, np.log(p), absent, absent.sum(axis=0), base)


def _cue(table: dict) -> np.ndarray:
    """(h, bins) float64, or (h,) for a yes/no cue: a structure cue's probabilities for each of
    `HYPOTHESES`, the mean of its types' (a room of two functions is like either)."""
    return np.array([np.mean([np.asarray(kb.value(table, t), np.float64) for t in h], axis=0) for h in HYPOTHESES])


def _binned(table: dict) -> np.ndarray:
    """(h, bins) float64: log of a binned cue's probabilities, blended with an even spread (`CUE_FLOOR`)."""
    v = _cue(table)
    return np.log((1 - kb.CUE_FLOOR) * v + kb.CUE_FLOOR / v.shape[1])


def _area(h: tuple[str, ...]) -> tuple[float, float]:
    """Median area (m^2) and log-spread of hypothesis `h`."""
    if len(h) == 1:
        return kb.AREA[h[0]]
    (ma, sa), (mb, sb) = kb.AREA[h[0]], kb.AREA[h[1]]
    return math.sqrt(ma * mb) * kb.TWO_FUNCTIONS_AREA, max(sa, sb)


_AREA = np.array([_area(h) for h in HYPOTHESES])  # (h, 2): median m^2, log-spread
_ELONGATION, _WIDTH, _CONNECTIONS = _binned(kb.ELONGATION), _binned(kb.WIDTH), _binned(kb.CONNECTIONS)
_OPENINGS, _GROUND = _cue(kb.OPENINGS), _cue(kb.GROUND_FLOOR)
_STAIRS = _cue(kb.STAIRS) * (1 - kb.STAIRS_MISSED)


def _bin(x: float, edges: Sequence[float]) -> int:
    return int(np.searchsorted(np.asarray(edges), x, side="right"))


def structure_log_likelihood(s: RoomStructure) -> np.ndarray:
    """(h,) float64: log P(the room's structure cues | h) over `HYPOTHESES`, neighbours aside."""
    out = _CONNECTIONS[:, min(s.doors + s.openings, 4)] + np.log(_OPENINGS if s.openings else 1 - _OPENINGS)
    if s.area > 0:
        z = (math.log(s.area) - np.log(_AREA[:, 0])) / _AREA[:, 1]
        out = out - 0.5 * z * z - np.log(_AREA[:, 1])
        out = out + _ELONGATION[:, _bin(s.elongation, kb.ELONGATION_BINS)] + _WIDTH[:, _bin(s.width, kb.WIDTH_BINS)]
    if s.stairs is not None:
        out = out + np.log(_STAIRS if s.stairs else 1 - _STAIRS)
    if s.floors > 1:
        out = out + np.log(_GROUND if s.floor == 0 else 1 - _GROUND)
    return out


def _softmax(logits: np.ndarray) -> np.ndarray:
    w = np.exp(logits - logits.max())
    return w / w.sum()


class PriorLLM:
    """The `prior` mock (see the module docstring)."""

    model = "simharness-prior"

    def __init__(self, config: PriorConfig = PriorConfig()) -> None:
        self.config = config
        self._tables = _tables(config.knowledge_blur)
        # Polling asks the same room L times: its posterior is worked out once.
        self._posterior = lru_cache(maxsize=4096)(self._compute_posterior)
        self._tempered_cached = lru_cache(maxsize=4096)(self._compute_tempered)

    @property
    def name(self) -> str:
        c = self.config
        settings = ",".join(f"{f.name}={getattr(c, f.name):g}" for f in fields(c))
        return f"mock:prior@{KNOWLEDGE_VERSION}({settings})"

    def hypotheses(self, objects: Iterable[str],
                   structure: RoomStructure | None = None) -> dict[tuple[str, ...], float]:
        """Posterior probability of each of `HYPOTHESES` given a room's objects (and structure cues)."""
        p = self._posterior(tuple(sorted(set(objects))), structure)
        return {h: float(v) for h, v in zip(HYPOTHESES, p)}

    def log_posterior(self, objects: Iterable[str], structure: RoomStructure | None = None) -> dict[str, float]:
        """Log-probability of answering each of `TYPES` when sampling the posterior itself (a room
        of two functions named as either)."""
        p = self._posterior(tuple(sorted(set(objects))), structure) @ _NAMES
        with np.errstate(divide="ignore"):
            return {t: float(v) for t, v in zip(TYPES, np.log(p))}

    def _object_evidence(self, objects: tuple[str, ...]) -> np.ndarray:
        k = self._tables
        rows = [k.index[c] for c in objects if c in k.index]
        c = self.config
        present = k.present[rows].sum(axis=0) - c.absence_weight * k.absent[rows].sum(axis=0)
        return k.base + c.object_weight * present + c.absence_weight * k.absent_total

    def _compute_posterior(self, objects: tuple[str, ...], structure: RoomStructure | None) -> np.ndarray:
        logits = self._object_evidence(objects)
        if structure is not None:
            c = self.config
            logits = logits + c.structure_weight * structure_log_likelihood(structure)
            for nbr in structure.neighbours:
                looks = _softmax(self._object_evidence(nbr)) @ _NAMES
                if looks.max() >= 0.5:
                    u = TYPES[int(looks.argmax())]
                    ratio = [np.mean([math.log(kb.NEXT_TO.get(t, {}).get(u, 1.0)) for t in h]) for h in HYPOTHESES]
                    logits = logits + c.neighbour_weight * np.asarray(ratio)
        return _softmax(logits)

    def _tempered(self, objects: Iterable[str], structure: RoomStructure | None, temperature: float) -> np.ndarray:
        """(h,) float64: the probability of the model settling on each hypothesis at `temperature`."""
        return self._tempered_cached(tuple(sorted(set(objects))), structure, float(temperature))

    def _compute_tempered(self, objects: tuple[str, ...], structure: RoomStructure | None,
                          temperature: float) -> np.ndarray:
        p = self._posterior(objects, structure)
        if temperature <= 1e-6:
            w = np.zeros(len(p))
            w[int(np.argmax(p))] = 1.0  # a tie goes to the first
            return w
        with np.errstate(divide="ignore"):
            return _softmax(np.log(p) / (self.config.temperature_scale * temperature))

    def distribution(self, objects: Iterable[str], labels: Sequence[str], temperature: float,
                     structure: RoomStructure | None = None) -> dict[str, float]:
        """Probability of answering each of `labels` at `temperature` (argmax at 0), among them only."""
        named = dict(zip(TYPES, self._tempered(objects, structure, temperature) @ _NAMES))
        w = np.array([named.get(x, 0.0) for x in labels])
        if w.sum() <= 0:
            return {x: 1.0 / len(labels) for x in labels}
        return {x: float(v) for x, v in zip(labels, w / w.sum())}

    def close_call(self, p: ReadPrompt, temperature: float) -> bool:
        """Whether the model's two best types for the room of prompt `p` are close enough for it to
        hedge (the second at least `hedge_ratio` of the first)."""
        free = self.distribution(p.objects, TYPES, temperature, p.structure)
        first, second = sorted(free.values(), reverse=True)[:2]
        return second >= self.config.hedge_ratio * first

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
        if rng.random() < c.hallucination_rate:
            return _word(str(rng.choice(_OUT_OF_SET)), rng)
        labels = p.labels or TYPES
        # The model forms its own view over every type it knows; close calls it may hedge.
        free = self.distribution(p.objects, TYPES, temperature, p.structure)
        ranked = sorted(free, key=lambda t: (-free[t], t))
        if self.close_call(p, temperature) and rng.random() < c.hedge_rate:
            a, b = (ranked[0], ranked[1]) if rng.random() < 0.5 else (ranked[1], ranked[0])
            h = str(rng.choice(_HEDGES))
            return h.format(a=_human(a), b=_human(b), A=_human(a).capitalize())
        # It settles on a reading of the room; one of two functions it names as either.
        h = HYPOTHESES[int(rng.choice(len(HYPOTHESES), p=self._tempered(p.objects, p.structure, temperature)))]
        own = h[int(rng.integers(len(h)))]
        if own in labels or rng.random() < c.off_list_rate:
            return _word(own, rng)
        dist = self.distribution(p.objects, labels, temperature, p.structure)
        return _word(labels[int(rng.choice(len(labels), p=[dist[x] for x in labels]))], rng)

    def _describe_room(self, p: ReadPrompt) -> str:
        post = self.hypotheses(p.objects, p.structure)
        top = max(post, key=lambda h: (post[h], h))
        things = ", ".join(sorted(p.objects)) or "nothing in particular"
        if len(top) == 2:
            return f"A room with {things} that serves both as a {_human(top[0])} and as a {_human(top[1])}."
        return f"A {_human(top[0])} with {things}."


def profile(name: str, **overrides: float | None) -> PriorConfig:
    """The config of profile `name` with every override that is not None."""
    if name not in PROFILES:
        raise UsageError(f"unknown prior mock profile {name!r}.{did_you_mean(name, PROFILES)} "
                         f"Known: {', '.join(PROFILES)}")
    given = {k: v for k, v in overrides.items() if v is not None}
    unknown = sorted(set(given) - set(asdict(PROFILES[name])))
    if unknown:
        raise UsageError(f"prior mock settings {unknown} do not exist")
    return replace(PROFILES[name], **given)


def _human(label: str) -> str:
    return label.replace("_", " ")


def _word(label: str, rng: np.random.Generator) -> str:
    """One of the ways models phrase a one-label answer."""
    human = _human(label)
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
