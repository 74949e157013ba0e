"""The simulated detector: exact when perfect, error rates near the configured ones, files round trip."""

from __future__ import annotations

import io
import json
from dataclasses import replace

import numpy as np
import pytest
from PIL import Image

from sensors.detector import (DETECTOR_PRESETS, Detection, DetectorConfig, NoiseError, detect, detections_from_files,
                              detections_to_files, detector_preset, png_bytes)
from sensors.errors import DatasetError

WALL = 1
CLASSES = [3, 4, 5, 6]


def grid_frame(rows: int, cols: int, side: int, gap: int = 4) -> tuple[np.ndarray, np.ndarray, dict[int, int]]:
    """Squares of `side` pixels on a wall (semantic 1, instance 0); instance ids 1.. with classes cycling."""
    pitch = side + gap
    semantic = np.full((rows * pitch + gap, cols * pitch + gap), WALL, np.uint16)
    instance = np.zeros_like(semantic)
    truth = {}
    for k in range(rows * cols):
        r, c = divmod(k, cols)
        y, x = gap + r * pitch, gap + c * pitch
        instance[y:y + side, x:x + side] = k + 1
        semantic[y:y + side, x:x + side] = CLASSES[k % len(CLASSES)]
        truth[k + 1] = CLASSES[k % len(CLASSES)]
    return semantic, instance, truth


def matched(dets: list[Detection], instance: np.ndarray) -> dict[int, Detection]:
    """Each detection keyed by the instance most of its mask covers (spurious ones on background dropped)."""
    out = {}
    for d in dets:
        ids, counts = np.unique(instance[d.mask], return_counts=True)
        best = int(ids[np.argmax(counts)])
        if best:
            out[best] = d
    return out


def test_perfect_detector_is_exact():
    semantic, instance, truth = grid_frame(3, 4, 10)
    instance[0, 0] = 99  # a one-pixel instance is still an instance
    semantic[0, 0] = 5
    dets = detect(semantic, instance, detector_preset("perfect"), np.random.default_rng(0), categories=CLASSES,
                  ignore=[WALL])
    assert len(dets) == 13
    by_id = matched(dets, instance)
    for iid, d in by_id.items():
        assert np.array_equal(d.mask, instance == iid)
        assert d.category == (5 if iid == 99 else truth[iid])
        assert d.score == 1.0
        ys, xs = np.nonzero(d.mask)
        assert d.box == (xs.min(), ys.min(), xs.max() + 1, ys.max() + 1)
    assert [d.box for d in dets] == sorted(d.box for d in dets)  # equal scores: by box


def test_category_is_the_majority_and_ignored_categories_are_never_detected():
    semantic, instance, _ = grid_frame(1, 3, 10)
    semantic[4:7, 4:14] = 6  # 30 of instance 1's 100 pixels say 6, the rest 3
    semantic[instance == 2] = WALL
    dets = detect(semantic, instance, DetectorConfig(), np.random.default_rng(0), categories=CLASSES, ignore=[WALL])
    assert sorted((matched(dets, instance)[i].category, i) for i in matched(dets, instance)) == [(3, 1), (5, 3)]


def test_miss_rate_near_configured_and_small_instances_missed_more():
    config = replace(DETECTOR_PRESETS["yolov8-like"], spurious_rate=0.0)
    big = small = missed_big = missed_small = 0
    for seed in range(6):
        semantic, instance, _ = grid_frame(10, 20, 30, gap=3)                 # 200 instances of 900 px
        s_sem, s_inst, _ = grid_frame(10, 20, 8, gap=3)                       # 200 of 64 px
        s_inst[s_inst > 0] += 200
        rng = np.random.default_rng(seed)
        for sem, inst, lo in ((semantic, instance, 1), (s_sem, s_inst, 201)):
            found = matched(detect(sem, inst, config, rng, categories=CLASSES, ignore=[WALL]), inst)
            if lo == 1:
                big, missed_big = big + 200, missed_big + 200 - len(found)
            else:
                small, missed_small = small + 200, missed_small + 200 - len(found)
    assert missed_big / big == pytest.approx(0.15, abs=0.035)
    # The ramp: 0.15 + 0.85 * (1 - 64 / 600) = 0.909.
    assert missed_small / small == pytest.approx(0.909, abs=0.04)


