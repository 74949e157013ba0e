"""Geometric relations between object nodes ("on", "in", "next to"), and operable items vs assets.

Relations come from the nodes' world-frame axis-aligned boxes (z up): a cup whose box bottom
lies at a table's top, over the table, is "on" it; a book whose box lies mostly inside a
bookshelf's box is "in" it; two chairs whose boxes are a few decimetres apart on the same
support height are "next to" each other. Operable items are the categories a robot can pick
up and carry, when their size allows it; everything else (furniture, appliances) is an asset.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from sg_pipeline.errors import ConfigError
from sg_pipeline.objects import ObjectNode

#: Categories a robot can pick up and carry (subject to `is_operable`'s size check).
OPERABLE: frozenset[str] = frozenset({
    "cup", "bowl", "bottle", "book", "laptop", "remote", "cell phone", "vase", "backpack", "handbag",
    "teddy bear", "sports ball", "umbrella", "scissors", "toothbrush", "hair drier", "wine glass", "banana",
    "apple", "orange", "cake", "keyboard", "mouse", "potted plant", "suitcase", "box", "tennis racket",
    "baseball bat", "skateboard", "toaster", "clock", "knife", "fork", "spoon", "frisbee",
})

#: Longest side (m) an operable item may have; a larger one is an asset.
CARRY_MAX_EXTENT = 1.0

#: Tighter limits for categories that come in carryable and furniture sizes (m).
MAX_EXTENT: dict[str, float] = {"potted plant": 0.6, "box": 0.7, "vase": 0.6}

#: Relation kinds, as `Relation.kind` spells them.
KINDS = ("on", "in", "next to")


@dataclass(frozen=True)
class Relation:
    """`a` is `kind` `b`: ``Relation("O3", "O1", "on")`` reads "O3 is on O1".

    Attributes
    ----------
    a, b : str
        Node ids.
    kind : str
        One of `KINDS`; "next to" is symmetric and listed once per pair.
    """

    a: str
    b: str
    kind: str


@dataclass(frozen=True)
class RelationsConfig:
    """Thresholds of the relations.

    Attributes
    ----------
    on_gap : float
        "on": a's box bottom lies within this distance (m) of b's box top.
    on_footprint : float
        "on": at least this fraction of a's footprint (xy box) lies over b's.
    in_fraction : float
        "in": at least this fraction of a's box volume lies inside b's box, and a's box is the
        smaller one.
    next_gap : float
        "next to": the horizontal gap between the footprints is at most this (m)...
    next_height : float
        ...and their box bottoms (support heights) differ by at most this (m).
    """

    on_gap: float = 0.05
    on_footprint: float = 0.6
    in_fraction: float = 0.7
    next_gap: float = 0.3
    next_height: float = 0.1

    def __post_init__(self) -> None:
        for name in ("on_gap", "next_gap", "next_height"):
            if getattr(self, name) < 0:
                raise ConfigError(f"relations {name} = {getattr(self, name)!r}: must be >= 0")
        for name in ("on_footprint", "in_fraction"):
            if not 0.0 < getattr(self, name) <= 1.0:
                raise ConfigError(f"relations {name} = {getattr(self, name)!r}: must be in (0, 1]")


# Boxes of flat things (a book, a phone) have almost no height; a floor on every side keeps
# their volume and area fractions meaningful (m).
_MIN_SIDE = 0.01


def _inside_fraction(a: np.ndarray, b: np.ndarray, axes: slice) -> float:
    """Fraction of box a's extent product over `axes` that lies inside box b (boxes (2, 3))."""
    lo, hi = a[0, axes], np.maximum(a[1, axes], a[0, axes] + _MIN_SIDE)
    inter = np.clip(np.minimum(hi, b[1, axes]) - np.maximum(lo, b[0, axes]), 0.0, None)
    return float(np.prod(inter) / np.prod(hi - lo))


def _volume(box: np.ndarray) -> float:
    return float(np.prod(np.maximum(box[1] - box[0], _MIN_SIDE)))


def _relation(a: ObjectNode, b: ObjectNode, c: RelationsConfig) -> str | None:
    """"in" or "on" if node a stands in or on node b, else None."""
    if _volume(a.aabb) < _volume(b.aabb) and _inside_fraction(a.aabb, b.aabb, slice(0, 3)) >= c.in_fraction:
        return "in"
    if (abs(a.aabb[0, 2] - b.aabb[1, 2]) <= c.on_gap and a.aabb[1, 2] > b.aabb[1, 2]
            and _inside_fraction(a.aabb, b.aabb, slice(0, 2)) >= c.on_footprint):
        return "on"
    return None


def _horizontal_gap(a: np.ndarray, b: np.ndarray) -> float:
    """Distance (m) between the xy rectangles of two boxes; 0 when they overlap."""
    gap = np.maximum(0.0, np.maximum(a[0, :2] - b[1, :2], b[0, :2] - a[1, :2]))
    return float(np.hypot(*gap))


def relations(nodes: Sequence[ObjectNode], config: RelationsConfig = RelationsConfig()) -> list[Relation]:
    """All relations between `nodes`, in node order (pairs i < j; for each, "in"/"on" either way,
    else "next to").

    Parameters
    ----------
    nodes : sequence of ObjectNode
        Nodes with world-frame `aabb` (m, z up).
    config : RelationsConfig
        Thresholds.
    """
    out = []
    for i, a in enumerate(nodes):
        for b in nodes[i + 1:]:
            if kind := _relation(a, b, config):
                out.append(Relation(a.id, b.id, kind))
            elif kind := _relation(b, a, config):
                out.append(Relation(b.id, a.id, kind))
            elif (_horizontal_gap(a.aabb, b.aabb) <= config.next_gap
                  and abs(a.aabb[0, 2] - b.aabb[0, 2]) <= config.next_height):
                out.append(Relation(a.id, b.id, "next to"))
    return out


def is_operable(label: str, extents: Sequence[float] | np.ndarray) -> bool:
    """True if a robot can carry an object of category `label` and size `extents`.

    Parameters
    ----------
    label : str
        Category name (``"potted plant"``).
    extents : (3,) float
        Full side lengths of its box (m); the longest must not exceed `MAX_EXTENT` for the
        label (default `CARRY_MAX_EXTENT`), so a floor-standing plant is an asset.
    """
    ext = np.asarray(extents, dtype=np.float64)
    if ext.shape != (3,) or not np.all(np.isfinite(ext)) or np.any(ext < 0):
        raise ConfigError(f"extents = {extents!r}: must be three finite lengths >= 0 (m)")
    return label in OPERABLE and float(ext.max()) <= MAX_EXTENT.get(label, CARRY_MAX_EXTENT)
