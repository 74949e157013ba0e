"""Object attributes through the LLM port, with the `prior` mock and a failing model."""

from __future__ import annotations

import io
import json

import numpy as np
from PIL import Image

from sg_pipeline.attributes import NodeAttributes, annotate, nearby_labels, parse_answer
from sg_pipeline.errors import LLMError, LLMTimeout
from sg_pipeline.llm.port import ChatRequest, ChatResponse
from sg_pipeline.objects import ObjectNode, oriented_box, View


def node(node_id: str, label: str, center: tuple[float, float, float], size: float = 0.2,
         views: int = 3) -> ObjectNode:
    c = np.array(center)
    pts = (c + size * np.array([[-1, -1, -1], [1, 1, 1], [1, -1, 0], [-1, 1, 0]]) / 2).astype(np.float32)
    return ObjectNode(node_id, label, {label: 1.0}, pts, np.zeros((4, 3), np.uint8), c,
                      np.stack([pts.min(0), pts.max(0)]).astype(np.float64), oriented_box(pts),
                      np.ones(4, np.float32) / 2, tuple(range(views)), views,
                      tuple(View(i, (0, 0, 8, 8), 64, 1.0) for i in range(views)))


NODES = [node("O0", "dining table", (0, 0, 0.4), 1.0), node("O1", "cup", (0.1, 0, 0.8), 0.1),
         node("O2", "chair", (0.9, 0, 0.45), 0.5), node("O3", "refrigerator", (4, 0, 0.9), 0.7, views=5)]


def png(value: int) -> bytes:
    buf = io.BytesIO()
    Image.fromarray(np.full((8, 8, 3), value, np.uint8)).save(buf, format="PNG")
    return buf.getvalue()


def crops(n: ObjectNode) -> list[bytes]:
    return [png(10 * v.frame) for v in n.best_views]


class Recording:
    """Passes requests to an inner model and records them."""

    def __init__(self, inner):
        self.inner, self.asked = inner, []

    @property
    def name(self) -> str:
        return "test:recording/" + self.inner.name

    def chat(self, request: ChatRequest) -> ChatResponse:
        self.asked.append(request)
        return self.inner.chat(request)


def test_describe_then_summarise_with_the_prior_mock(prior_llm):
    llm = Recording(prior_llm)
    out = annotate(llm, NODES, crops, max_views=3, concurrency=1)
    assert list(out) == ["O0", "O1", "O2", "O3"]
    describe = [r for r in llm.asked if r.template == "object_describe@1"]
    summary = [r for r in llm.asked if r.template == "object_summary@1"]
    assert len(describe) == 3 * 4 and len(summary) == 4 and len(llm.asked) == 16
    cup_req = [r for r in describe if "The image shows a cup." in r.prompt]
    assert len(cup_req) == 3
    assert "Objects near it: dining table, chair, refrigerator." in cup_req[0].prompt
    assert [m.images for m in cup_req[0].messages][-1] == (png(0),)
    cup_summary = next(r for r in summary if "same cup:" in r.prompt)
    assert "These 3 descriptions" in cup_summary.prompt and not any(m.images for m in cup_summary.messages)
    cup = out["O1"]
    assert isinstance(cup, NodeAttributes) and cup.errors == ()
    assert cup.operable is True and cup.affordances == ("pick up",) and cup.attributes == ("cup",)
    assert cup.state == "normal" and "the cup is near the dining table" in cup.predicates
    assert len(cup.descriptions) == 3 and json.loads(cup.description)["operable"] is True
    assert out["O3"].operable is False and out["O0"].affordances == ("use",)


class Failing:
    """Fails every summary, and the describe call of the second view."""

    name = "test:failing"

    def chat(self, request: ChatRequest) -> ChatResponse:
        if request.template == "object_summary@1":
            raise LLMError("server gone")
        if request.messages[-1].images == (png(10),):
            raise LLMTimeout("no answer in 30 s")
        return ChatResponse('Sure! ```json\n{"State": "closed", "predicates": "near the wall", '
                            '"attributes": {"colour": "white"}}\n```')


def test_failures_are_recorded_not_raised_and_fields_fall_back_to_the_descriptions():
    out = annotate(Failing(), NODES[3:], crops, max_views=3)
    fridge = out["O3"]
    assert fridge.errors == ("describe view 1: no answer in 30 s", "summary: server gone")
    assert fridge.description == "" and len(fridge.descriptions) == 2
    assert fridge.state == "closed" and fridge.predicates == ("near the wall",)
    assert fridge.attributes == ("colour: white",)
    assert fridge.operable is False  # from its label and size: no model said


def test_a_node_without_crops_and_unreadable_answers_are_recorded():
    class Prose:
        name = "test:prose"

        def chat(self, request):
            return ChatResponse("It is a cup.")

    out = annotate(Prose(), [NODES[1], NODES[0]], lambda n: [] if n.id == "O0" else crops(n), max_views=1)
    assert out["O0"].errors == ("no crops of the node's views: nothing to describe",)
    assert out["O1"].errors == ("describe view 0: no JSON object in answer 'It is a cup.'",
                                "summary: no JSON object in answer 'It is a cup.'")
    assert out["O1"].operable is True  # is_operable: a 10 cm cup


def test_lenient_parsing_and_nearby_labels():
    assert parse_answer('{"state": ["open", "empty"], "operable": "Yes", "affordances": "open, fill"}') == {
        "state": "open, empty", "operable": True, "affordances": ["open", "fill"]}
    assert parse_answer("no json here") is None and parse_answer("{broken") is None
    assert nearby_labels(NODES)[1] == ["dining table", "chair", "refrigerator"]
    assert nearby_labels(NODES[:1]) == [[]]


def test_crops_come_from_the_colour_the_build_read(tmp_path):
    from sensors.camera import Intrinsics
    from sensors.dataset import DatasetReader, DatasetWriter
    from sensors.frame import Frame
    from sg_pipeline.build import _crops

    cam = Intrinsics(16, 12, fx=15.0, fy=15.0, cx=7.5, cy=5.5, depth_min=0.2, depth_max=6.0, name="test")
    writer = DatasetWriter(tmp_path / "ds", cam)
    rgb = np.full((12, 16, 3), 40, np.uint8)
    for i in range(3):
        writer.write(Frame(i, 0.1 * i, rgb, np.ones((12, 16), np.float32), None, None, np.eye(4), cam.K))
        writer.write_noisy(i, rgb=rgb + 100)
    writer.close(np.stack([np.eye(4)] * 3), np.array([0.0, 0.1, 0.2]))
    reader, n = DatasetReader(tmp_path / "ds"), NODES[0]
    for noisy, value in ((False, 40), (True, 140)):
        images = [np.asarray(Image.open(io.BytesIO(b))) for b in _crops(reader, noisy, [n], 2)(n)]
        assert len(images) == 3 and all(im.shape == (8, 8, 3) and (im == value).all() for im in images), noisy
