from collections import Counter

import numpy as np
import pytest

from scenes.program import sample_program
from scenes.reference import reference
from scenes.room_types import ROOM_TYPES
from scenes.spec import ApartmentSpec
from scenes.stats import total_variation

SEEDS = range(1, 601)


def _program(seed: int, **fields) -> list[list[tuple[str, str | None]]]:
    return sample_program(ApartmentSpec(seed=seed, **fields), np.random.default_rng([seed, 1]))


@pytest.fixture(scope="module")
def programs():
    return [_program(s) for s in SEEDS]


def test_one_kitchen_per_dwelling(programs):
    kitchens = Counter(sum(t == "kitchen" for f in p for t, _ in f) for p in programs)
    assert kitchens == {1: len(SEEDS)}


def test_a_given_program_keeps_its_kitchens():
    program = _program(4, program=("kitchen", "kitchen", "living_room", "bedroom", "bathroom"))
    assert sum(t == "kitchen" for f in program for t, _ in f) == 2


def test_default_buildings_have_1_to_4_floors_and_4_to_36_rooms(programs):
    floors = Counter(len(p) for p in programs)
    rooms = [sum(len(f) for f in p) for p in programs]
    assert set(floors) == {1, 2, 3, 4}
    assert floors[1] > floors[3] > floors[4] > 0
    assert 4 <= min(rooms) and max(rooms) <= 36
    assert 10.0 <= float(np.mean(rooms)) <= 16.0  # cheap to render, still a real home
    assert 6 <= float(np.median(rooms)) <= 20


def test_every_floor_of_a_house_has_its_staircase_and_halls_are_rooms(programs):
    for p in programs:
        for f in p:
            types = [t for t, _ in f]
            assert types.count("staircase") == (1 if len(p) > 1 else 0)
            assert types.count("corridor") <= 1
            assert "lobby" not in types or f is p[0]  # a hall is on the ground floor


def test_rooms_that_open_off_a_host_have_one_on_their_floor(programs):
    hosted = [n for n, t in ROOM_TYPES.items() if t.hosts and n != "bathroom"]
    seen = Counter()
    for p in programs:
        for f in p:
            types = {t for t, _ in f}
            for n in hosted:
                if n in types:
                    seen[n] += 1
                    assert types & set(ROOM_TYPES[n].hosts), (n, sorted(types))
    assert seen["closet"] > 50


def test_room_type_shares_are_near_the_reference(programs):
    counts = Counter(t for p in programs for f in p for t, _ in f)
    total = sum(counts.values())
    tvd = total_variation({t: n / total for t, n in counts.items()}, reference().room_type_shares)
    assert tvd <= 0.07
    assert set(counts) == set(ROOM_TYPES)


def test_rooms_and_floors_given_by_the_spec():
    p = _program(9, rooms=11, floors=2)
    assert [len(f) for f in p] == [6, 5]
    # The floors of a house hold different numbers of rooms, each within one of an even share,
    # lower floors the more.
    splits = Counter(tuple(len(f) for f in _program(s, rooms=24, floors=3)) for s in range(1, 41))
    assert all(sum(k) == 24 and min(k) >= 7 and max(k) <= 9 and list(k) == sorted(k, reverse=True) for k in splits)
    assert splits[(8, 8, 8)] < 20 and len(splits) >= 2
    p = _program(9, rooms=5)  # floors drawn, but never more than the rooms can fill
    assert sum(len(f) for f in p) == 5 and len(p) == 1


def test_same_seed_same_program():
    assert _program(17) == _program(17)
    assert any(_program(17) != _program(s) for s in range(18, 22))
