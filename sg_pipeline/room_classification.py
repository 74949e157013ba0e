"""Room labels from their objects through an LLM: direct classification and polling.

Polling (the paper's method): given N typical labels, ask the LLM L times; the room gets label n
only if n won all L votes (or, as an option, at least k of them); otherwise it gets a concise
description instead, which downstream planners use where the label is empty. Every answer is
parsed leniently (`sg_pipeline.llm.parsing`); an answer naming no allowed label is an invalid
vote, and a call that failed for good is recorded as failed, never raised.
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


@dataclass(frozen=True)
class RoomQuery:
    """A room as the LLM sees it.

    Attributes
    ----------
    key : str
        A name for the room shown in the prompt (a graph node id, ``"seed7/R3"``); carries no label.
    objects : tuple of str
        One category name per object instance in the room.
    """

    key: str
    objects: tuple[str, ...]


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


def classify_direct(llm: LLM, rooms: Sequence[RoomQuery], labels: Sequence[str], *, temperature: float = 0.1,
                    seed: int = 0, concurrency: int = 8,
                    progress: Callable[[int], None] | None = None) -> list[RoomLabel]:
    """One query per room over the full label set."""
    if not labels:
        raise ConfigError("direct classification needs at least one label")
    text = _labels_text(labels)
    reqs = [_request(prompts.render("room_classify", room=r.key, objects=prompts.format_objects(r.objects),
                                    labels=text), temperature, seed) for r in rooms]
    out = []
    for room, ans in zip(rooms, chat_many(llm, reqs, concurrency=concurrency, progress=progress)):
        out.append(_tally(room.key, "direct", [ans], labels, k=1))
    return out


def classify_polling(llm: LLM, rooms: Sequence[RoomQuery], typical: Sequence[str], config: PollingConfig = PollingConfig(),
                     *, progress: Callable[[int], None] | None = None) -> list[RoomLabel]:
    """L votes per room over the typical labels; a description where they do not agree."""
    if not typical:
        raise ConfigError("polling needs at least one typical label")
    text = _labels_text(typical)
    reqs = []
    for r in rooms:
        p = prompts.render("room_poll", room=r.key, objects=prompts.format_objects(r.objects), labels=text)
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

#: The typical labels polling chooses among: the types whose direct accuracy was at least 0.8 in
#: the polling study (`simharness eval-polling --seeds 1-35 --llm prior`), as the paper chose its
#: set empirically. Pass your own from a study of your LLM.
TYPICAL_ROOM_TYPES: tuple[str, ...] = (
    "bathroom", "bedroom", "exercise_room", "home_office", "kitchen", "living_room", "storage_room", "utility_room")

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
    labels : tuple of str
        Every room type direct classification may answer.
    typical : tuple of str
        The N typical labels of polling.
    polling : PollingConfig
    """

    method: str = "polling"
    compare: bool = True
    labels: tuple[str, ...] = HOME_ROOM_TYPES
    typical: tuple[str, ...] = TYPICAL_ROOM_TYPES
    polling: PollingConfig = field(default_factory=PollingConfig)

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise ConfigError(f"room annotation method {self.method!r}: must be one of {', '.join(METHODS)}")
        unknown = sorted(set(self.typical) - set(self.labels))
        if unknown:
            raise ConfigError(f"typical room labels {unknown} are not among the labels {list(self.labels)}")


@dataclass(frozen=True)
class RoomAnnotation:
    """A room's label, the votes behind it, and the other method's answer where compared.

    Attributes
    ----------
    label : str or None
        From `RoomAnnotationConfig.method`.
    result : RoomLabel
        That method's full outcome (votes, invalid and failed calls, description).
    other : RoomLabel or None
        The other method's outcome when `compare` is set.
    """

    key: str
    label: str | None
    result: RoomLabel
    other: RoomLabel | None = None

    @property
    def polled(self) -> RoomLabel | None:
        return next((r for r in (self.result, self.other) if r is not None and r.method == "polling"), None)

    @property
    def direct(self) -> RoomLabel | None:
        return next((r for r in (self.result, self.other) if r is not None and r.method == "direct"), None)


def annotate_rooms(llm: LLM, rooms: Sequence[RoomQuery], config: RoomAnnotationConfig = RoomAnnotationConfig(),
                   *, progress: Callable[[int], None] | None = None) -> list[RoomAnnotation]:
    """Label every room by `config.method` (and, with `compare`, by the other method too)."""
    if not rooms:
        return []
    pc = config.polling
    polled = direct = None
    if config.method == "polling" or config.compare:
        polled = classify_polling(llm, rooms, config.typical, pc, progress=progress)
    if config.method == "direct" or config.compare:
        direct = classify_direct(llm, rooms, config.labels, temperature=pc.temperature, seed=pc.seed,
                                 concurrency=pc.concurrency, progress=progress)
    main, other = (polled, direct) if config.method == "polling" else (direct, polled)
    assert main is not None
    return [RoomAnnotation(r.key, m.label, m, other[i] if other is not None else None)
            for i, (r, m) in enumerate(zip(rooms, main))]
