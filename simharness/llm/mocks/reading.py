"""How the mocks read a prompt: the task, the room, its objects, its structure cues (the lines
`sg_pipeline.room_structure.structure_text` writes) and the allowed labels.

They read the rendered text, not the template's variables, because a real model gets only the
text, and through `mock-llm serve` so do the mocks.
"""

from __future__ import annotations

import hashlib
import re
from collections import Counter
from dataclasses import dataclass, field

import numpy as np

from sg_pipeline.llm.port import ChatRequest, ChatResponse, Usage
from sg_pipeline.room_structure import RoomStructure

_TASKS = {
    "classify the room": "classify", "vote for the room type": "vote", "describe the room": "describe_room",
    "describe the object": "describe_object", "summarise the object": "summarise_object",
    "describe the floor": "describe_floor",
}
_SINGULAR = {"mice": "mouse", "scissors": "scissors", "shelves": "shelf", "knives": "knife", "people": "person",
             "glasses": "glass", "skis": "skis"}


@dataclass(frozen=True)
class ReadPrompt:
    """What a model would take from a prompt."""

    task: str  # one of _TASKS' values, or "unknown"
    room: str | None = None
    objects: Counter = field(default_factory=Counter)  # category -> count
    labels: tuple[str, ...] = ()  # allowed room types, as type names ("living_room")
    subject: str | None = None  # the object of an object prompt ("cup")
    text: str = ""
    structure: RoomStructure | None = None  # the structure prompt's cues


def read(text: str) -> ReadPrompt:
    task = "unknown"
    m = re.search(r"^Task: (.+?)\.?$", text, re.M)
    if m:
        task = _TASKS.get(m.group(1).strip().lower(), "unknown")
    room = _line(text, r"^Room: (.+)$")
    objects: Counter = Counter()
    listing = _line(text, r"^The room contains: (.+?)\.?$")
    if listing and listing != "no objects":
        for item in listing.split(","):
            m = re.fullmatch(r"\s*(\d+)\s+(.+?)\s*", item)
            if m:
                n, name = int(m.group(1)), m.group(2)
                objects[singular(name) if n > 1 else name] += n
    labels: tuple[str, ...] = ()
    choice = _line(text, r"Choose (?:exactly )?one of(?: these room types)?: (.+?)\.?$")
    if choice:
        labels = tuple(s.strip().replace(" ", "_") for s in choice.split(","))
    subject = _line(text, r"The image shows an? (.+?)\.") or _line(text, r"descriptions are of the same (.+?):$")
    return ReadPrompt(task, room, objects, labels, subject, text, read_structure(text))


def read_structure(text: str) -> RoomStructure | None:
    """The structure cues of a structure prompt, None where the prompt has none."""
    area = re.search(r"^Floor area: ([\d.]+) square metres", text, re.M)
    shape = re.search(r"^Shape: about ([\d.]+) m long and ([\d.]+) m wide", text, re.M)
    doors = re.search(r"^Doors to other rooms: (\d+); open-plan openings to other rooms: (\d+)", text, re.M)
    if not (area and shape and doors):
        return None
    stairs = {"yes": True, "none seen": False}.get(_line(text, r"^Stairs in the room: (.+?)\.$") or "")
    floor, floors = 0, 1
    m = re.search(r"^Floor: (?:the ground floor|floor (\d+) above the ground floor), of (\d+) floors", text, re.M)
    if m:
        floor, floors = int(m.group(1) or 0), int(m.group(2))
    neighbours = []
    listing = _line(text, r"^Next to: (.+?)\.$") or ""
    for part in listing.split("; "):
        m = re.fullmatch(r"a room with (.+?)(?: and \d+ more)?(?: \((\d+) such rooms\))?", part.strip())
        if m:
            objs = () if m.group(1) == "no objects seen" else tuple(o.strip() for o in m.group(1).split(","))
            neighbours += [objs] * int(m.group(2) or 1)
    return RoomStructure(float(area.group(1)), float(shape.group(1)), float(shape.group(2)), int(doors.group(1)),
                         int(doors.group(2)), stairs, floor, floors, tuple(neighbours))


def singular(name: str) -> str:
    """Inverse of `prompts.pluralize` for category names."""
    head, _, last = name.rpartition(" ")
    prefix = head + " " if head else ""
    if last in _SINGULAR:
        return prefix + _SINGULAR[last]
    if re.search(r"ies$", last):
        return prefix + last[:-3] + "y"
    if re.search(r"(ss|x|z|ch|sh)es$", last):
        return prefix + last[:-2]
    if last.endswith("s") and not last.endswith("ss"):
        return prefix + last[:-1]
    return name


def _line(text: str, pattern: str) -> str | None:
    m = re.search(pattern, text, re.M)
    return m.group(1).strip() if m else None


def request_rng(request: ChatRequest, backend: str) -> np.random.Generator:
    """A generator seeded by the request itself: the same request always gets the same answer,
    and polling rounds (which differ by seed) get independent ones."""
    digest = hashlib.sha256(request.key(backend).encode()).digest()
    return np.random.default_rng(int.from_bytes(digest[:8], "little"))


def respond(text: str, request: ChatRequest, model: str) -> ChatResponse:
    """A response with token counts estimated the way tokenizers roughly count English (4/3 per word)."""
    words_in = sum(len(m.text.split()) for m in request.messages)
    return ChatResponse(text, Usage(int(words_in * 4 / 3) + 1, int(len(text.split()) * 4 / 3) + 1), model)
