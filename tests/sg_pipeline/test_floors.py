"""Tests of `sg_pipeline.floors`: room heights, floors by gap clustering, and floor descriptions
through the LLM port (a failed call is returned, never raised)."""

from __future__ import annotations

import math
import threading

import pytest

from sg_pipeline.errors import ConfigError, LLMError
from sg_pipeline.floors import Floor, FloorsConfig, cluster_floors, describe_floors, room_height
from sg_pipeline.llm.port import ChatRequest, ChatResponse


class Answering:
    """Answers every floor prompt with one text (padded, as models do); records what it was asked."""

    name = "test:answering"

    def __init__(self, text: str = "  The sleeping area, with two bedrooms.\n", fail_on: str | None = None) -> None:
        self.text = text
        self.fail_on = fail_on  # a "Floor: ..." key whose call fails
        self.asked: list[ChatRequest] = []
        self._lock = threading.Lock()

    def chat(self, request: ChatRequest) -> ChatResponse:
        with self._lock:
            self.asked.append(request)
        if self.fail_on is not None and f"Floor: {self.fail_on}\n" in request.prompt:
            raise LLMError(f"server down for {self.fail_on}")
        return ChatResponse(self.text)


class Failing:
    name = "test:failing"

    def chat(self, request: ChatRequest) -> ChatResponse:
        raise LLMError("HTTP 503: overloaded")


def test_cluster_floors_splits_at_gaps():
    heights = [0.02, 3.01, 0.0, 2.95, 0.05, 6.1]
    floors = cluster_floors(heights)
    assert floors == [Floor(0, 0.02, (0, 2, 4)), Floor(1, pytest.approx(2.98), (1, 3)), Floor(2, 6.1, (5,))]
    assert floors[1].elevation == pytest.approx(2.98)
    # Every room on exactly one floor; lowest floor first.
    assert sorted(k for f in floors for k in f.rooms) == list(range(len(heights)))
    assert [f.elevation for f in floors] == sorted(f.elevation for f in floors)


def test_cluster_floors_elevation_is_the_median():
    # Median, not mean: one high room (a mezzanine within the gap) does not pull the floor up.
    floors = cluster_floors([0.0, 0.0, 0.9, 0.1])
    assert len(floors) == 1 and floors[0].elevation == pytest.approx(0.05) and floors[0].rooms == (0, 1, 2, 3)
    # A chain of small steps stays one floor however far it reaches (single linkage).
    assert len(cluster_floors([0.0, 0.9, 1.8, 2.7])) == 1


def test_cluster_floors_gap():
    # A new floor starts only where consecutive heights are more than `gap` apart.
    assert [f.rooms for f in cluster_floors([0.0, 1.0])] == [(0, 1)]
    assert [f.rooms for f in cluster_floors([1.25, 0.0])] == [(1,), (0,)]
    assert [f.elevation for f in cluster_floors([1.25, 0.0])] == [0.0, 1.25]
    assert len(cluster_floors([0.0, 1.25, 2.9], FloorsConfig(gap=2.0))) == 1
    assert [f.rooms for f in cluster_floors([0.0, 1.25, 2.9], FloorsConfig(gap=1.5))] == [(0, 1), (2,)]


def test_cluster_floors_edge_cases():
    assert cluster_floors([]) == []
    assert cluster_floors([4.2]) == [Floor(0, 4.2, (0,))]
    # Ties keep their input order within a floor.
    assert cluster_floors([1.0, 1.0, 1.0])[0].rooms == (0, 1, 2)
    with pytest.raises(ConfigError, match=r"room heights \[0\.0, nan\]: must be finite metres"):
        cluster_floors([0.0, math.nan])
    with pytest.raises(ConfigError, match=r"room heights \[inf\]: must be finite metres"):
        cluster_floors([math.inf])


