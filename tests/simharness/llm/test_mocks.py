import json

import pytest

import prompts
from sg_pipeline.errors import LLMError, ReplayMissError
from sg_pipeline.llm.parsing import parse_label
from sg_pipeline.llm.port import ChatRequest, Message
from simharness.errors import UsageError
from simharness.llm.backends import make_llm
from simharness.llm.mocks import OracleLLM, PriorConfig, PriorLLM, RecordingLLM, ReplayLLM, RoomTruth
from simharness.llm.mocks.reading import read, singular

LABELS = ["bathroom", "bedroom", "kitchen", "living_room", "home_office"]


def _poll(objects, room="seed1/R2", seed=0, labels=LABELS):
    p = prompts.render("room_poll", room=room, objects=prompts.format_objects(objects),
                       labels=", ".join(x.replace("_", " ") for x in labels))
    return ChatRequest((Message("system", p.system), Message("user", p.user)), seed=seed, template=p.template)


def test_mocks_read_the_prompt_like_a_model():
    r = read(_poll(["chair", "chair", "potted plant", "wine glass", "wine glass", "shelf", "shelf"]).prompt)
    assert r.task == "vote" and r.room == "seed1/R2"
    assert dict(r.objects) == {"chair": 2, "potted plant": 1, "wine glass": 2, "shelf": 2}
    assert r.labels == ("bathroom", "bedroom", "kitchen", "living_room", "home_office")
    assert [singular(prompts.pluralize(w)) for w in ("couch", "box", "mouse", "teddy bear", "dining table")] == \
        ["couch", "box", "mouse", "teddy bear", "dining table"]


def test_prior_is_deterministic_per_request_and_rounds_differ_on_ambiguous_rooms():
    llm = PriorLLM()
    req = _poll(["bed", "desk", "laptop"])
    assert llm.chat(req).text == llm.chat(req).text
    votes = {parse_label(llm.chat(_poll(["bed", "desk", "laptop"], seed=s)).text, LABELS)
             for s in range(40)}
    assert {"bedroom", "home_office"} <= votes
    clear = {parse_label(llm.chat(_poll(["toilet", "sink", "bathtub"], seed=s)).text, LABELS) for s in range(40)}
    assert clear <= {"bathroom", None} and "bathroom" in clear


def test_prior_accuracy_is_a_measurement_of_its_own_knowledge():
    llm = PriorLLM(PriorConfig(hallucination_rate=0.0, malformed_rate=0.0))
    assert llm.distribution({"toilet", "sink"}, LABELS, 0.1)["bathroom"] > 0.99
    tv = llm.distribution({"couch", "tv"}, ["living_room", "television_room"], 0.1)
    assert 0.5 < tv["living_room"] < 0.99  # genuinely ambiguous to this model


def test_prior_fault_rates():
    bad = PriorLLM(PriorConfig(malformed_rate=1.0))
    assert all(parse_label(bad.chat(_poll(["toilet"], seed=s)).text, LABELS) is None for s in range(20))
    liar = PriorLLM(PriorConfig(hallucination_rate=1.0, malformed_rate=0.0))
    answers = [liar.chat(_poll(["toilet"], seed=s)).text for s in range(20)]
    assert all(parse_label(a, LABELS) is None for a in answers) and all(a for a in answers)
    assert bad.name != liar.name  # settings are part of the cache identity
    with pytest.raises(UsageError, match="malformed_rate = 2"):
        PriorConfig(malformed_rate=2)


def test_oracle_answers_the_truth_even_off_the_list():
    llm = OracleLLM({"seed1/R2": RoomTruth("corridor", "A corridor.")})
    assert llm.chat(_poll(["bench"])).text == "corridor"
    assert parse_label(llm.chat(_poll(["bench"])).text, LABELS) is None
    with pytest.raises(LLMError, match="no ground truth for room 'seed9/R1'"):
        llm.chat(_poll(["bench"], room="seed9/R1"))


def test_record_then_replay(tmp_path):
    path = tmp_path / "rec.jsonl"
    rec = RecordingLLM(PriorLLM(), path)
    reqs = [_poll(["bed"], seed=s) for s in range(3)]
    answers = [rec.chat(r).text for r in reqs]
    replay = ReplayLLM(path)
    assert replay.name == PriorLLM().name
    assert [replay.chat(r).text for r in reqs] == answers
    with pytest.raises(ReplayMissError, match="no recorded answer for this room_poll@1"):
        replay.chat(_poll(["bed"], seed=99))
    lines = path.read_text().splitlines()
    assert json.loads(lines[0]) == {"backend": PriorLLM().name} and len(lines) == 4
    with pytest.raises(UsageError, match="is of backend"):
        RecordingLLM(PriorLLM(PriorConfig(malformed_rate=0.5)), path)


def test_backends_by_name(tmp_path):
    assert make_llm("prior").name.startswith("mock:prior@")
    with pytest.raises(UsageError, match="Did you mean 'prior'"):
        make_llm("prio")
    with pytest.raises(UsageError, match="needs ground truth"):
        make_llm("oracle")
    with pytest.raises(UsageError, match="no recording at"):
        make_llm(f"replay:{tmp_path / 'missing.jsonl'}")
    with pytest.raises(UsageError, match="needs --llm-model"):
        make_llm("http://127.0.0.1:9/v1")
