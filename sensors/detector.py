"""A simulated instance-segmentation detector: ground-truth masks degraded the way a real one errs.

`detect` turns a frame's semantic and instance images into the detections a model such as YOLOv8-seg
would give: some instances missed (small ones more often), some classes confused with similar ones,
mask boundaries off by a few pixels, a few spurious masks with low scores, and a score for each.
Detections go to disk as a JSON list plus a 16-bit index image (`detections_to_files`); those files
hold no ground-truth instance ids, because pipelines read them.
"""

from __future__ import annotations

import json
import math
from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass
from typing import TypeVar

import numpy as np
from scipy import ndimage

from sensors.errors import DatasetError, NoiseError, unknown_name_error
from sensors.frame import instances
from sensors.png import MODES_16BIT, decode_png, png_bytes


@dataclass(frozen=True)
class DetectorConfig:
    """How the simulated detector errs. The defaults are a perfect detector.

    Attributes
    ----------
    miss_rate : float
        Probability that an instance of ordinary size is not detected at all.
    small_miss_px : int
        Instances with fewer pixels than this are missed more often: the miss probability rises
        linearly from `miss_rate` at this area to 1 at area 0. 0 turns this off.
    confusion_rate : float
        Probability that a detected instance gets another class: one of the plausible
        alternatives given to `detect`, else a random other known class.
    boundary_px : int
        Mask boundary error: each mask is eroded or dilated by a whole number of pixels drawn
        uniformly from [-boundary_px, boundary_px].
    spurious_rate : float
        Expected number of spurious masks per frame (Poisson): elliptic blobs over random
        regions, with random known classes and low scores.
    spurious_area_min : float
        Smallest area of a spurious blob, as a fraction of the image (areas are log-uniform).
    spurious_area_max : float
        Largest area of a spurious blob, as a fraction of the image.
    spurious_score_max : float
        Spurious scores are uniform in [min_score, spurious_score_max].
    score_mean : float
        Mean score of true detections (normal, clipped to [0.001, 1]).
    score_sd : float
        Standard deviation of the scores of true detections.
    min_score : float
        Detections scoring below this are dropped.
    """

    miss_rate: float = 0.0
    small_miss_px: int = 0
    confusion_rate: float = 0.0
    boundary_px: int = 0
    spurious_rate: float = 0.0
    spurious_area_min: float = 0.002
    spurious_area_max: float = 0.05
    spurious_score_max: float = 0.5
    score_mean: float = 1.0
    score_sd: float = 0.0
    min_score: float = 0.0

    def __post_init__(self) -> None:
        for name in ("miss_rate", "confusion_rate", "score_mean", "min_score", "spurious_score_max"):
            check_range(self, name, 0.0, 1.0)
        for name in ("small_miss_px", "boundary_px"):
            v = getattr(self, name)
            if not isinstance(v, (int, np.integer)) or v < 0:
                raise NoiseError(f"DetectorConfig {name} = {v!r}: must be an integer >= 0")
        for name in ("spurious_rate", "score_sd"):
            check_range(self, name, 0.0, math.inf)
        if not 0 < self.spurious_area_min <= self.spurious_area_max <= 1:
            raise NoiseError(f"DetectorConfig spurious areas [{self.spurious_area_min!r}, {self.spurious_area_max!r}]: "
                             f"need 0 < spurious_area_min <= spurious_area_max <= 1")
        if self.spurious_rate > 0 and self.spurious_score_max < self.min_score:
            raise NoiseError(f"DetectorConfig spurious_score_max = {self.spurious_score_max!r} is below min_score = "
                             f"{self.min_score!r}: spurious masks would all be dropped; use spurious_rate 0")


def check_range(config: object, name: str, lo: float, hi: float) -> None:
    """`NoiseError` unless the field `name` of `config` is a number in [lo, hi]."""
    v = getattr(config, name)
    if not isinstance(v, (int, float, np.integer, np.floating)) or not lo <= v <= hi:
        raise NoiseError(f"{type(config).__name__} {name} = {v!r}: must be a number in [{lo}, {hi}]")