def test_confusion_rate_and_confusion_table():
    config = DetectorConfig(confusion_rate=0.08)
    semantic, instance, truth = grid_frame(10, 20, 10)
    wrong = total = 0
    for seed in range(5):
        found = matched(detect(semantic, instance, config, np.random.default_rng(seed), categories=CLASSES,
                               ignore=[WALL]), instance)
        wrong += sum(d.category != truth[i] for i, d in found.items())
        total += len(found)
        assert all(d.category in CLASSES for d in found.values())
    assert wrong / total == pytest.approx(0.08, abs=0.03)
    table = {3: [4], 4: [3], 5: [6], 6: [5]}
    found = matched(detect(semantic, instance, DetectorConfig(confusion_rate=1.0), np.random.default_rng(0),
                           categories=CLASSES, confusions=table, ignore=[WALL]), instance)
    assert all(d.category == table[truth[i]][0] for i, d in found.items())


def test_boundary_error_erodes_and_dilates_up_to_boundary_px():
    semantic, instance, _ = grid_frame(5, 10, 20, gap=6)
    dets = detect(semantic, instance, DetectorConfig(boundary_px=2), np.random.default_rng(0), categories=CLASSES,
                  ignore=[WALL])
    sides = set()
    for d in dets:
        x0, y0, x1, y1 = d.box
        assert x1 - x0 == y1 - y0 and d.mask.sum() == (x1 - x0) ** 2  # a square grows as a square
        sides.add(x1 - x0)
    assert sides == {16, 18, 20, 22, 24}


def test_spurious_count_near_configured():
    config = DetectorConfig(spurious_rate=0.3, min_score=0.25, spurious_score_max=0.5)
    semantic = np.full((48, 64), WALL, np.uint16)
    instance = np.zeros((48, 64), np.uint16)
    rng = np.random.default_rng(0)
    counts, scores = [], []
    for _ in range(400):
        dets = detect(semantic, instance, config, rng, categories=CLASSES, ignore=[WALL])
        counts.append(len(dets))
        scores += [d.score for d in dets]
        assert all(d.category in CLASSES and d.mask.any() for d in dets)
    assert np.mean(counts) == pytest.approx(0.3, abs=0.08)
    assert 0.25 <= min(scores) and max(scores) <= 0.5


def test_scores_sorted_min_score_and_determinism():
    semantic, instance, _ = grid_frame(4, 5, 12)
    config = DETECTOR_PRESETS["yolov8-like"]
    a = detect(semantic, instance, config, np.random.default_rng(5), categories=CLASSES, ignore=[WALL])
    b = detect(semantic, instance, config, np.random.default_rng(5), categories=CLASSES, ignore=[WALL])
    assert [d.score for d in a] == sorted((d.score for d in a), reverse=True)
    assert all(d.score >= config.min_score for d in a)
    assert [(d.category, d.score, d.box, d.mask.tobytes()) for d in a] == \
        [(d.category, d.score, d.box, d.mask.tobytes()) for d in b]
    c = detect(semantic, instance, config, np.random.default_rng(6), categories=CLASSES, ignore=[WALL])
    assert [d.score for d in a] != [d.score for d in c]
    strict = detect(semantic, instance, replace(config, min_score=0.9, spurious_rate=0.0), np.random.default_rng(5),
                    categories=CLASSES)
    assert all(d.score >= 0.9 for d in strict) and len(strict) < len(a)


def test_detect_guards_and_presets():
    semantic, instance, _ = grid_frame(1, 2, 10)
    with pytest.raises(NoiseError, match=r"instance is int32 .*expected \(H, W\) uint16"):
        detect(semantic, instance.astype(np.int32), DetectorConfig(), np.random.default_rng(0), categories=CLASSES)
    with pytest.raises(NoiseError, match="differ in size"):
        detect(semantic[:5], instance, DetectorConfig(), np.random.default_rng(0), categories=CLASSES)
    with pytest.raises(NoiseError, match=r"miss_rate = 1.5: must be a number in \[0.0, 1.0\]"):
        DetectorConfig(miss_rate=1.5)
    with pytest.raises(NoiseError, match="spurious_score_max = 0.5 is below min_score = 0.6"):
        DetectorConfig(spurious_rate=0.1, min_score=0.6)
    with pytest.raises(NoiseError, match="boundary_px = 1.5: must be an integer >= 0"):
        DetectorConfig(boundary_px=1.5)
    with pytest.raises(NoiseError, match="unknown detector preset 'yolov8'. Did you mean 'yolov8-like'?"):
        detector_preset("yolov8")
    assert set(DETECTOR_PRESETS) == {"perfect", "good", "yolov8-like", "poor"}
    y = DETECTOR_PRESETS["yolov8-like"]
    assert (y.miss_rate, y.confusion_rate, y.boundary_px, y.spurious_rate, y.score_mean) == (0.15, 0.08, 2, 0.3, 0.75)


