import pytest

import prompts
from prompts.templates_io import PromptError


def test_every_template_loads_and_names_its_version():
    assert prompts.names() == ["floor_annotate", "graph_search", "object_describe", "object_summary",
                               "room_classify", "room_classify_structure", "room_describe", "room_poll",
                               "room_poll_structure"]
    for name in prompts.names():
        t = prompts.load(name)
        assert t.id == f"{name}@{t.version}" and t.system and "Task:" in t.user
    assert prompts.load("room_poll").variables == ("labels", "objects", "room")
    assert prompts.load("room_poll_structure").variables == ("labels", "objects", "room", "structure")


def test_render_fills_variables_and_keeps_the_template_id():
    p = prompts.render("room_poll", room="seed1/R3", objects="1 bowl, 3 chairs", labels="bathroom, kitchen")
    assert p.template == "room_poll@1"
    assert "The room contains: 1 bowl, 3 chairs." in p.user
    assert "Choose exactly one of these room types: bathroom, kitchen." in p.user


def test_render_rejects_missing_and_unexpected_variables():
    with pytest.raises(PromptError, match=r"missing \['labels'\], unexpected \['colour'\]"):
        prompts.render("room_poll", room="r", objects="x", colour="red")


def test_unknown_template_suggests():
    with pytest.raises(PromptError, match="Did you mean 'room_poll'"):
        prompts.load("room_pol")
    with pytest.raises(PromptError, match="no version 9"):
        prompts.load("room_poll", 9)


def test_objects_are_listed_like_the_paper():
    cats = ["chair", "potted plant", "bowl", "chair", "potted plant", "chair", "potted plant"]
    assert prompts.format_objects(cats) == "1 bowl, 3 chairs, 3 potted plants"
    assert prompts.format_objects([]) == "no objects"
    assert [prompts.pluralize(w) for w in ("couch", "box", "shelf", "mouse", "wine glass", "tv", "scissors")] == \
        ["couches", "boxes", "shelves", "mice", "wine glasses", "tvs", "scissors"]
