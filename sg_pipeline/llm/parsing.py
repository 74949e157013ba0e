"""Reading a label out of what a real LLM answers.

Models add words, quotes, markdown and full stops, answer in JSON or not, use synonyms
("lounge") and spelling variants ("Living_Room", "livingroom", "kitchn"). `parse_label` maps all
of that onto the allowed set, and returns None (an invalid vote) for anything else: it never
raises on model output. A hedge ("either a kitchen or a dining room", "bedroom/office, maybe")
names no one label, so it is an invalid vote too (`is_hedge`), whichever of its labels are allowed:
counting it for the first one named would turn a model's doubt into agreement.
"""

from __future__ import annotations

import difflib
import json
import re
from collections.abc import Mapping, Sequence
from functools import lru_cache

#: Words people and models use for the room types, mapped to the type names.
ROOM_SYNONYMS: dict[str, str] = {
    "lounge": "living_room", "sitting room": "living_room", "family room": "living_room",
    "front room": "living_room", "living area": "living_room", "drawing room": "living_room",
    "tv room": "television_room", "media room": "television_room", "den": "television_room",
    "study": "home_office", "office": "home_office", "study room": "home_office", "workroom": "home_office",
    "bath": "bathroom", "washroom": "bathroom", "restroom": "bathroom", "toilet": "bathroom", "wc": "bathroom",
    "powder room": "bathroom", "shower room": "bathroom",
    "hallway": "corridor", "hall": "corridor", "passage": "corridor", "passageway": "corridor",
    "kid's room": "childs_room", "kids room": "childs_room", "child's room": "childs_room",
    "children's room": "childs_room", "nursery": "childs_room", "kids bedroom": "childs_room",
    "gym": "exercise_room", "home gym": "exercise_room", "fitness room": "exercise_room",
    "workout room": "exercise_room",
    "laundry room": "utility_room", "laundry": "utility_room", "utility": "utility_room",
    "pantry": "pantry_room", "larder": "pantry_room",
    "storage": "storage_room", "storeroom": "storage_room", "store room": "storage_room",
    "junk room": "storage_room",
    "stairs": "staircase", "stairwell": "staircase", "stairway": "staircase", "stair": "staircase",
    "entrance hall": "lobby", "foyer": "lobby", "entryway": "lobby", "entrance": "lobby", "vestibule": "lobby",
    "dining area": "dining_room", "dining": "dining_room",
    "play room": "playroom", "game room": "playroom", "games room": "playroom", "toy room": "playroom",
    "walk-in closet": "closet", "walk in closet": "closet", "wardrobe": "closet", "cloakroom": "closet",
    "empty": "empty_room", "vacant room": "empty_room", "unfurnished room": "empty_room",
    "master bedroom": "bedroom", "guest room": "bedroom", "guest bedroom": "bedroom", "bed room": "bedroom",
    "kitchenette": "kitchen", "carport": "garage", "car port": "garage",
}

#: Words that make an answer naming two room types a hedge rather than a contrast ("not a bedroom").
_HEDGE = re.compile(r"\b(either|or|maybe|perhaps|possibly|probably|might|could|both|combined|combination|mixed)\b")
#: Words just before a room type that say the answer is not that type.
_NEGATION = re.compile(r"\b(not|no|nor|rather than|instead of|unlike|than)\b")
_JOINERS = {"or", "nor", "and", "a", "an", "the"}

_KEYS = ("label", "room_type", "room type", "type", "answer", "room", "category", "class")


def normalize(text: str) -> str:
    """Lower case, ``_``/``-`` as spaces, punctuation dropped (apostrophes kept), spaces collapsed."""
    t = text.lower().replace("_", " ").replace("-", " ")
    t = re.sub(r"[^a-z0-9' ]+", " ", t)
    return re.sub(r"\s+", " ", t).strip()


