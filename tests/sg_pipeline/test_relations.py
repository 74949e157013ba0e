"""Relations between object nodes and the operable/asset split."""

from __future__ import annotations

import numpy as np
import pytest

from sg_pipeline.errors import ConfigError
from sg_pipeline.objects import ObjectNode, oriented_box
from sg_pipeline.relations import OPERABLE, Relation, RelationsConfig, is_operable, relations


def node(node_id: str, label: str, lo: tuple[float, float, float], hi: tuple[float, float, float]) -> ObjectNode:
    """A node whose points are the eight corners of the box [lo, hi] (m, world frame)."""
    lo_a, hi_a = np.array(lo), np.array(hi)
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])],
                       np.float32)
    return ObjectNode(node_id, label, {label: 1.0}, corners, np.zeros((8, 3), np.uint8), (lo_a + hi_a) / 2,
                      np.stack([lo_a, hi_a]), oriented_box(corners), np.ones(4, np.float32) / 2, (0, 1), 2, ())


TABLE = node("O0", "dining table", (0.0, 0.0, 0.0), (1.6, 0.9, 0.75))
CUP = node("O1", "cup", (0.5, 0.3, 0.76), (0.6, 0.39, 0.86))
SHELF = node("O2", "bookshelf", (3.0, 0.0, 0.0), (3.8, 0.3, 1.8))
BOOK = node("O3", "book", (3.2, 0.05, 0.82), (3.24, 0.29, 1.06))
CHAIR_A = node("O4", "chair", (0.0, 2.0, 0.0), (0.46, 2.5, 0.9))
CHAIR_B = node("O5", "chair", (0.66, 2.0, 0.01), (1.12, 2.5, 0.9))
FAR = node("O6", "chair", (6.0, 6.0, 0.0), (6.46, 6.5, 0.9))


def test_a_cup_on_a_table_a_book_in_a_bookshelf_and_two_chairs_side_by_side():
    rels = relations([TABLE, CUP, SHELF, BOOK, CHAIR_A, CHAIR_B, FAR])
    assert Relation("O1", "O0", "on") in rels
    assert Relation("O3", "O2", "in") in rels
    assert Relation("O4", "O5", "next to") in rels
    assert not any("O6" in (r.a, r.b) for r in rels)
    assert all(r.kind != "next to" or {r.a, r.b} != {"O0", "O1"} for r in rels)


def test_on_needs_contact_and_footprint():
    floating = node("O7", "cup", (0.5, 0.3, 1.0), (0.6, 0.39, 1.1))
    beside = node("O8", "cup", (1.7, 0.3, 0.75), (1.8, 0.39, 0.85))
    assert relations([TABLE, floating]) == []
    assert [r.kind for r in relations([TABLE, beside])] == []
    assert relations([CUP, TABLE]) == [Relation("O1", "O0", "on")]


def test_next_to_needs_a_similar_support_height():
    stool_on_table = node("O9", "chair", (1.7, 0.0, 0.75), (2.0, 0.3, 1.1))
    assert relations([TABLE, stool_on_table]) == []
    assert relations([CHAIR_A, CHAIR_B], RelationsConfig(next_gap=0.1)) == []


def test_operable_items_and_assets():
    assert {"cup", "book", "laptop", "potted plant", "suitcase", "box"} <= OPERABLE
    assert is_operable("cup", (0.1, 0.08, 0.1))
    assert is_operable("potted plant", (0.18, 0.18, 0.3))
    assert not is_operable("potted plant", (0.45, 0.45, 0.9))
    assert not is_operable("sofa", (2.0, 0.9, 0.85)) and not is_operable("refrigerator", (0.7, 0.7, 1.8))
    assert not is_operable("cup", (1.5, 0.1, 0.1))
    with pytest.raises(ConfigError, match="extents"):
        is_operable("cup", (0.1, 0.1))