def test_room_height():
    # The low quartile of the object bottoms (linear interpolation).
    assert room_height([0.0, 0.1, 0.2, 1.5], fallback=9.0) == pytest.approx(0.075)
    # Wall-mounted or shelved items above a quarter of the objects do not lift the room.
    assert room_height([0.02, 0.03, 0.01, 1.4, 0.8], fallback=9.0) == pytest.approx(0.02)
    # Non-finite bottoms are ignored; no (finite) bottoms give the fallback.
    assert room_height([math.nan, 0.2, 0.2], fallback=9.0) == pytest.approx(0.2)
    assert room_height([], fallback=2.9) == 2.9
    assert room_height([math.nan, math.inf], fallback=2.9) == 2.9
    # The quantile is configurable.
    assert room_height([0.0, 0.1, 0.2, 1.5], 9.0, FloorsConfig(quantile=0.0)) == 0.0
    assert room_height([0.0, 0.1, 0.2, 1.5], 9.0, FloorsConfig(quantile=1.0)) == 1.5
    assert isinstance(room_height([0.5], 0.0), float)


@pytest.mark.parametrize("kwargs, message", [
    ({"gap": 0.0}, r"FloorsConfig.gap = 0.0: must be > 0 metres"),
    ({"gap": -1.0}, r"FloorsConfig.gap = -1.0: must be > 0 metres"),
    ({"gap": math.nan}, r"FloorsConfig.gap = nan"),
    ({"gap": math.inf}, r"FloorsConfig.gap = inf"),
    ({"quantile": -0.1}, r"FloorsConfig.quantile = -0.1: must be in \[0, 1\]"),
    ({"quantile": 1.5}, r"FloorsConfig.quantile = 1.5: must be in \[0, 1\]"),
    ({"quantile": math.nan}, r"FloorsConfig.quantile = nan"),
])
def test_floors_config_validation(kwargs, message):
    with pytest.raises(ConfigError, match=message):
        FloorsConfig(**kwargs)


def test_floors_config_defaults():
    cfg = FloorsConfig()
    assert (cfg.gap, cfg.quantile) == (1.0, 0.25)
    FloorsConfig(gap=0.01, quantile=0.0)
    FloorsConfig(quantile=1.0)


def test_describe_floors_answers_one_sentence_per_floor():
    llm = Answering()
    out = describe_floors(llm, [("F0", ["bedroom", "bathroom", "bedroom"]), ("F1", [])], temperature=0.3, seed=7)
    assert out == [("The sleeping area, with two bedrooms.", None)] * 2
    assert len(llm.asked) == 2
    by_floor = {next(line for line in r.prompt.splitlines() if line.startswith("Floor: ")): r for r in llm.asked}
    assert set(by_floor) == {"Floor: F0", "Floor: F1"}
    f0, f1 = by_floor["Floor: F0"], by_floor["Floor: F1"]
    assert "Task: describe the floor." in f0.prompt
    assert "The floor has these rooms: 1 bathroom, 2 bedrooms." in f0.prompt
    assert "The floor has these rooms: no rooms." in f1.prompt  # never "no objects"
    for r in (f0, f1):
        assert (r.template, r.temperature, r.seed, r.max_tokens) == ("floor_annotate@1", 0.3, 7, 96)
        assert [m.role for m in r.messages] == ["system", "user"]


def test_describe_floors_returns_failures():
    assert describe_floors(Failing(), [("F0", ["kitchen"]), ("F1", ["bedroom"])]) == [
        (None, "HTTP 503: overloaded"), (None, "HTTP 503: overloaded")]
    # One failed floor leaves the others described, in order.
    out = describe_floors(Answering("A floor.", fail_on="F1"), [("F0", ["kitchen"]), ("F1", ["bedroom"]),
                                                                 ("F2", ["attic"])], concurrency=1)
    assert out == [("A floor.", None), (None, "server down for F1"), ("A floor.", None)]
    assert describe_floors(Failing(), []) == []
