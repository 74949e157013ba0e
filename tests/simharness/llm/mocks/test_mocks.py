import json
import math
from dataclasses import replace

import pytest

import prompts
from sg_pipeline.errors import LLMError, ReplayMissError
from sg_pipeline.llm.parsing import is_hedge, parse_label
from sg_pipeline.llm.port import ChatRequest, Message
from sg_pipeline.room_structure import RoomStructure, structure_text
from simharness.errors import UsageError
from simharness.llm.backends import LLMOptions, make_llm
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
    assert r.structure is None
    cues = RoomStructure(7.0, 5.8, 1.2, 3, 1, True, 1, 2, (("bed", "nightstand"), (), ()))
    got = read(_structure_poll(["picture"], cues).prompt)
    assert got.structure == replace(cues, neighbours=((), (), ("bed", "nightstand")))  # sorted, as listed


def _structure_poll(objects, structure, seed=0, labels=LABELS, temperature=0.1):
    p = prompts.render("room_poll_structure", room="seed1/R2", objects=prompts.format_objects(objects),
                       structure=structure_text(structure), labels=", ".join(x.replace("_", " ") for x in labels))
    return ChatRequest((Message("system", p.system), Message("user", p.user)), seed=seed, template=p.template,
                       temperature=temperature)


EXACT = PriorConfig(hallucination_rate=0.0, malformed_rate=0.0, hedge_rate=0.0)
TV = ["living_room", "television_room", "bathroom"]


def test_prior_is_deterministic_per_request_and_rounds_differ_on_ambiguous_rooms():
    llm = PriorLLM()
    req = _poll(["couch", "tv", "coffee table"], labels=TV)
    assert llm.chat(req).text == llm.chat(req).text
    votes = {parse_label(llm.chat(_poll(["couch", "tv", "coffee table"], seed=s, labels=TV)).text, TV)
             for s in range(40)}
    assert {"living_room", "television_room"} <= votes
    clear = {parse_label(llm.chat(_poll(["toilet", "sink", "bathtub"], seed=s)).text, LABELS) for s in range(40)}
    assert clear <= {"bathroom", None} and "bathroom" in clear


def test_agreement_tracks_the_posterior():
    # Votes are draws from the (tempered) posterior: a room the model is 72% sure of gets about
    # that share of the votes, so five of five agree about 0.72 ** 5 of the time, a clear one always.
    llm = PriorLLM(EXACT)
    dist = llm.distribution({"couch", "tv", "coffee table"}, TV, 0.1)
    votes = [parse_label(llm.chat(_poll(["couch", "tv", "coffee table"], seed=s, labels=TV)).text, TV)
             for s in range(400)]
    share = votes.count("living_room") / len(votes)
    assert 0.7 < dist["living_room"] < 0.95 and abs(share - dist["living_room"]) < 0.06
    assert llm.distribution({"toilet", "sink", "bathtub"}, LABELS, 0.1)["bathroom"] > 0.99
    # Temperature acts on log-probabilities: colder is surer, and 0 is the argmax.
    assert llm.distribution({"couch", "tv"}, TV, 0.05)["living_room"] > dist["living_room"]
    assert llm.distribution({"couch", "tv"}, TV, 0.0)["living_room"] == 1.0


def test_evidence_counts_for_and_against_and_common_objects_weigh_little():
    llm = PriorLLM(EXACT)
    kitchen = {"oven", "refrigerator", "counter", "sink"}

    def odds(objects, a="kitchen", b="bathroom"):  # log-odds of type a against type b
        lp = llm.log_posterior(objects)
        return lp[a] - lp[b]

    assert math.exp(llm.log_posterior(kitchen)["kitchen"]) > 0.95
    assert odds(kitchen | {"toilet"}) < odds(kitchen) - 4  # a toilet argues against a kitchen
    assert abs(odds(kitchen | {"picture"}) - odds(kitchen)) < 0.5  # a picture hangs anywhere
    assert abs(odds({"toilet"} | {"radiator"}, "bathroom", "corridor") - odds({"toilet"}, "bathroom", "corridor")) < 0.5
    # A bedroom without its bed is less of a bedroom (the absence of what a type expects counts,
    # softly: a nightstand and a wardrobe still say bedroom).
    blind = PriorLLM(replace(EXACT, absence_weight=0.0))
    lp, lp_blind = llm.log_posterior({"nightstand", "wardrobe"}), blind.log_posterior({"nightstand", "wardrobe"})
    assert lp["bedroom"] - lp["closet"] < lp_blind["bedroom"] - lp_blind["closet"] - 1.0
    assert max(lp, key=lp.get) == "bedroom"


