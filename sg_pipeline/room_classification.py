"""Room labels from their objects through an LLM: direct classification and polling.

Polling (the paper's method): given N typical labels, ask the LLM L times; the room gets label n
only if n won all L votes (or, as an option, at least k of them); otherwise it gets a concise
description instead, which downstream planners use where the label is empty. Every answer is
parsed leniently (`sg_pipeline.llm.parsing`); an answer naming no allowed label (or hedging
between two) is an invalid vote, and a call that failed for good is recorded as failed, never raised.

Two prompt variants (`CUES`): ``objects``, the paper's object list, and ``structure``, the same
list with what the map says of the room beside it (`sg_pipeline.room_structure`: area, shape,
doors and openings, stairs, floor, neighbours), for the rooms objects alone do not tell apart
(corridors, staircases, lobbies, closets).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace

import prompts
from sg_pipeline.errors import ConfigError, LLMError
from sg_pipeline.llm.batch import chat_many
from sg_pipeline.llm.parsing import parse_label
from sg_pipeline.llm.port import LLM, ChatRequest, ChatResponse, Message
from sg_pipeline.room_structure import RoomStructure, structure_text

#: The prompt variants: the object list alone, or with the room's structure cues.
CUES = ("objects", "structure")
#: Template names of direct classification and of polling, per prompt variant.
_TEMPLATES = {"objects": ("room_classify", "room_poll"),
              "structure": ("room_classify_structure", "room_poll_structure")}


@dataclass(frozen=True)
class RoomQuery:
    """A room as the LLM sees it.

    Attributes
    ----------
    key : str
        A name for the room shown in the prompt (a graph node id, ``"seed7/R3"``); carries no label.
    objects : tuple of str
        One category name per object instance in the room.
    structure : RoomStructure or None
        What the map says of the room; the ``structure`` prompt variant needs it.
    """

    key: str
    objects: tuple[str, ...]
    structure: RoomStructure | None = None


#: Most LLM requests any study or build keeps in flight at once.
MAX_CONCURRENCY = 256


@dataclass(frozen=True)
class PollingConfig:
    """How rooms are polled.

    Attributes
    ----------
    rounds : int
        L, the number of votes asked per room (the paper: 5).
    agreement : int or None
        k: a label needs at least k of the L votes; None means all L (the paper's rule).
    temperature : float
        Sampling temperature of every query (the paper: 0.1).
    seed : int
        Seed of the first round; round r sends ``seed + r``, so rounds are distinct requests.
    describe : bool
        Ask for a description of every room that polling left without a label.
    concurrency : int
        Requests in flight at once.
    """

    rounds: int = 5
    agreement: int | None = None
    temperature: float = 0.1
    seed: int = 0
    describe: bool = True
    concurrency: int = 8

    def __post_init__(self) -> None:
        if not 1 <= self.rounds <= 100:
            raise ConfigError(f"polling rounds = {self.rounds!r}: must be in [1, 100]")
        if self.agreement is not None and not 1 <= self.agreement <= self.rounds:
            raise ConfigError(f"polling agreement = {self.agreement!r}: must be in [1, rounds={self.rounds}]")
        if not 0.0 <= self.temperature <= 2.0:
            raise ConfigError(f"polling temperature = {self.temperature!r}: must be in [0, 2]")
        if not 1 <= self.concurrency <= MAX_CONCURRENCY:
            raise ConfigError(f"polling concurrency = {self.concurrency!r}: must be in [1, {MAX_CONCURRENCY}]")
        if self.seed < 0:
            raise ConfigError(f"polling seed = {self.seed!r}: must be >= 0")

    @property
    def k(self) -> int:
        return self.rounds if self.agreement is None else self.agreement


@dataclass(frozen=True)
class RoomLabel:
    """The outcome for one room.

    Attributes
    ----------
    label : str or None
        The label, or None when the votes did not agree (or every call failed).
    votes : dict
        Valid votes per label.
    invalid : int
        Answers that named no allowed label (hallucinated labels, malformed answers).
    failed : int
        Calls that failed for good (after the client's retries).
    answers : tuple of str
        The raw answers, in round order ("" for a failed call).
    description : str or None
        The LLM's description of a room left without a label.
    errors : tuple of str
        Messages of the failed calls.
    """

    key: str
    method: str
    label: str | None
    votes: dict[str, int] = field(default_factory=dict)
    invalid: int = 0
    failed: int = 0
    answers: tuple[str, ...] = ()
    description: str | None = None
    errors: tuple[str, ...] = ()

    def label_at(self, k: int) -> str | None:
        """The label under a k-of-L rule: the top label if it has at least k votes (ties: none)."""
        if not self.votes:
            return None
        ranked = sorted(self.votes.items(), key=lambda kv: (-kv[1], kv[0]))
        top, n = ranked[0]
        if n < k or (len(ranked) > 1 and ranked[1][1] == n):
            return None
        return top


def _labels_text(labels: Sequence[str]) -> str:
    return ", ".join(label.replace("_", " ") for label in labels)


def _request(prompt: prompts.Prompt, temperature: float, seed: int | None) -> ChatRequest:
    return ChatRequest((Message("system", prompt.system), Message("user", prompt.user)),
                       temperature=temperature, seed=seed, max_tokens=64, template=prompt.template)


def _prompt(room: RoomQuery, cues: str, task: int, labels: str) -> prompts.Prompt:
    """The prompt of `room` for direct classification (task 0) or a polling vote (task 1)."""
    if cues not in _TEMPLATES:
        raise ConfigError(f"prompt cues {cues!r}: must be one of {', '.join(CUES)}")
    values = dict(room=room.key, objects=prompts.format_objects(room.objects), labels=labels)
    if cues == "structure":
        if room.structure is None:
            raise ConfigError(f"room {room.key!r} has no structure cues for the structure prompt")
        values["structure"] = structure_text(room.structure)
    return prompts.render(_TEMPLATES[cues][task], **values)


def classify_direct(llm: LLM, rooms: Sequence[RoomQuery], labels: Sequence[str], *, temperature: float = 0.1,
                    seed: int = 0, concurrency: int = 8, cues: str = "objects",
                    progress: Callable[[int], None] | None = None) -> list[RoomLabel]:
    """One query per room over the full label set, with the prompt variant `cues`."""
    if not labels:
        raise ConfigError("direct classification needs at least one label")
    text = _labels_text(labels)
    reqs = [_request(_prompt(r, cues, 0, text), temperature, seed) for r in rooms]
    out = []
    for room, ans in zip(rooms, chat_many(llm, reqs, concurrency=concurrency, progress=progress)):
        out.append(_tally(room.key, "direct", [ans], labels, k=1))
    return out


def classify_polling(llm: LLM, rooms: Sequence[RoomQuery], typical: Sequence[str], config: PollingConfig = PollingConfig(),
                     *, cues: str = "objects", progress: Callable[[int], None] | None = None) -> list[RoomLabel]:
    """L votes per room over the typical labels, with the prompt variant `cues`; a description
    where they do not agree."""
    if not typical:
        raise ConfigError("polling needs at least one typical label")
    text = _labels_text(typical)
    reqs = []
    for r in rooms:
        p = _prompt(r, cues, 1, text)
        reqs += [_request(p, config.temperature, config.seed + i) for i in range(config.rounds)]
    answers = chat_many(llm, reqs, concurrency=config.concurrency, progress=progress)
    out = []
    for i, r in enumerate(rooms):
        out.append(_tally(r.key, "polling", answers[i * config.rounds:(i + 1) * config.rounds], typical, config.k))
    if config.describe:
        out = describe_unlabeled(llm, rooms, out, temperature=config.temperature, seed=config.seed,
                                 concurrency=config.concurrency, progress=progress)
    return out


def describe_unlabeled(llm: LLM, rooms: Sequence[RoomQuery], results: list[RoomLabel], *, temperature: float,
                       seed: int, concurrency: int, progress: Callable[[int], None] | None = None) -> list[RoomLabel]:
    """Results with a description for each room left without a label."""
    todo = [i for i, res in enumerate(results) if res.label is None]
    reqs = []
    for i in todo:
        r, res = rooms[i], results[i]
        votes = ", ".join(f"{label.replace('_', ' ')} {n}" for label, n in sorted(res.votes.items())) or "none valid"
        reqs.append(_request(prompts.render("room_describe", room=r.key, objects=prompts.format_objects(r.objects),
                                            votes=votes), temperature, seed))
    out = list(results)
    for i, ans in zip(todo, chat_many(llm, reqs, concurrency=concurrency, progress=progress)):
        res = out[i]
        if isinstance(ans, ChatResponse):
            out[i] = replace(res, description=ans.text.strip())
        else:
            out[i] = replace(res, failed=res.failed + 1, errors=res.errors + (str(ans),))
    return out


def _tally(key: str, method: str, answers: Sequence[ChatResponse | LLMError], allowed: Sequence[str],
           k: int) -> RoomLabel:
    votes: Counter[str] = Counter()
    invalid = failed = 0
    texts, errors = [], []
    for a in answers:
        if isinstance(a, LLMError):
            failed += 1
            errors.append(str(a))
            texts.append("")
            continue
        texts.append(a.text)
        label = parse_label(a.text, allowed)
        if label is None:
            invalid += 1
        else:
            votes[label] += 1
    res = RoomLabel(key, method, None, dict(sorted(votes.items())), invalid, failed, tuple(texts), None, tuple(errors))
    return replace(res, label=res.label_at(k))


#: The room types of homes a room may be classified as (the Stanford 3D Scene Graph's 19 types).
HOME_ROOM_TYPES: tuple[str, ...] = (
    "bathroom", "bedroom", "childs_room", "closet", "corridor", "dining_room", "empty_room", "exercise_room",
    "garage", "home_office", "kitchen", "living_room", "lobby", "pantry_room", "playroom", "staircase",
    "storage_room", "television_room", "utility_room")

#: The typical labels polling chooses among with the ``objects`` prompt: the types whose direct
#: accuracy reached 0.8 (and precision 0.5) on the calibration split of the polling study with the
#: `prior` mock, `simharness eval-polling --seeds 36-70 --calibration-seeds 1-35 --llm prior` (its
#: results.json ``variants.objects.typical``), as the paper chose its set empirically. Pass your own
#: from a study of your LLM.
TYPICAL_ROOM_TYPES: tuple[str, ...] = (
    "bathroom", "dining_room", "exercise_room", "kitchen", "living_room", "pantry_room")
#: The same with the ``structure`` prompt (that command's ``variants.structure.typical``).
TYPICAL_ROOM_TYPES_STRUCTURE: tuple[str, ...] = (
    "bathroom", "bedroom", "closet", "corridor", "dining_room", "exercise_room", "kitchen", "living_room", "lobby",
    "pantry_room", "staircase")

METHODS = ("polling", "direct")


@dataclass(frozen=True)
class RoomAnnotationConfig:
    """How the rooms of a scene graph get their labels.

    Attributes
    ----------
    method : str
        ``polling`` (the paper's) or ``direct``: which one gives a room its ``label``.
    compare : bool
        Also run the other method and keep its answer beside (``direct_label`` / ``polled_label``),
        so one run measures both.
    cues : str
        The prompt variant that gives a room its label: ``objects`` (the paper's object list) or
        ``structure`` (the object list and the room's structure cues from the map).
    compare_cues : bool
        Also run the other prompt variant and keep its labels beside (``by_cues``), so one run
        measures both.
    labels : tuple of str
        Every room type direct classification may answer.
    typical : tuple of str
        The N typical labels of polling with the ``objects`` prompt.
    typical_structure : tuple of str
        The N typical labels of polling with the ``structure`` prompt.
    polling : PollingConfig
    """

    method: str = "polling"
    compare: bool = True
    cues: str = "structure"
    compare_cues: bool = True
    labels: tuple[str, ...] = HOME_ROOM_TYPES
    typical: tuple[str, ...] = TYPICAL_ROOM_TYPES
    typical_structure: tuple[str, ...] = TYPICAL_ROOM_TYPES_STRUCTURE
    polling: PollingConfig = field(default_factory=PollingConfig)

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise ConfigError(f"room annotation method {self.method!r}: must be one of {', '.join(METHODS)}")
        if self.cues not in CUES:
            raise ConfigError(f"room annotation cues {self.cues!r}: must be one of {', '.join(CUES)}")
        for cues in self.variants:  # the typical labels of a prompt variant not asked are not used
            unknown = sorted(set(self.typical_for(cues)) - set(self.labels))
            if unknown:
                name = "typical_structure" if cues == "structure" else "typical"
                raise ConfigError(f"{name} room labels {unknown} are not among the labels {list(self.labels)}")

    def typical_for(self, cues: str) -> tuple[str, ...]:
        """The typical labels of the prompt variant `cues`."""
        return self.typical_structure if cues == "structure" else self.typical

    @property
    def variants(self) -> tuple[str, ...]:
        """The prompt variants a run asks, the labelling one first."""
        return (self.cues, *(c for c in CUES if c != self.cues)) if self.compare_cues else (self.cues,)


@dataclass(frozen=True)
class CueResult:
    """One prompt variant's outcome for a room.

    Attributes
    ----------
    polled : RoomLabel or None
        Polling's outcome, None where polling was not run.
    direct : RoomLabel or None
        Direct classification's, None where it was not run.
    """

    polled: RoomLabel | None
    direct: RoomLabel | None


@dataclass(frozen=True)
class RoomAnnotation:
    """A room's label, the votes behind it, and the other method's answer where compared.

    Attributes
    ----------
    label : str or None
        From `RoomAnnotationConfig.method` with the prompt variant `cues`.
    result : RoomLabel
        That method's full outcome (votes, invalid and failed calls, description).
    other : RoomLabel or None
        The other method's outcome when `compare` is set.
    cues : str
        The prompt variant of `label`, `result` and `other`.
    by_cues : dict of str to CueResult
        Every prompt variant asked (`RoomAnnotationConfig.variants`), `cues` among them.
    """

    key: str
    label: str | None
    result: RoomLabel
    other: RoomLabel | None = None
    cues: str = "objects"
    by_cues: dict[str, CueResult] = field(default_factory=dict)

    @property
    def polled(self) -> RoomLabel | None:
        return next((r for r in (self.result, self.other) if r is not None and r.method == "polling"), None)

    @property
    def direct(self) -> RoomLabel | None:
        return next((r for r in (self.result, self.other) if r is not None and r.method == "direct"), None)


def annotate_rooms(llm: LLM, rooms: Sequence[RoomQuery], config: RoomAnnotationConfig = RoomAnnotationConfig(),
                   *, progress: Callable[[int], None] | None = None) -> list[RoomAnnotation]:
    """Label every room by `config.method` with the prompt variant `config.cues` (and, with
    `compare`, by the other method too; with `compare_cues`, with the other variant too)."""
    if not rooms:
        return []
    pc = config.polling
    per: dict[str, tuple[list | None, list | None]] = {}
    for cues in config.variants:
        polled = direct = None
        if config.method == "polling" or config.compare:
            polled = classify_polling(llm, rooms, config.typical_for(cues), pc, cues=cues, progress=progress)
        if config.method == "direct" or config.compare:
            direct = classify_direct(llm, rooms, config.labels, temperature=pc.temperature, seed=pc.seed,
                                     concurrency=pc.concurrency, cues=cues, progress=progress)
        per[cues] = (polled, direct)
    out = []
    for i, r in enumerate(rooms):
        runs = {c: CueResult(p[i] if p is not None else None, d[i] if d is not None else None)
                for c, (p, d) in per.items()}
        own = runs[config.cues]
        main, other = (own.polled, own.direct) if config.method == "polling" else (own.direct, own.polled)
        assert main is not None
        out.append(RoomAnnotation(r.key, main.label, main, other, config.cues, runs))
    return out