@pytest.mark.parametrize("name", sorted(DETECTOR_PRESETS))
def test_every_detector_preset_runs(name):
    semantic, instance, _ = grid_frame(2, 3, 12)
    dets = detect(semantic, instance, DETECTOR_PRESETS[name], np.random.default_rng(0), categories=CLASSES,
                  ignore=[WALL])
    assert all(d.mask.shape == semantic.shape and d.mask.dtype == bool for d in dets)


def square(shape, x0, y0, side) -> np.ndarray:
    m = np.zeros(shape, bool)
    m[y0:y0 + side, x0:x0 + side] = True
    return m


def test_detection_files_round_trip_and_overlap_rule():
    shape = (20, 30)
    dets = [Detection(square(shape, 2, 2, 5), 3, 0.9, (2, 2, 7, 7)),
            Detection(square(shape, 20, 10, 6), 4, 0.4, (20, 10, 26, 16)),
            Detection(square(shape, 22, 12, 6), 5, 0.7, (22, 12, 28, 18))]
    json_bytes, png = detections_to_files(dets, shape)
    doc = json.loads(json_bytes)
    assert doc == {"detections": [{"index": 0, "category": 3, "score": 0.9, "box": [2, 2, 7, 7]},
                                  {"index": 1, "category": 4, "score": 0.4, "box": [20, 10, 26, 16]},
                                  {"index": 2, "category": 5, "score": 0.7, "box": [22, 12, 28, 18]}]}
    assert "instance" not in json_bytes.decode()
    assert Image.open(io.BytesIO(png)).mode == "I;16"
    back = detections_from_files(json_bytes, png)
    assert [(d.category, d.score, d.box) for d in back] == [(d.category, d.score, d.box) for d in dets]
    assert np.array_equal(back[0].mask, dets[0].mask)
    assert np.array_equal(back[2].mask, dets[2].mask)  # 0.7 beats 0.4 where they overlap
    assert np.array_equal(back[1].mask, dets[1].mask & ~dets[2].mask)
    assert detections_to_files(dets, shape) == (json_bytes, png)


def test_detection_files_guards():
    shape = (20, 30)
    json_bytes, png = detections_to_files([Detection(square(shape, 1, 1, 3), 3, 0.9, (1, 1, 4, 4))], shape)
    with pytest.raises(DatasetError, match="detections/000004.json is not JSON"):
        detections_from_files(b"{nope", png, name="detections/000004")
    with pytest.raises(DatasetError, match='has no "detections" list'):
        detections_from_files(b"{}", png)
    with pytest.raises(DatasetError, match=r"entry 0 = .*need index 0, category, score and a 4-number box"):
        detections_from_files(b'{"detections": [{"index": 0, "category": 3, "score": 0.9, "box": [1, 2]}]}', png)
    with pytest.raises(DatasetError, match="detections.png holds index 0 but detections.json lists 0 detections"):
        detections_from_files(b'{"detections": []}', png)
    with pytest.raises(DatasetError, match="detections.png has mode L; the index image must be 16-bit"):
        detections_from_files(json_bytes, png_bytes(np.zeros(shape, np.uint8)))
    with pytest.raises(DatasetError, match="detections.png is not a readable PNG"):
        detections_from_files(json_bytes, png[:40])
    with pytest.raises(NoiseError, match=r"detection 0: mask is \(20, 30\); the frame is \(10, 10\)"):
        detections_to_files([Detection(square(shape, 1, 1, 3), 3, 0.9, (1, 1, 4, 4))], (10, 10))
