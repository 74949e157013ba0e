import pytest

from sg_pipeline.llm.parsing import parse_label

ALLOWED = ["living_room", "kitchen", "bedroom", "bathroom", "childs_room", "home_office", "dining_room"]


@pytest.mark.parametrize("answer, label", [
    ("kitchen", "kitchen"),
    ("Kitchen.", "kitchen"),
    ("The room is most likely a **kitchen**.", "kitchen"),
    ('{"room_type": "Living_Room"}', "living_room"),
    ('```json\n{"label": "bedroom"}\n```', "bedroom"),
    ('"Bathroom"', "bathroom"),
    ("lounge", "living_room"),
    ("Living Room", "living_room"),
    ("livingroom", "living_room"),
    ("kitchn", "kitchen"),
    ("child's room", "childs_room"),
    ("# Home Office", "home_office"),
    ("It is a kitchen, not a living room.", "kitchen"),
    ("Answer: dining area", "dining_room"),
])
def test_real_llm_answers_are_read(answer, label):
    assert parse_label(answer, ALLOWED) == label


@pytest.mark.parametrize("answer", ["", "I'm not sure.", "conference room", "{", "###", "Room type:",
                                    "garage"])  # garage is a room type, but not an allowed one here
def test_answers_outside_the_allowed_set_are_invalid_votes(answer):
    assert parse_label(answer, ALLOWED) is None


def test_never_raises_on_odd_input():
    for answer in (None, 12, "\x00\x01", "{" * 1000, '{"label": 5}', "[]", '["kitchen"]'):
        parse_label(answer, ALLOWED)  # type: ignore[arg-type]
    assert parse_label('["kitchen"]', ALLOWED) == "kitchen"


def test_a_synonym_of_a_label_not_allowed_does_not_count():
    assert parse_label("hallway", ["kitchen", "bedroom"]) is None
    assert parse_label("hallway", ["kitchen", "corridor"]) == "corridor"