#: Named detectors; "yolov8-like" is roughly YOLOv8-seg on indoor scenes.
DETECTOR_PRESETS: dict[str, DetectorConfig] = {
    "perfect": DetectorConfig(),
    "good": DetectorConfig(miss_rate=0.05, small_miss_px=200, confusion_rate=0.02, boundary_px=1,
                           spurious_rate=0.05, score_mean=0.85, score_sd=0.08, min_score=0.25),
    "yolov8-like": DetectorConfig(miss_rate=0.15, small_miss_px=600, confusion_rate=0.08, boundary_px=2,
                                  spurious_rate=0.3, score_mean=0.75, score_sd=0.15, min_score=0.25),
    "poor": DetectorConfig(miss_rate=0.35, small_miss_px=1500, confusion_rate=0.2, boundary_px=4,
                           spurious_rate=1.5, spurious_score_max=0.6, score_mean=0.55, score_sd=0.2,
                           min_score=0.2),
}

T = TypeVar("T")


def preset_lookup(kind: str, name: str, presets: Mapping[str, T]) -> T:
    """`presets[name]`, or a `NoiseError` naming the nearest preset of this `kind` ("detector", "noise")."""
    if name not in presets:
        raise unknown_name_error(f"{kind} preset", name, presets, NoiseError)
    return presets[name]


def detector_preset(name: str) -> DetectorConfig:
    """A detector preset by name (`DETECTOR_PRESETS`)."""
    return preset_lookup("detector", name, DETECTOR_PRESETS)


@dataclass
class Detection:
    """One detected instance.

    Attributes
    ----------
    mask : (H, W) bool
        Its pixels.
    category : int
        The detected category id (may be wrong).
    score : float
        Confidence in (0, 1].
    box : tuple of int
        (x0, y0, x1, y1) pixels, x1 and y1 exclusive: ``mask[y0:y1, x0:x1]`` holds every pixel of the mask.
    """

    mask: np.ndarray
    category: int
    score: float
    box: tuple[int, int, int, int]


def detect(semantic: np.ndarray, instance: np.ndarray, config: DetectorConfig, rng: np.random.Generator, *,
           categories: Sequence[int], confusions: Mapping[int, Sequence[int]] | None = None,
           ignore: Collection[int] = ()) -> list[Detection]:
    """The detections of one frame.

    Parameters
    ----------
    semantic : (H, W) uint16
        Category ids (0: none).
    instance : (H, W) uint16
        Instance ids (0: no object). Each id > 0 present is one candidate; its true category is the
        most frequent semantic id under its mask (ties: the smallest id). Candidates whose category
        is 0 or in `ignore` are never detected.
    config : DetectorConfig
    rng : numpy.random.Generator
    categories : sequence of int
        The classes the detector knows: the pool for random confusions and spurious masks
        (less `ignore`).
    confusions : mapping of int to sequence of int, optional
        Plausible alternatives per class (a chair for an armchair); a class without an entry is
        confused with a random other known class.
    ignore : collection of int
        Categories never detected (structure such as walls and floors).

    Returns
    -------
    list of Detection
        Sorted by score (highest first), then box, then category. With the "perfect" preset, one
        per candidate with its exact mask, true category and score 1.
    """
    semantic, instance = _check_labels(semantic, instance)
    shape = instance.shape
    ignored = set(int(c) for c in ignore)
    known = sorted(set(int(c) for c in categories) - ignored - {0})
    candidates = _candidates(semantic, instance, ignored)
    n = len(candidates)
    # Every random number of a candidate is drawn up front, in candidate order, so what happens to
    # one instance never shifts the draws of the others.
    u_miss, u_confuse, u_alt = rng.random(n), rng.random(n), rng.random(n)
    grow = rng.integers(-config.boundary_px, config.boundary_px, size=n, endpoint=True)
    scores = np.clip(config.score_mean + config.score_sd * rng.standard_normal(n), 0.001, 1.0)
    out = []
    for k, (sl, crop_mask, category) in enumerate(candidates):
        area = int(crop_mask.sum())
        if u_miss[k] < _miss_probability(area, config) or scores[k] < config.min_score:
            continue
        mask = _grown_mask(crop_mask, sl, int(grow[k]), shape)
        if not mask.any():
            continue
        if u_confuse[k] < config.confusion_rate:
            alternatives = [int(c) for c in (confusions or {}).get(category, ()) if int(c) not in ignored]
            alternatives = [c for c in alternatives if c != category] or [c for c in known if c != category]
            if alternatives:
                category = alternatives[min(int(u_alt[k] * len(alternatives)), len(alternatives) - 1)]
        out.append(Detection(mask, category, float(scores[k]), _box(mask)))
    out += _spurious(shape, config, rng, known)
    out.sort(key=lambda d: (-d.score, d.box, d.category))
    return out