def parse_label(text: str, allowed: Sequence[str], synonyms: Mapping[str, str] = ROOM_SYNONYMS) -> str | None:
    """The allowed label that `text` names, or None.

    Parameters
    ----------
    text : str
        The model's raw answer.
    allowed : sequence of str
        Valid labels, e.g. ``("kitchen", "living_room")``.
    synonyms : mapping
        Other names of labels (``"lounge" -> "living_room"``); one naming a label outside
        `allowed` does not count.
    """
    if not isinstance(text, str) or not text.strip():
        return None
    phrases = _phrases(tuple(allowed), tuple(synonyms.items()))
    for candidate in _json_values(text) + [text]:
        norm = normalize(candidate)
        if norm in phrases:
            return phrases[norm]
    norm = normalize(text)
    if is_hedge(text, allowed, synonyms):
        return None
    # The earliest mention wins ("a kitchen, not a living room"); at one place, the longest phrase.
    first = _matcher(tuple(phrases)).search(norm)
    if first is not None:
        return phrases[first.group(1)]
    if len(norm.split()) <= 3:  # a short answer with a typo: "kitchn", "bathrom"
        close = difflib.get_close_matches(norm, list(phrases), n=1, cutoff=0.85)
        if close:
            return phrases[close[0]]
    return None


@lru_cache(maxsize=256)
def _phrases(allowed: tuple[str, ...], synonyms: tuple[tuple[str, str], ...]) -> dict[str, str]:
    """Normalised phrase -> the allowed label it names (the label, its spelling without spaces,
    its synonyms); made once per label set, as parsing runs once per answer."""
    allowed_set = set(allowed)
    phrases: dict[str, str] = {normalize(a): a for a in allowed}
    phrases.update({normalize(a).replace(" ", ""): a for a in allowed})  # "livingroom"
    phrases.update({normalize(k): v for k, v in synonyms if v in allowed_set and normalize(k) not in phrases})
    return phrases


@lru_cache(maxsize=256)
def _matcher(phrases: tuple[str, ...]) -> re.Pattern:
    """One pattern finding any of `phrases` as whole words, the longest first at each place."""
    alternatives = "|".join(re.escape(p) for p in sorted(phrases, key=lambda p: (-len(p), p)))
    return re.compile(rf"(?<![a-z'])({alternatives})(?![a-z])")


@lru_cache(maxsize=256)
def _vocabulary(allowed: tuple[str, ...], synonyms: tuple[tuple[str, str], ...]) -> dict[str, str]:
    """Normalised phrase -> room type, for every type `allowed` or `synonyms` know."""
    vocabulary = {normalize(t): t for t in (*allowed, *(v for _, v in synonyms))}
    vocabulary.update({k.replace(" ", ""): t for k, t in list(vocabulary.items())})
    vocabulary.update({normalize(k): t for k, t in synonyms})
    return vocabulary


def is_hedge(text: str, allowed: Sequence[str] = (), synonyms: Mapping[str, str] = ROOM_SYNONYMS) -> bool:
    """Whether `text` hedges between room types: it names at least two (allowed or not, any of
    `allowed` and of the types `synonyms` know) that no negation rules out, with a word of doubt or
    choice (``or``, ``either``, ``maybe``, ``both``...) or a slash between them."""
    if not isinstance(text, str):
        return False
    norm = normalize(text)
    vocabulary = _vocabulary(tuple(allowed), tuple(synonyms.items()))
    named: set[str] = set()
    end, negated = 0, False
    # Mentions left to right, the longest phrase at each place ("entrance hall", not its "hall").
    for m in _matcher(tuple(vocabulary)).finditer(norm):
        start, stop, t = m.start(1), m.end(1), vocabulary[m.group(1)]
        gap = norm[end:start].split()
        # A negation rules out the type it precedes and the ones listed after it ("not a bathroom or a kitchen").
        negated = bool(_NEGATION.search(" ".join(gap[-4:]))) or (negated and set(gap) <= _JOINERS)
        end = max(end, stop)
        if not negated:
            named.add(t)
    return len(named) >= 2 and bool(_HEDGE.search(norm) or "/" in text)


def _json_values(text: str) -> list[str]:
    """String values of a JSON answer (also inside a ```json fence), most label-like keys first."""
    body = text.strip()
    fence = re.search(r"```(?:json)?\s*(.*?)```", body, re.S)
    if fence:
        body = fence.group(1).strip()
    try:
        doc = json.loads(body)
    except (json.JSONDecodeError, ValueError):
        return []
    if isinstance(doc, str):
        return [doc]
    if isinstance(doc, dict):
        keyed = [str(doc[k]) for k in _KEYS if isinstance(doc.get(k), str)]
        return keyed + [v for v in doc.values() if isinstance(v, str) and v not in keyed]
    if isinstance(doc, list):
        return [v for v in doc if isinstance(v, str)]
    return []
