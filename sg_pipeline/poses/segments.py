"""Floor segments of a dataset: runs of frames the robot drove through in one go (it is carried
between floors, and no odometry measures that move)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from sensors.files import read_bounded
from sg_pipeline.errors import ConfigError
from sg_pipeline.poses.config import PosesConfig


def frame_segments(root: str | Path, given: np.ndarray, config: PosesConfig = PosesConfig()) -> np.ndarray:
    """(N,) int floor segment of each of the N frames of dataset `root`.

    From render.json ``segments`` where the dataset has them, else a new segment wherever two
    consecutive `given` (N, 4, 4) poses lie more than `segment_jump_m` apart.
    """
    path = Path(root) / "render.json"
    if path.exists():
        try:
            parts = json.loads(read_bounded(path)).get("segments")
        except (OSError, ValueError, AttributeError) as e:
            raise ConfigError(f"{path} is not readable JSON ({e}); its 'segments' say which frames form a floor") \
                from None
        if parts:
            seg = np.zeros(len(given), int)
            for k, s in enumerate(parts if isinstance(parts, list) else [parts]):
                first, count = _span(s)
                if first is None:
                    raise ConfigError(f"{path}: segments[{k}] = {s!r}; expected {{'first': N, 'count': M}} "
                                      "with whole numbers N, M >= 0")
                seg[first:first + count] = k
            return seg
    jumps = np.linalg.norm(np.diff(given[:, :3, 3], axis=0), axis=1) > config.segment_jump_m
    return np.concatenate([[0], np.cumsum(jumps)]).astype(int)


def _span(part) -> tuple[int | None, int]:
    """(first, count) of one render.json segment, or (None, 0) where it is not two whole numbers >= 0."""
    if not isinstance(part, dict):
        return None, 0
    first, count = part.get("first"), part.get("count")
    if any(isinstance(v, bool) or not isinstance(v, int) or v < 0 for v in (first, count)):
        return None, 0
    return first, count