def _check_labels(semantic: np.ndarray, instance: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    semantic, instance = np.asarray(semantic), np.asarray(instance)
    for name, a in (("semantic", semantic), ("instance", instance)):
        if a.ndim != 2 or a.dtype != np.uint16:
            raise NoiseError(f"detect: {name} is {a.dtype} {a.shape}; expected (H, W) uint16")
    if semantic.shape != instance.shape:
        raise NoiseError(f"detect: semantic {semantic.shape} and instance {instance.shape} differ in size")
    return semantic, instance


def _candidates(semantic: np.ndarray, instance: np.ndarray,
                ignored: set[int]) -> list[tuple[tuple[slice, slice], np.ndarray, int]]:
    """(bounding slices, mask within them, majority category) per object instance, by id."""
    return [(sl, crop, category) for sl, crop, category in instances(semantic, instance)
            if category != 0 and category not in ignored]


def _miss_probability(area: int, config: DetectorConfig) -> float:
    if config.small_miss_px > 0 and area < config.small_miss_px:
        return config.miss_rate + (1.0 - config.miss_rate) * (1.0 - area / config.small_miss_px)
    return config.miss_rate


def _grown_mask(crop_mask: np.ndarray, sl: tuple[slice, slice], grow: int, shape: tuple[int, int]) -> np.ndarray:
    """The full-frame mask, dilated by `grow` pixels (eroded when negative), 8-connected."""
    pad = max(grow, 0)
    y0, x0 = max(sl[0].start - pad, 0), max(sl[1].start - pad, 0)
    y1, x1 = min(sl[0].stop + pad, shape[0]), min(sl[1].stop + pad, shape[1])
    local = np.zeros((y1 - y0, x1 - x0), bool)
    local[sl[0].start - y0:sl[0].stop - y0, sl[1].start - x0:sl[1].stop - x0] = crop_mask
    square = np.ones((3, 3), bool)
    if grow > 0:
        local = ndimage.binary_dilation(local, square, iterations=grow)
    elif grow < 0:
        # Beyond the crop (the mask's bounding box) is background, so erosion eats the mask's edge there too.
        local = ndimage.binary_erosion(local, square, iterations=-grow, border_value=0)
    mask = np.zeros(shape, bool)
    mask[y0:y1, x0:x1] = local
    return mask


def _box(mask: np.ndarray) -> tuple[int, int, int, int]:
    rows, cols = np.flatnonzero(mask.any(axis=1)), np.flatnonzero(mask.any(axis=0))
    return int(cols[0]), int(rows[0]), int(cols[-1]) + 1, int(rows[-1]) + 1


def _spurious(shape: tuple[int, int], config: DetectorConfig, rng: np.random.Generator,
              known: list[int]) -> list[Detection]:
    """Spurious elliptic blobs: random centre, log-uniform area, aspect in [1/2, 2], random angle."""
    count = int(rng.poisson(config.spurious_rate)) if config.spurious_rate > 0 else 0
    if count == 0:
        return []
    h, w = shape
    out = []
    lo, hi = math.log(config.spurious_area_min), math.log(config.spurious_area_max)
    yy, xx = np.mgrid[0:h, 0:w]
    for _ in range(count):
        cx, cy = rng.uniform(0, w), rng.uniform(0, h)
        area = math.exp(rng.uniform(lo, hi)) * h * w
        aspect = math.exp(rng.uniform(-math.log(2), math.log(2)))
        angle = rng.uniform(0, math.pi)
        category_u, score = rng.random(), rng.uniform(config.min_score, config.spurious_score_max)
        a = math.sqrt(area * aspect / math.pi)
        b = area / (math.pi * a)
        c, s = math.cos(angle), math.sin(angle)
        du, dv = xx - cx, yy - cy
        mask = ((du * c + dv * s) / a) ** 2 + ((-du * s + dv * c) / b) ** 2 <= 1.0
        if known and mask.any():
            category = known[min(int(category_u * len(known)), len(known) - 1)]
            out.append(Detection(mask, category, float(score), _box(mask)))
    return out


def detections_to_files(dets: Sequence[Detection], shape: tuple[int, int]) -> tuple[bytes, bytes]:
    """The detections of one frame as (JSON bytes, PNG bytes).

    The JSON is ``{"detections": [{"index", "category", "score", "box"}, ...]}`` in list order. The
    PNG is a 16-bit index image of `shape` (H, W): pixel = 1 + index of the detection covering it,
    0 where none does. Where masks overlap, the pixel goes to the higher-scoring detection (on equal
    scores, the lower index), so a mask read back is only the part of it that was visible.
    """
    if len(dets) > 65535:
        raise NoiseError(f"{len(dets)} detections in one frame: a 16-bit index image holds at most 65535")
    index = np.zeros(shape, np.uint16)
    # Paint the weakest first so that stronger detections overwrite it.
    for i in sorted(range(len(dets)), key=lambda i: (dets[i].score, -i)):
        if dets[i].mask.shape != tuple(shape):
            raise NoiseError(f"detection {i}: mask is {dets[i].mask.shape}; the frame is {tuple(shape)}")
        index[dets[i].mask] = i + 1
    doc = {"detections": [{"index": i, "category": int(d.category), "score": float(d.score),
                           "box": [int(v) for v in d.box]} for i, d in enumerate(dets)]}
    return (json.dumps(doc, indent=1) + "\n").encode(), png_bytes(index)


def detections_from_files(json_bytes: bytes, png_data: bytes, *, name: str = "detections") -> list[Detection]:
    """Detections back from `detections_to_files` output.

    Masks are the visible parts (see `detections_to_files`). `DatasetError` says what is malformed,
    naming the files as ``{name}.json`` and ``{name}.png``.
    """
    try:
        doc = json.loads(json_bytes)
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise DatasetError(f"{name}.json is not JSON: {e}") from None
    items = doc.get("detections") if isinstance(doc, dict) else None
    if not isinstance(items, list):
        raise DatasetError(f'{name}.json has no "detections" list')
    mode, index = decode_png(png_data, f"{name}.png")
    if mode not in MODES_16BIT or index.ndim != 2:
        raise DatasetError(f"{name}.png has mode {mode}; the index image must be 16-bit grayscale")
    index = index.astype(np.uint16)
    out = []
    for i, item in enumerate(items):
        try:
            ok = item["index"] == i and len(item["box"]) == 4
            category, score, box = int(item["category"]), float(item["score"]), tuple(int(v) for v in item["box"])
        except (KeyError, TypeError, ValueError):
            ok = False
        if not ok:
            raise DatasetError(f"{name}.json entry {i} = {item!r}: need index {i}, category, score and a "
                               f"4-number box")
        out.append(Detection(index == i + 1, category, score, box))
    if int(index.max(initial=0)) > len(out):
        raise DatasetError(f"{name}.png holds index {int(index.max()) - 1} but {name}.json lists "
                           f"{len(out)} detections")
    return out


