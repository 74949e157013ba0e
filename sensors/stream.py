"""`DatasetStream`: a dataset folder while it is being written, read frame by frame from memory.

A consumer (the pipeline) that reads frames while a renderer writes them does not wait for the
whole dataset, nor decode the PNGs it was just handed: the renderer `open`s the stream with what
is known before the first frame (camera, poses, timestamps, which folders the dataset will have)
and `put`s every frame as it hands it to the `DatasetWriter`; the consumer reads the stream with
the `DatasetReader` interface and gets exactly the arrays a reader of the finished folder would
decode from its files (depth through the same millimetre quantisation, poses through the same
TUM text), so whatever it computes is byte for byte what it would compute from the folder.

Frames are held in memory only from `put` until the consumer moves past them: `put` blocks while
`MAX_PENDING` frames wait, so a slow consumer holds the producer back instead of piling frames up.
Once the producer `close`s the stream (the folder is complete on disk), frames already dropped
are read from the folder by a `DatasetReader`; before that, asking for one is an error. A
producer that fails calls `fail`: the consumer's next read raises `StreamError` rather than
waiting for frames that will never come, and a consumer that gives up calls `fail` too, so the
producer's next `put` raises.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sensors.camera import Intrinsics
from sensors.dataset import (Categories, DatasetReader, _read_detector_classes, depth_from_units, depth_to_units,
                             read_categories)
from sensors.detector import Detection, detections_from_files, detections_to_files
from sensors.errors import DatasetError
from sensors.frame import Frame, LabelImages
from sensors.tum import parse_tum, tum_bytes

#: Frames put but not yet passed by the consumer: about 40 MB at 320x240, a few seconds of rendering.
MAX_PENDING = 48


class StreamError(DatasetError):
    """The other side of a `DatasetStream` failed; the stream gives no more frames."""


@dataclass(frozen=True)
class _Stored:
    """One frame as its files will decode: depth in PNG units, detections as their two files."""

    rgb: np.ndarray
    depth: np.ndarray
    semantic: np.ndarray | None
    instance: np.ndarray | None
    rgb_noisy: np.ndarray | None
    depth_noisy: np.ndarray | None
    detections: tuple[bytes, bytes] | None


class DatasetStream:
    """A dataset being written into `root`, read with the `DatasetReader` interface as frames arrive.

    Every reading attribute waits until the producer has called `open`; `frame`, `labels`,
    `detections` and `rgb` wait until their frame is put (or the stream is closed or failed).
    """

    def __init__(self) -> None:
        self._cond = threading.Condition()
        self._opened = False
        self._closed = False
        self._error: BaseException | None = None
        self._frames: dict[int, _Stored] = {}
        self._next = 0  # frames below this were put
        self._floor = 0  # frames below this were passed by the consumer (and dropped)
        self._disk: DatasetReader | None = None
        #: Seconds the consumer has spent waiting for frames not yet put.
        self.waited = 0.0

    # -- the producer --------------------------------------------------------------------------

    def open(self, root: str | Path, intrinsics: Intrinsics, timestamps: np.ndarray, poses: np.ndarray, *,
             noisy_poses: np.ndarray | None = None, parts: Sequence[str] = (), depth_scale: float = 1000.0) -> None:
        """Say what the dataset will be before its first frame.

        `poses` and `noisy_poses` ((N, 4, 4)) and `timestamps` ((N,)) are those poses.txt and
        poses_noisy.txt will hold; `parts` the folders beyond rgb/ and depth/ it will have
        (semantic, instance, rgb_noisy, depth_noisy, detections). Files the producer writes before
        its first frame (categories.json, detections/classes.json) are read from `root`.
        """
        # Through the files' own text, so the consumer sees the poses a reader of poses.txt will.
        stamps, clean = parse_tum(tum_bytes(timestamps, poses).decode(), "poses.txt")
        noisy = None if noisy_poses is None else parse_tum(tum_bytes(timestamps, noisy_poses).decode(),
                                                           "poses_noisy.txt")[1]
        with self._cond:
            self._root, self._intrinsics, self._depth_scale = Path(root), intrinsics, float(depth_scale)
            self._timestamps, self._poses, self._noisy_poses = stamps, clean, noisy
            self._parts = frozenset(parts) | ({"poses_noisy.txt"} if noisy is not None else frozenset())
            self._opened = True
            self._cond.notify_all()

    def put(self, frame: Frame, *, rgb_noisy: np.ndarray | None = None, depth_noisy: np.ndarray | None = None,
            detections: Sequence[Detection] | None = None) -> None:
        """Hand over frame `frame.index` (the next one) with its noisy images and detections, as rendered.

        Blocks while `MAX_PENDING` frames wait for the consumer; raises `StreamError` once it failed.
        """
        scale, shape = self._depth_scale, frame.depth.shape
        stored = _Stored(np.array(frame.rgb), depth_to_units(frame.depth, scale), _copy(frame.semantic),
                         _copy(frame.instance), _copy(rgb_noisy),
                         None if depth_noisy is None else depth_to_units(depth_noisy, scale),
                         None if detections is None else detections_to_files(detections, shape))
        with self._cond:
            self._cond.wait_for(lambda: self._error is not None or self._next - self._floor < MAX_PENDING)
            self._raise()
            if frame.index != self._next:
                raise DatasetError(f"frame {frame.index} put into the stream after frame {self._next - 1}; "
                                   f"frames come in order")
            self._frames[frame.index] = stored
            self._next += 1
            self._cond.notify_all()

    def close(self) -> None:
        """The folder is complete on disk: dropped frames are read from it from now on."""
        with self._cond:
            self._closed = True
            self._cond.notify_all()

    def fail(self, error: BaseException) -> None:
        """End the stream for both sides: each one's next call raises `StreamError` naming `error`."""
        with self._cond:
            if self._error is None:
                self._error = error
            self._cond.notify_all()

    # -- the consumer: DatasetReader's interface -----------------------------------------------

    @property
    def root(self) -> Path:
        self._wait_open()
        return self._root

    @property
    def intrinsics(self) -> Intrinsics:
        self._wait_open()
        return self._intrinsics

    @property
    def depth_scale(self) -> float:
        self._wait_open()
        return self._depth_scale

    @property
    def timestamps(self) -> np.ndarray:
        """(N,) float64 seconds, as poses.txt will hold them."""
        self._wait_open()
        return self._timestamps

    @property
    def poses(self) -> np.ndarray:
        """(N, 4, 4) float64 `T_world_camera`, as poses.txt will hold them."""
        self._wait_open()
        return self._poses

    def __len__(self) -> int:
        return len(self.poses)

    def has(self, name: str) -> bool:
        """Whether the finished folder will hold `name` (see `DatasetReader.has`)."""
        self._wait_open()
        return name in self._parts or name in ("rgb", "depth") or (self.root / name).exists()

    def frame(self, i: int, *, noisy: bool = False) -> Frame:
        """Frame `i` as `DatasetReader.frame` reads it; frames before `i` are dropped from memory."""
        self._check_index(i)
        with self._cond:
            self._floor = max(self._floor, i)
            for k in [k for k in self._frames if k < i]:
                del self._frames[k]
            self._cond.notify_all()
        T = (self.noisy_poses() if noisy and self.has("poses_noisy.txt") else self.poses)[i].copy()
        return Frame(i, float(self.timestamps[i]), self.rgb(i, noisy=noisy), self.depth(i, noisy=noisy), None,
                     None, T, self.intrinsics.K)

    def rgb(self, i: int, *, noisy: bool = False) -> np.ndarray:
        stored = self._stored(i)
        if stored is None:
            return self._reader().rgb(i, noisy=noisy)
        return (stored.rgb_noisy if noisy and stored.rgb_noisy is not None else stored.rgb).copy()

    def depth(self, i: int, *, noisy: bool = False) -> np.ndarray:
        """(H, W) float32 metres of frame `i` (depth_noisy/'s with `noisy`, where the dataset has it)."""
        stored = self._stored(i)
        if stored is None:
            return self._reader().depth(i, folder="depth_noisy" if noisy and self.has("depth_noisy") else "depth")
        units = stored.depth_noisy if noisy and stored.depth_noisy is not None else stored.depth
        return depth_from_units(units, self.depth_scale)

    def labels(self, i: int) -> LabelImages:
        stored = self._stored(i)
        if stored is None:
            return self._reader().labels(i)
        if stored.semantic is None or stored.instance is None:
            raise DatasetError(f"{self.root}: no semantic/ and instance/ images (real robot data has no ground truth)")
        return LabelImages(i, stored.semantic.copy(), stored.instance.copy())

    def detections(self, i: int) -> list[Detection]:
        stored = self._stored(i)
        if stored is None:
            return self._reader().detections(i)
        if stored.detections is None:
            raise DatasetError(f"missing detections file detections/{i:06d}.json")
        return detections_from_files(*stored.detections, name=f"detections/{i:06d}")

    def noisy_poses(self) -> np.ndarray:
        self._wait_open()
        if self._noisy_poses is None:
            raise DatasetError(f"missing poses_noisy.txt in {self.root}")
        return self._noisy_poses.copy()

    def categories(self) -> Categories:
        self._wait_open()
        return read_categories(self.root)

    def detector_classes(self) -> dict[int, str]:
        self._wait_open()
        return _read_detector_classes(self.root / "detections" / "classes.json")

    # -- inside --------------------------------------------------------------------------------

    def _raise(self) -> None:
        if self._error is not None:
            where = self._root if self._opened else "a dataset not yet begun"
            raise StreamError(f"the dataset stream of {where} ended: {self._error}") from self._error

    def _wait_open(self) -> None:
        with self._cond:
            self._cond.wait_for(lambda: self._opened or self._error is not None)
            if not self._opened:
                self._raise()

    def _check_index(self, i: int) -> None:
        if not 0 <= i < len(self):
            raise IndexError(f"frame {i}: the dataset has {len(self)} frames (0..{len(self) - 1})")

    def _stored(self, i: int) -> _Stored | None:
        """Frame `i` in memory once put; None when it was dropped (read it from the closed folder)."""
        self._check_index(i)
        with self._cond:
            if not (i < self._next or self._closed):
                t0 = time.perf_counter()
                self._cond.wait_for(lambda: self._error is not None or i < self._next or self._closed)
                self.waited += time.perf_counter() - t0
            self._raise()
            stored = self._frames.get(i)
            if stored is None and not self._closed:
                # Waiting for the end here could wait forever: the producer may be held back by the
                # frames this consumer has not passed.
                raise DatasetError(f"frame {i} was passed and dropped from the stream into {self.root}; "
                                   f"it can be read again once the dataset is closed")
            return stored

    def _reader(self) -> DatasetReader:
        with self._cond:
            if self._disk is None:
                self._disk = DatasetReader(self.root)
            return self._disk


def _copy(image: np.ndarray | None) -> np.ndarray | None:
    return None if image is None else np.array(image)
