"""Layers 4 and 5: floors by clustering rooms by height, and the building.

A room's height comes from its objects' poses: the low quartile of their bottoms, which is the
floor under the furniture standing on it (items on tables and shelves sit higher, wall-mounted ones
higher still); a room without objects takes the elevation of the places it was grown from. Sorted
heights split into floors wherever two consecutive ones are more than `FloorsConfig.gap` apart.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

import prompts
from sg_pipeline.errors import ConfigError, LLMError
from sg_pipeline.llm.batch import chat_many
from sg_pipeline.llm.port import LLM, ChatRequest, ChatResponse, Message


@dataclass(frozen=True)
class FloorsConfig:
    """How rooms are grouped into floors.

    Attributes
    ----------
    gap : float
        Metres between consecutive room heights that start a new floor (storeys are 2.5 m or more
        apart; furniture bottoms within a floor differ by centimetres).
    quantile : float
        Quantile of a room's object bottoms taken as its height, in [0, 1].
    """

    gap: float = 1.0
    quantile: float = 0.25

    def __post_init__(self) -> None:
        if not (math.isfinite(self.gap) and self.gap > 0):
            raise ConfigError(f"FloorsConfig.gap = {self.gap!r}: must be > 0 metres")
        if not 0 <= self.quantile <= 1:
            raise ConfigError(f"FloorsConfig.quantile = {self.quantile!r}: must be in [0, 1]")


@dataclass(frozen=True)
class Floor:
    """One floor.

    Attributes
    ----------
    index : int
        0 for the lowest.
    elevation : float
        Metres: the median height of its rooms.
    rooms : tuple of int
        Indices of its rooms (into the sequence given to `cluster_floors`).
    """

    index: int
    elevation: float
    rooms: tuple[int, ...]


def room_height(object_bottoms: Sequence[float], fallback: float, config: FloorsConfig = FloorsConfig()) -> float:
    """A room's height in metres from its objects' bottom z values, or `fallback` without objects."""
    z = np.asarray(object_bottoms, np.float64).reshape(-1)
    z = z[np.isfinite(z)]
    return float(np.quantile(z, config.quantile)) if len(z) else float(fallback)


def cluster_floors(heights: Sequence[float], config: FloorsConfig = FloorsConfig()) -> list[Floor]:
    """Floors from room heights (metres) by 1D gap clustering, lowest first."""
    h = np.asarray(heights, np.float64).reshape(-1)
    if not np.isfinite(h).all():
        raise ConfigError(f"room heights {h.tolist()}: must be finite metres")
    if not len(h):
        return []
    order = np.argsort(h, kind="stable")
    cuts = np.flatnonzero(np.diff(h[order]) > config.gap) + 1
    return [Floor(i, float(np.median(h[g])), tuple(sorted(int(k) for k in g)))
            for i, g in enumerate(np.split(order, cuts))]


def describe_floors(llm: LLM, floors: Sequence[tuple[str, Sequence[str]]], *, temperature: float = 0.1,
                    seed: int = 0, concurrency: int = 8) -> list[tuple[str | None, str | None]]:
    """One sentence per floor from its rooms: (description, error) per (key, room names) given;
    a call that failed for good gives (None, its message), never raises."""
    reqs = []
    for key, rooms in floors:
        p = prompts.render("floor_annotate", floor=key, rooms=prompts.format_objects(rooms).replace(
            "no objects", "no rooms"))
        reqs.append(ChatRequest((Message("system", p.system), Message("user", p.user)), temperature=temperature,
                                seed=seed, max_tokens=96, template=p.template))
    out: list[tuple[str | None, str | None]] = []
    for ans in chat_many(llm, reqs, concurrency=concurrency):
        if isinstance(ans, ChatResponse):
            out.append((ans.text.strip(), None))
        else:
            assert isinstance(ans, LLMError)
            out.append((None, str(ans)))
    return out
