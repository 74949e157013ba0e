"""The `prior` mock's knowledge: what it covers, that it is its own, and the rates a recording gives it.

The mock must stay an independent model of homes: its modules import no generator table and no
reference statistics (checked on their source, as `tests/sg_pipeline/test_no_ground_truth.py`
checks the oracle segmenter's imports), and answering opens no such file (every file open traced
through Python's audit hook).
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from audit import imports, traced_opens

import prompts
from scenes.catalog import CATEGORIES
from sg_pipeline.llm.port import ChatRequest, Message
from sg_pipeline.room_classification import HOME_ROOM_TYPES
from sg_pipeline.room_structure import RoomStructure, structure_text
from simharness.llm.mocks import PriorConfig, PriorLLM, RecordingLLM, knowledge as kb
from simharness.llm.mocks.rates import classify_answer, measure_rates

ROOT = Path(__file__).resolve().parents[4]
#: The modules the room mock is made of.
MOCK_MODULES = ("simharness/llm/mocks/prior.py", "simharness/llm/mocks/knowledge.py",
                "simharness/llm/mocks/reading.py", "simharness/llm/mocks/rates.py")
#: What the generator samples from and what it is calibrated to: the mock must know none of it.
FORBIDDEN = ("scenes.room_types", "scenes.catalog", "scenes.stats", "scenes.reference", "scenes.program",
             "scenes.placement", "scenes.stanford", "scenes.data")

#: The 80 classes of the COCO detection set: what an off-the-shelf detector reports.
COCO = ("person", "bicycle", "car", "motorcycle", "airplane", "bus", "train", "truck", "boat", "traffic light",
        "fire hydrant", "stop sign", "parking meter", "bench", "bird", "cat", "dog", "horse", "sheep", "cow",
        "elephant", "bear", "zebra", "giraffe", "backpack", "umbrella", "handbag", "tie", "suitcase", "frisbee",
        "skis", "snowboard", "sports ball", "kite", "baseball bat", "baseball glove", "skateboard", "surfboard",
        "tennis racket", "bottle", "wine glass", "cup", "fork", "knife", "spoon", "bowl", "banana", "apple",
        "sandwich", "orange", "broccoli", "carrot", "hot dog", "pizza", "donut", "cake", "chair", "couch",
        "potted plant", "bed", "dining table", "toilet", "tv", "laptop", "mouse", "remote", "keyboard",
        "cell phone", "microwave", "oven", "toaster", "sink", "refrigerator", "book", "clock", "vase", "scissors",
        "teddy bear", "hair drier", "toothbrush")


def test_every_generated_category_and_every_coco_class_has_knowledge():
    assert len(COCO) == 80 and len(set(COCO)) == 80
    generated = {c.name for c in CATEGORIES}
    assert {"radiator", "coat rack", "umbrella stand", "keys", "console table"} <= generated
    missing = sorted((generated | set(COCO)) - set(kb.OBJECTS))
    assert missing == []
    assert kb.ROOM_TYPES == HOME_ROOM_TYPES
    for name, row in kb.OBJECTS.items():
        assert set(row) <= set(kb.ROOM_TYPES) | {"_"} and "_" in row, name
        assert all(0 < p < 1 for p in row.values()), name
    for table, bins in ((kb.ELONGATION, 3), (kb.WIDTH, 3), (kb.CONNECTIONS, 5)):
        assert all(len(v) == bins and abs(sum(v) - 1) < 1e-9 for v in table.values())
    assert set(kb.AREA) == set(kb.ROOM_TYPES) == set(kb.ROOM_BASE_RATE)
    assert all(set(pair) <= set(kb.ROOM_TYPES) for pair in kb.TWO_FUNCTIONS)


def forbidden_imports(path: str, source: str) -> list[str]:
    """``path:line module`` of every import in `source` of a generator or reference module."""
    return [f"{path}:{line} {n}" for line, module, names in imports(source)
            for n in (module, *(f"{module}.{name}" for name in names)) if n == "scenes" or n.startswith(FORBIDDEN)]


def test_the_mock_imports_no_generator_table_and_no_reference_statistics():
    found = [hit for rel in MOCK_MODULES for hit in forbidden_imports(rel, (ROOT / rel).read_text())]
    assert found == []


def test_the_import_audit_catches_a_planted_import():
    planted = (ROOT / MOCK_MODULES[0]).read_text() + "\nfrom scenes.room_types import ROOM_TYPES as _ROOMS\n"
    line = planted.count("\n")
    assert forbidden_imports("prior.py", planted) == [f"prior.py:{line} scenes.room_types",
                                                       f"prior.py:{line} scenes.room_types.ROOM_TYPES"]
    assert forbidden_imports("x.py", "import scenes.reference\nfrom scenes import catalog") == [
        "x.py:1 scenes.reference", "x.py:2 scenes", "x.py:2 scenes.catalog"]
    assert forbidden_imports("y.py", "from scenes.stats import table") == ["y.py:1 scenes.stats",
                                                                           "y.py:1 scenes.stats.table"]


def _reference_opened(run) -> list[str]:
    """The generator data files (scenes/data/) that `run()` opens."""
    with traced_opens() as opened:
        run()
    return sorted({p for p in opened if os.sep + os.path.join("scenes", "data") + os.sep in p})


def _ask(llm: PriorLLM) -> None:
    cues = RoomStructure(6.0, 4.0, 1.5, 2, 0, True, 0, 2, (("bed",),))
    for seed in range(3):
        p = prompts.render("room_classify_structure", room="r", objects="1 radiator, 1 coat rack",
                           structure=structure_text(cues), labels=", ".join(HOME_ROOM_TYPES))
        llm.chat(ChatRequest((Message("system", p.system), Message("user", p.user)), seed=seed, template=p.template))


def test_answering_opens_no_reference_statistics():
    assert _reference_opened(lambda: _ask(PriorLLM(PriorConfig(knowledge_blur=0.123)))) == []


def test_the_open_trace_catches_a_read_of_the_reference_statistics():
    from scenes.reference import reference

    def cheat():  # a mock that would read the generator's reference statistics as it answers
        reference.cache_clear()
        reference()
        _ask(PriorLLM())

    assert [Path(p).name for p in _reference_opened(cheat)] == ["stanford-3dsg-stats.json"]


@pytest.mark.parametrize("answer, kind", [
    ("Kitchen.", "valid"), ("It could be either a kitchen or a dining room.", "hedge"), ("garage", "off_list"),
    ("Conference room", "hallucination"), ("attic", "hallucination"), ("", "malformed"), ("{", "malformed"),
    ("As an AI, I cannot see the room.", "malformed"),
])
def test_answers_are_sorted_into_kinds(answer, kind):
    assert classify_answer(answer, ["kitchen", "dining_room", "bathroom"]) == kind


def test_rates_measured_from_a_recording_give_the_mock_back(tmp_path):
    config = PriorConfig(malformed_rate=0.06, hallucination_rate=0.04, hedge_rate=0.5)
    rec = RecordingLLM(PriorLLM(config), tmp_path / "rec.jsonl")
    rooms = [["couch", "tv", "tv stand"], ["toilet", "sink"], ["bed", "nightstand"], ["shelf", "box"],
             ["oven", "refrigerator", "counter"], ["picture", "radiator"]]
    for i, objects in enumerate(rooms * 25):
        p = prompts.render("room_classify", room=f"r{i}", objects=prompts.format_objects(objects),
                           labels=", ".join(HOME_ROOM_TYPES))
        for seed in range(2):
            rec.chat(ChatRequest((Message("system", p.system), Message("user", p.user)), seed=seed,
                                 template=p.template))
    rates = measure_rates(tmp_path / "rec.jsonl")
    assert rates.answers == 300 and rates.skipped == 0 and rates.backend == PriorLLM(config).name
    assert abs(rates.share("malformed") - 0.06) < 0.035 and abs(rates.share("hallucination") - 0.04) < 0.03
    assert 0.3 < rates.hedge_rate < 0.7 and 0 < rates.close_answers < 300
    assert rates.options()[0].startswith("--malformed-rate 0.0")
