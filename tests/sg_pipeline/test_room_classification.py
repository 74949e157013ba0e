import threading

import pytest

from sg_pipeline.errors import ConfigError, LLMError
from sg_pipeline.llm.cache import CachedLLM
from sg_pipeline.llm.port import ChatRequest, ChatResponse, Message
from sg_pipeline.room_classification import PollingConfig, RoomQuery, classify_direct, classify_polling


class Scripted:
    """Answers each room's prompts from a script, round by round; records what it was asked."""

    name = "test:scripted"

    def __init__(self, script):
        self.script = script  # room key -> list of answers (str, or an exception to raise)
        self.asked: list[ChatRequest] = []

    def chat(self, request):
        self.asked.append(request)
        room = next(line[6:] for line in request.prompt.splitlines() if line.startswith("Room: "))
        if "Task: describe the room" in request.prompt:
            return ChatResponse(f"description of {room}")
        answers = self.script[room]
        a = answers[(request.seed or 0) % len(answers)]
        if isinstance(a, Exception):
            raise a
        return ChatResponse(a)


ROOMS = [RoomQuery("r1", ("toilet", "sink")), RoomQuery("r2", ("bed", "desk")), RoomQuery("r3", ("cup",))]
TYPICAL = ["bathroom", "bedroom", "home_office"]


def test_unanimous_votes_label_a_room_and_split_votes_describe_it():
    llm = Scripted({"r1": ["bathroom"] * 5, "r2": ["bedroom", "Home office", "bedroom", "bedroom", "bedroom"],
                    "r3": ["kitchen", "bathroom", "bathroom", "bathroom", "bathroom"]})
    out = classify_polling(llm, ROOMS, TYPICAL, PollingConfig(rounds=5, concurrency=1))
    assert [r.label for r in out] == ["bathroom", None, None]
    assert out[1].votes == {"bedroom": 4, "home_office": 1} and out[1].description == "description of r2"
    assert out[2].invalid == 1 and out[2].votes == {"bathroom": 4}
    assert out[0].description is None
    # Five rounds per room, each with its own seed, plus one description per unlabeled room.
    polls = [r for r in llm.asked if r.template == "room_poll@1"]
    assert len(polls) == 15 and sorted({r.seed for r in polls}) == [0, 1, 2, 3, 4]
    assert sum(r.template == "room_describe@1" for r in llm.asked) == 2


def test_k_of_l_agreement():
    llm = Scripted({"r1": ["bathroom"] * 5, "r2": ["bedroom", "Home office", "bedroom", "bedroom", "bedroom"],
                    "r3": ["cup?"] * 5})
    out = classify_polling(llm, ROOMS, TYPICAL, PollingConfig(rounds=5, agreement=4, describe=False))
    assert [r.label for r in out] == ["bathroom", "bedroom", None]
    assert out[1].label_at(5) is None and out[1].label_at(3) == "bedroom"
    with pytest.raises(ConfigError, match="agreement = 6"):
        PollingConfig(rounds=5, agreement=6)


def test_failed_calls_are_recorded_not_raised():
    llm = Scripted({"r1": [LLMError("HTTP 500 after 4 retries")] * 5, "r2": ["bedroom"] * 5,
                    "r3": ["bathroom", LLMError("timeout"), "bathroom", "bathroom", "bathroom"]})
    out = classify_polling(llm, ROOMS, TYPICAL, PollingConfig(rounds=5, describe=False))
    assert out[0].label is None and out[0].failed == 5 and "HTTP 500" in out[0].errors[0]
    assert out[1].label == "bedroom"
    assert out[2].label is None and out[2].failed == 1 and out[2].votes == {"bathroom": 4}


def test_direct_uses_the_full_label_set():
    llm = Scripted({"r1": ["bathroom"], "r2": ["It's a bedroom."], "r3": ["no idea"]})
    out = classify_direct(llm, ROOMS, ["bathroom", "bedroom", "kitchen", "living_room"])
    assert [r.label for r in out] == ["bathroom", "bedroom", None]
    assert "Choose one of: bathroom, bedroom, kitchen, living room." in llm.asked[0].prompt
    assert "The room contains: 1 sink, 1 toilet." in llm.asked[0].prompt