def test_a_room_with_stairs_and_nothing_else_is_a_staircase():
    llm = PriorLLM(EXACT)
    stairs = RoomStructure(8.0, 4.0, 2.0, 1, 0, True, 0, 2)
    post = llm.log_posterior((), stairs)
    assert max(post, key=post.get) == "staircase" and math.exp(post["staircase"]) > 0.9
    # The same room with no stairs seen is not (the check can fail), and from objects alone the
    # model cannot tell.
    post = llm.log_posterior((), replace(stairs, stairs=False))
    assert max(post, key=post.get) != "staircase"
    # End to end: the structure prompt's text is all the model reads.
    labels = ["staircase", "corridor", "bedroom"]
    answers = {parse_label(llm.chat(_structure_poll([], stairs, seed=s, labels=labels)).text, labels)
               for s in range(10)}
    assert answers == {"staircase"}


def test_two_functions_in_one_room_split_the_votes():
    llm = PriorLLM(EXACT)
    # The open-plan kitchen and dining room of the demo's seed 1, as its build found it.
    diner = ["book", "bowl", "chair", "counter", "cup", "dining table", "oven", "picture", "potted plant", "radiator",
             "refrigerator", "sink", "towel", "vase"]
    post = llm.hypotheses(diner)
    assert max(post, key=post.get) == ("kitchen", "dining_room")
    labels = ["kitchen", "dining_room", "bathroom"]
    votes = [parse_label(llm.chat(_poll(diner, seed=s, labels=labels)).text, labels) for s in range(60)]
    assert votes.count("kitchen") > 10 and votes.count("dining_room") > 10
    assert "serves both as a kitchen and as a dining room" in llm.chat(ChatRequest((Message("user", _describe(
        diner)),))).text


def _describe(objects):
    return prompts.render("room_describe", room="seed1/R2", objects=prompts.format_objects(objects),
                          votes="kitchen 2, dining room 3").user


def test_prior_fault_rates():
    bad = PriorLLM(PriorConfig(malformed_rate=1.0))
    assert all(parse_label(bad.chat(_poll(["toilet"], seed=s)).text, LABELS) is None for s in range(20))
    liar = PriorLLM(PriorConfig(hallucination_rate=1.0, malformed_rate=0.0))
    answers = [liar.chat(_poll(["toilet"], seed=s)).text for s in range(20)]
    assert all(parse_label(a, LABELS) is None for a in answers) and all(a for a in answers)
    # A hedge names two types and is an invalid vote; the model hedges on close calls only.
    hedger = PriorLLM(PriorConfig(hallucination_rate=0.0, malformed_rate=0.0, hedge_rate=1.0))
    close = [hedger.chat(_poll(["couch", "tv", "tv stand"], seed=s, labels=TV)).text for s in range(20)]
    assert all(is_hedge(a, TV) and parse_label(a, TV) is None for a in close)
    clear = [hedger.chat(_poll(["toilet", "sink", "bathtub"], seed=s)).text for s in range(20)]
    assert not any(is_hedge(a, LABELS) for a in clear)
    assert bad.name != liar.name != hedger.name  # settings are part of the cache identity
    with pytest.raises(UsageError, match="malformed_rate = 2"):
        PriorConfig(malformed_rate=2)


def test_profiles_simulate_a_weaker_and_a_stronger_model():
    weak, default, strong = (make_llm(n) for n in ("prior:weak", "prior", "prior:strong"))
    assert len({weak.name, default.name, strong.name}) == 3 and default.name.startswith("mock:prior@2(")
    sure = [math.exp(m.log_posterior({"bed", "nightstand"})["bedroom"]) for m in (weak, default, strong)]
    assert sure == sorted(sure) and sure[0] < sure[2] - 0.05
    assert make_llm("prior", LLMOptions(malformed_rate=0.2, hedge_rate=0.5)).config.malformed_rate == 0.2
    with pytest.raises(UsageError, match="unknown prior mock profile 'strnog'. Did you mean 'strong'"):
        make_llm("prior:strnog")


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
    # Room prompts are kept, for `mock-llm rates`.
    assert json.loads(lines[1])["prompt"] == reqs[0].prompt and json.loads(lines[1])["temperature"] == 0.1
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
