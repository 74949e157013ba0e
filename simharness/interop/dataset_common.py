"""What every dataset export shares: the `DatasetFormat` contract, its summary, and file helpers.

Every format is a converted copy of one of our dataset folders (`sensors.dataset`): the clean
colour, depth and poses (and labels where the layout has them), written the way that format's
loader reads them. Our poses are ``T_world_camera`` with OpenCV camera axes (x right, y down,
z forward) in a z-up world; each module says what its loader expects and converts to it.
"""

from __future__ import annotations

import io
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol, runtime_checkable

import numpy as np
from PIL import Image

from scenes.io import atomic_write
from sensors.dataset import DatasetReader

#: JPEG settings of the layouts that store colour as JPEG (Replica, ScanNet): no chroma
#: subsampling and quality 95 keep the loss to a few grey levels on rendered frames.
JPEG_QUALITY = 95


@dataclass(frozen=True)
class ExportSummary:
    """What a dataset export wrote.

    Attributes
    ----------
    format : str
        The registry name of the layout.
    out : Path
        The folder the loader is pointed at (for Replica: the sequence folder inside ``--out``).
    frames : int
        Frames written.
    files : tuple of str
        The non-image files written (configs, trajectories), relative to ``--out``.
    """

    format: str
    out: Path
    frames: int
    files: tuple[str, ...]


@runtime_checkable
class DatasetFormat(Protocol):
    """A dataset layout another pipeline reads."""

    name: str
    description: str

    def export(self, dataset: DatasetReader, out: Path, *, sequence: str) -> ExportSummary:
        """Write `dataset` into the empty folder `out` (`sequence` names the scene where the layout
        has a sequence folder)."""
        ...


def jpeg_bytes(rgb: np.ndarray) -> bytes:
    """Deterministic JPEG bytes of an (H, W, 3) uint8 image (no metadata, 4:4:4)."""
    buf = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(rgb)).save(buf, format="JPEG", quality=JPEG_QUALITY, subsampling=0)
    return buf.getvalue()


def scaled_depth(depth: np.ndarray, scale: float) -> np.ndarray:
    """(H, W) float32 metres -> (H, W) uint16 in 1 / `scale` metres, rounded; 0 (invalid) and
    depths beyond the uint16 range become 0."""
    units = np.rint(np.asarray(depth, np.float64) * scale)
    return np.where((units > 0) & (units <= 65535), units, 0).astype(np.uint16)


def text(lines: list[str]) -> bytes:
    """UTF-8 bytes of `lines`, each ended by a newline."""
    return "".join(line + "\n" for line in lines).encode()


def matrix_rows(T: np.ndarray) -> list[str]:
    """The rows of a matrix as text with 9 decimals (poses read back within 1e-9)."""
    return [" ".join(f"{v:.9f}" for v in row) for row in np.asarray(T, np.float64)]


def write(out: Path, rel: str, data: bytes) -> None:
    path = out / rel
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write(path, data)


def conceptgraphs_config(dataset_name: str, k, depth_scale: float, header: list[str]) -> bytes:
    """ConceptGraphs' dataset config YAML (its --dataset_config) for an export with intrinsics `k`."""
    return text([*header, f"dataset_name: '{dataset_name}'", "camera_params:", f"  image_height: {k.height}",
                 f"  image_width: {k.width}", f"  fx: {k.fx!r}", f"  fy: {k.fy!r}", f"  cx: {k.cx!r}",
                 f"  cy: {k.cy!r}", f"  png_depth_scale: {depth_scale}"])