def test_cache_answers_a_rerun_without_requests(tmp_path):
    llm = Scripted({"r1": ["bathroom"] * 5, "r2": ["bedroom"] * 5, "r3": ["bathroom"] * 5})
    first = classify_polling(CachedLLM(llm, tmp_path), ROOMS, TYPICAL)
    sent = len(llm.asked)
    cached = CachedLLM(llm, tmp_path)
    again = classify_polling(cached, ROOMS, TYPICAL)
    assert len(llm.asked) == sent and cached.stats.misses == 0 and cached.stats.hits == 15
    assert again == first


class _Held:
    """Answers once `release` is set, counting what it was sent."""

    name = "test:held"

    def __init__(self):
        self.started, self.release, self.sent = threading.Event(), threading.Event(), 0

    def chat(self, request):
        self.sent += 1
        self.started.set()
        self.release.wait(30)
        return ChatResponse("bathroom", model="held")


def test_a_request_already_being_sent_is_waited_for_not_sent_again(tmp_path):
    """Two threads asking the same thing at once: one request goes out, the other caller gets its
    answer from the cache (before, both were sent, and the counts depended on the threads' timing)."""
    llm = _Held()
    cached, request = CachedLLM(llm, tmp_path), ChatRequest((Message("user", "room?"),), template="t@1", seed=3)
    answers = []
    threads = [threading.Thread(target=lambda: answers.append(cached.chat(request))) for _ in range(2)]
    threads[0].start()
    llm.started.wait(30)  # the first caller's request is out
    threads[1].start()
    threads[1].join(0.2)
    llm.release.set()
    for t in threads:
        t.join(30)
    assert llm.sent == 1 and (cached.stats.hits, cached.stats.misses) == (1, 1)
    assert sorted((a.text, a.cached) for a in answers) == [("bathroom", False), ("bathroom", True)]


def test_the_waiter_sends_the_request_itself_when_the_first_call_fails(tmp_path):
    class FailsOnce(_Held):
        def chat(self, request):
            if self.sent == 0:
                self.sent += 1
                self.started.set()
                self.release.wait(30)
                raise LLMError("backend down")
            self.sent += 1
            return ChatResponse("bathroom", model="held")

    llm = FailsOnce()
    cached, request = CachedLLM(llm, tmp_path), ChatRequest((Message("user", "room?"),), template="t@1")
    got: dict[str, object] = {}

    def ask(name):
        try:
            got[name] = cached.chat(request).text
        except LLMError as e:
            got[name] = str(e)

    first, waiter = (threading.Thread(target=ask, args=(n,)) for n in ("first", "waiter"))
    first.start()
    llm.started.wait(30)  # the first call is out; the waiter comes while it is
    waiter.start()
    waiter.join(0.2)
    llm.release.set()
    first.join(30), waiter.join(30)
    assert got == {"first": "backend down", "waiter": "bathroom"} and llm.sent == 2
    assert (cached.stats.hits, cached.stats.misses) == (0, 2) and not cached._sending


def test_cache_key_changes_with_template_version_and_seed():
    msgs = (Message("user", "hi"),)
    base = ChatRequest(msgs, template="room_poll@1", seed=0)
    keys = {base.key("b"), ChatRequest(msgs, template="room_poll@2", seed=0).key("b"),
            ChatRequest(msgs, template="room_poll@1", seed=1).key("b"), base.key("other backend")}
    assert len(keys) == 4
    assert base.key("b") == ChatRequest(msgs, template="room_poll@1", seed=0).key("b")


