import pytest

from sg_pipeline.llm.parsing import is_hedge, parse_label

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


@pytest.mark.parametrize("answer", [
    "It could be either a kitchen or a dining room.",
    "Either a Dining Room or a Kitchen",
    "bedroom/home office",
    "Probably a bathroom, maybe a utility room.",  # utility room is not allowed here: a hedge all the same
    '{"room_type": "kitchen or dining room"}',
    "Both a living room and a dining room.",
])
def test_a_hedge_is_an_invalid_vote_not_a_vote_for_the_first_label_named(answer):
    assert is_hedge(answer, ALLOWED)
    assert parse_label(answer, ALLOWED) is None


@pytest.mark.parametrize("answer, label", [
    ("It is a kitchen, not a living room.", "kitchen"),
    ("Kitchen rather than dining room.", "kitchen"),
    ("The bedroom, not a bathroom or a kitchen.", "bedroom"),
    ("An entrance hall or foyer.", None),  # two names of one type: no hedge, and lobby is not allowed
    ("It could be a kitchen.", "kitchen"),  # doubt about one type is still a vote for it
])
def test_contrasts_and_one_doubtful_type_are_not_hedges(answer, label):
    assert not is_hedge(answer, ALLOWED)
    assert parse_label(answer, ALLOWED) == label