def test_the_pipelines_room_types_are_the_generators():
    # sg_pipeline may not import scenes, so it keeps its own copy of the 19 types: they must agree.
    from scenes.room_types import STANFORD_ROOM_TYPES
    from sg_pipeline.room_classification import HOME_ROOM_TYPES, TYPICAL_ROOM_TYPES, RoomAnnotationConfig

    assert HOME_ROOM_TYPES == STANFORD_ROOM_TYPES
    assert set(TYPICAL_ROOM_TYPES) < set(HOME_ROOM_TYPES)
    with pytest.raises(ValueError, match=r"typical room labels \['attic'\] are not among the labels"):
        RoomAnnotationConfig(typical=("attic", "kitchen"))
    with pytest.raises(ValueError, match="method 'vote': must be one of polling, direct"):
        RoomAnnotationConfig(method="vote")


def test_annotate_rooms_labels_by_one_method_and_keeps_the_other():
    from sg_pipeline.room_classification import RoomAnnotationConfig, annotate_rooms

    script = {"r1": ["bathroom"] * 5, "r2": ["bedroom", "home office"] * 3, "r3": ["kitchen"] * 5}
    labels = ("bathroom", "bedroom", "home_office", "kitchen")
    both = annotate_rooms(Scripted(script), ROOMS, RoomAnnotationConfig(labels=labels, typical=tuple(TYPICAL),
                                                                       cues="objects", compare_cues=False,
                                                                       polling=PollingConfig(concurrency=1)))
    assert [a.label for a in both] == ["bathroom", None, None]  # polling: r3's kitchen is no typical label
    assert [a.direct.label for a in both] == ["bathroom", "bedroom", "kitchen"]
    assert both[1].polled.description == "description of r2"
    llm = Scripted(script)
    direct = annotate_rooms(llm, ROOMS, RoomAnnotationConfig(method="direct", compare=False, labels=labels,
                                                             typical=tuple(TYPICAL), cues="objects",
                                                             compare_cues=False))
    assert [a.label for a in direct] == ["bathroom", "bedroom", "kitchen"]
    assert all(a.polled is None and a.other is None for a in direct)
    assert len(llm.asked) == 3  # one query per room, no polling rounds
    assert annotate_rooms(llm, [], RoomAnnotationConfig()) == []


def test_both_prompt_variants_side_by_side_and_the_structure_prompt_shows_the_cues():
    from sg_pipeline.room_classification import RoomAnnotationConfig, annotate_rooms
    from sg_pipeline.room_structure import RoomStructure

    stairs = RoomStructure(6.0, 4.0, 1.5, 1, 0, True, 0, 2, (("picture",),))
    rooms = [RoomQuery("r1", ("toilet", "sink")), RoomQuery("r4", ("picture",), stairs)]
    llm = Scripted({"r1": ["bathroom"] * 5, "r4": ["corridor"] * 5})
    config = RoomAnnotationConfig(method="direct", compare=False, labels=("bathroom", "corridor", "staircase"),
                                  typical=("bathroom",), typical_structure=("bathroom",))
    with pytest.raises(ConfigError, match="room 'r1' has no structure cues for the structure prompt"):
        annotate_rooms(llm, rooms, config)
    rooms[0] = RoomQuery("r1", ("toilet", "sink"), RoomStructure(4.0, 2.0, 2.0, 1, 0, False, 0, 2))
    llm.asked.clear()
    out = annotate_rooms(llm, rooms, config)
    assert [a.cues for a in out] == ["structure", "structure"] and set(out[1].by_cues) == {"structure", "objects"}
    assert out[1].by_cues["objects"].direct.label == "corridor" and out[1].by_cues["objects"].polled is None
    asked = sorted(r.template for r in llm.asked)
    assert asked == ["room_classify@1", "room_classify@1", "room_classify_structure@1", "room_classify_structure@1"]
    text = next(r.prompt for r in llm.asked if r.template.startswith("room_classify_structure") and "r4" in r.prompt)
    assert "Floor area: 6.0 square metres." in text and "Stairs in the room: yes." in text
    assert "about 4.0 m long and 1.5 m wide (elongation 2.7)" in text and "Next to: a room with picture." in text
    assert "Floor: the ground floor, of 2 floors." in text
    with pytest.raises(ConfigError, match="cues 'walls': must be one of objects, structure"):
        RoomAnnotationConfig(cues="walls")
