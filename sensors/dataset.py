"""Dataset folders on disk: `DatasetWriter` writes one, `DatasetReader` reads and checks one.

The format (docs/formats.md; other tools rely on it exactly)::

    intrinsics.json       {"width", "height", "fx", "fy", "cx", "cy", "depth_scale": 1000, ...}
    poses.txt             TUM lines "timestamp tx ty tz qx qy qz qw": T_world_camera, OpenCV axes
    rgb/000000.png        8-bit RGB
    depth/000000.png      16-bit, millimetres (1 / depth_scale metres), 0 = invalid
    semantic/000000.png   16-bit category id (absent in real robot data)
    instance/000000.png   16-bit instance id (absent in real robot data)
    categories.json       {"categories": [{"id", "name", "kind": "object" | "structure"}]}: semantic/'s label map

Noisy variants beside them, never overwriting the clean ones: ``depth_noisy/``, ``rgb_noisy/``,
``poses_noisy.txt`` (drifted odometry) and ``detections/000000.json`` + ``detections/000000.png``
(simulated detections, `sensors.detector`) with ``detections/classes.json`` (``{"classes": [{"id",
"name"}]}``: the detector's class names, its own vocabulary). ``scene.json`` (ground truth) is the
caller's.

The label images and categories.json are ground truth: `DatasetReader.frame` never loads them;
`DatasetReader.labels` and `read_categories` read them for those who may (oracles, scoring, exports).

Every file is written atomically (a temporary file, then a rename), so an interrupted run leaves
no half-written file, and its bytes depend only on its content, so a resumed or repeated run
rewrites the same bytes. The writer may compress and write the images on a few threads beside
its caller (`DatasetWriter` ``threads``): the bytes are the same, only the wait is shorter.
"""

from __future__ import annotations

import json
import math
import os
import re
import secrets
from collections import deque
from collections.abc import Iterator, Mapping, Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sensors.camera import Intrinsics
from sensors.detector import Detection, detections_from_files, detections_to_files
from sensors.errors import CameraError, DatasetError
from sensors.files import read_bounded, read_json
from sensors.frame import Frame, LabelImages
from sensors.png import CODECS, MODES_16BIT, Deflate, FilteredImage, decode_png, filter_up
from sensors.tum import check_poses, read_tum, tum_bytes

#: Keys intrinsics.json must have.
INTRINSICS_KEYS = ("width", "height", "fx", "fy", "cx", "cy", "depth_scale")
#: A depth image whose valid values all lie below this many metres stores metres, not depth_scale units:
#: no depth camera measures closer than a few centimetres.
METRES_SUSPECT_M = 0.03
#: A depth image with more than this share of its valid pixels nearer than the camera's minimum range
#: (intrinsics.json depth_min) stores other units than its depth_scale says: centimetres read as
#: millimetres put every depth under 2.5 m below a 0.25 m range (44 to 100% of the pixels of a render).
NEAR_SUSPECT_SHARE = 0.1

#: Files queued per writer thread: enough to keep the threads busy while the caller renders a frame,
#: few enough that a slow disk holds back the caller instead of piling images up in memory.
QUEUED_PER_THREAD = 8

_FRAME_FILE = re.compile(r"^\d{6}\.(png|json)$")
_LABEL_KINDS = {"semantic": "category ids", "instance": "instance ids"}


def file_mode() -> int:
    """0666 less the process's umask: the mode ``open`` gives a new file (mkstemp gives 0600)."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("Umask:"):
                return 0o666 & ~int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    mask = os.umask(0o022)  # no /proc: read the umask by setting it, and put it back at once
    os.umask(mask)
    return 0o666 & ~mask


def atomic_write(path: str | os.PathLike, data: bytes) -> None:
    """Write `data` to `path` through a temporary file in the same folder and a rename.

    The file gets the mode a plain ``open`` would give (0666 less the umask), not mkstemp's 0600,
    so datasets are as readable by others as any file the user writes. A failure (a full disk, a
    folder in the way) is an `OSError` naming `path`, not the temporary file.
    """
    path = Path(path)
    for _ in range(100):
        tmp = path.parent / f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}.tmp"
        try:
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
            break
        except FileExistsError:
            continue
        except OSError as e:
            raise OSError(e.errno, e.strerror or str(e), str(path)) from None
    else:
        raise FileExistsError(f"no free temporary name beside {path}")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.replace(tmp, path)
    except BaseException as e:
        tmp.unlink(missing_ok=True)
        if isinstance(e, OSError):
            raise OSError(e.errno, e.strerror or str(e), str(path)) from None
        raise


def depth_to_units(depth: np.ndarray, depth_scale: float = 1000.0) -> np.ndarray:
    """(H, W) float metres -> (H, W) uint16 in 1 / depth_scale metres, rounded; NaN, inf, <= 0 and
    values beyond 65535 units (65.535 m at millimetres) become 0 (invalid)."""
    with np.errstate(invalid="ignore", over="ignore"):
        units = np.asarray(depth, dtype=np.float64) * depth_scale
        np.rint(units, out=units)
        # NaN fails both comparisons, +-inf one of them: no isfinite pass is needed.
        units[~((units > 0) & (units <= 65535))] = 0
    return units.astype(np.uint16)


def depth_from_units(units: np.ndarray, depth_scale: float = 1000.0) -> np.ndarray:
    """(H, W) depth PNG values -> (H, W) float32 metres: what every reader of the format gets back."""
    return (units / depth_scale).astype(np.float32)


def frame_name(index: int) -> str:
    """'000007' for frame 7: the stem of every per-frame file."""
    if not isinstance(index, (int, np.integer)) or not 0 <= index <= 999_999:
        raise DatasetError(f"frame index {index!r}: must be an integer in [0, 999999] (six-digit file names)")
    return f"{int(index):06d}"


class DatasetWriter:
    """Writes a dataset folder, frame by frame, then the poses.

    Parameters
    ----------
    root : path
        The folder (created if needed). rgb/, depth/ and intrinsics.json are made at once; the
        other folders (semantic/, instance/, the noisy ones, detections/) with their first file, so
        data without labels has no label folders.
    intrinsics : Intrinsics
        The camera every image must match.
    depth_scale : float
        Depth units per metre in depth PNGs (1000: millimetres, the format's value).
    threads : int
        Threads that compress and write the images beside the caller (zlib releases the GIL);
        0 writes each file before `write` returns. With threads, `write` returns once the images
        are checked and filtered (`sensors.png.filter_up`, a copy the writer owns: the caller may
        reuse its arrays at once); `flush` and `close` wait for every file, and a failure of any
        file is raised there or by a later `write`, never lost. The files' bytes do not depend on
        it. Use the writer in a ``with`` block (or call `flush`) so its threads end with it.

    Re-opening a folder resumes it: frames already there are overwritten with identical bytes.
    Re-opening it with other intrinsics is an error.
    """

    def __init__(self, root: str | os.PathLike, intrinsics: Intrinsics, *, depth_scale: float = 1000.0,
                 threads: int = 0) -> None:
        if not (isinstance(depth_scale, (int, float)) and math.isfinite(depth_scale) and depth_scale > 0):
            raise DatasetError(f"depth_scale = {depth_scale!r}: must be a positive number of units per metre")
        if isinstance(threads, bool) or not isinstance(threads, int) or threads < 0:
            raise DatasetError(f"threads = {threads!r}: must be an integer >= 0 (0 writes in the caller's thread)")
        self.root = Path(root)
        self.intrinsics = intrinsics
        self.depth_scale = float(depth_scale)
        self.threads = threads
        self._pool: ThreadPoolExecutor | None = None
        self._queued: deque[Future] = deque()
        self._folders: set[str] = set()
        for name in ("rgb", "depth"):
            self._folder(name)
        doc = intrinsics.to_json(int(depth_scale) if float(depth_scale).is_integer() else depth_scale)
        data = (json.dumps(doc, indent=1) + "\n").encode()
        path = self.root / "intrinsics.json"
        if path.exists() and path.read_bytes() != data:
            raise DatasetError(f"{path} holds other intrinsics than {intrinsics.name!r} at "
                               f"{intrinsics.width}x{intrinsics.height}: write to an empty folder to start over")
        atomic_write(path, data)

    def __enter__(self) -> DatasetWriter:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.flush()
        else:
            self._discard()

    @property
    def _shape(self) -> tuple[int, int]:
        return self.intrinsics.height, self.intrinsics.width

    def _folder(self, name: str) -> Path:
        folder = self.root / name
        if name not in self._folders:
            folder.mkdir(parents=True, exist_ok=True)
            self._folders.add(name)
        return folder

    def _put(self, folder: str, stem: str, ext: str, data: bytes) -> None:
        atomic_write(self._folder(folder) / f"{stem}.{ext}", data)

    def _put_png(self, folder: str, stem: str, image: np.ndarray, codec: Deflate) -> None:
        """Write `image` as folder/stem.png, on a writer thread when there are any."""
        path = self._folder(folder) / f"{stem}.png"
        filtered = filter_up(image)
        if not self.threads:
            _write_png(path, filtered, codec)
            return
        # Finished files are collected first, so a failed one is raised by the next write.
        while self._queued and (self._queued[0].done() or len(self._queued) >= self.threads * QUEUED_PER_THREAD):
            self._queued.popleft().result()
        if self._pool is None:
            self._pool = ThreadPoolExecutor(self.threads, thread_name_prefix="png-writer")
        self._queued.append(self._pool.submit(_write_png, path, filtered, codec))

    def flush(self) -> None:
        """Wait until every image handed to `write` is on disk, and end the writer threads.

        Raises the first failure of a writer thread (an `OSError` naming the file, as the write in
        the caller's thread would have raised); the files queued after it are still written.
        """
        pool, self._pool = self._pool, None
        drain(self._queued, pool)

    def _discard(self) -> None:
        """Drop the queued images not yet begun and wait for those being written (after a failure)."""
        if self._pool is not None:
            self._pool.shutdown(cancel_futures=True)
            self._pool = None
        self._queued.clear()

    def _check(self, what: str, array: np.ndarray, kind: str) -> np.ndarray:
        """`array` if it is a `kind` image ("rgb", "depth" or "label") of the intrinsics' size."""
        array = np.asarray(array)
        shape = self._shape + ((3,) if kind == "rgb" else ())
        ok = {"rgb": array.dtype == np.uint8, "depth": array.dtype.kind == "f", "label": array.dtype == np.uint16}
        if array.shape != shape or not ok[kind]:
            want = {"rgb": "uint8", "depth": "float", "label": "uint16"}[kind]
            raise DatasetError(f"{what} is {array.dtype} {array.shape}; expected {want} {shape} "
                               f"(the intrinsics' {self.intrinsics.width}x{self.intrinsics.height})")
        return array

    def write(self, frame: Frame) -> None:
        """Write rgb/, depth/ and (when the frame has them) semantic/ and instance/ images of `frame.index`.

        Depth is stored as uint16 in 1 / depth_scale metres (`depth_to_units`). Every image is
        checked before any is written, so a bad frame leaves none of its files behind.
        """
        stem = frame_name(frame.index)
        rgb = self._check(f"frame {frame.index} rgb", frame.rgb, "rgb")
        depth = self._check(f"frame {frame.index} depth", frame.depth, "depth")
        labels = {k: self._check(f"frame {frame.index} {k}", v, "label")
                  for k, v in (("semantic", frame.semantic), ("instance", frame.instance)) if v is not None}
        self._put_png("rgb", stem, rgb, CODECS["rgb"])
        self._put_png("depth", stem, depth_to_units(depth, self.depth_scale), CODECS["depth"])
        for name, image in labels.items():
            self._put_png(name, stem, image, CODECS["label"])

    def write_noisy(self, index: int, depth: np.ndarray | None = None, rgb: np.ndarray | None = None) -> None:
        """Write depth_noisy/ ((H, W) float32 metres) and/or rgb_noisy/ ((H, W, 3) uint8) of frame `index`."""
        stem = frame_name(index)
        if depth is not None:
            depth = self._check(f"frame {index} noisy depth", depth, "depth")
            self._put_png("depth_noisy", stem, depth_to_units(depth, self.depth_scale), CODECS["depth"])
        if rgb is not None:
            self._put_png("rgb_noisy", stem, self._check(f"frame {index} noisy rgb", rgb, "rgb"), CODECS["rgb"])

    def write_detections(self, index: int, dets: Sequence[Detection]) -> None:
        """Write detections/NNNNNN.json and .png of frame `index` (`detections_to_files`)."""
        stem = frame_name(index)
        json_bytes, index_png = detections_to_files(dets, self._shape)
        # The PNG first: a reader looks for the JSON, so it never finds one without its image.
        self._put("detections", stem, "png", index_png)
        self._put("detections", stem, "json", json_bytes)

    def write_detector_classes(self, classes: Mapping[int, str]) -> None:
        """Write detections/classes.json: the name of every category id the detector may give."""
        for cid, name in classes.items():
            if isinstance(cid, bool) or not isinstance(cid, (int, np.integer)) or not isinstance(name, str) \
                    or not name:
                raise DatasetError(f"detector class {cid!r}: {name!r}: need an integer id and a non-empty name")
        doc = {"classes": [{"id": int(cid), "name": classes[cid]} for cid in sorted(classes)]}
        self._put("detections", "classes", "json", (json.dumps(doc, indent=1) + "\n").encode())

    def close(self, poses: np.ndarray, timestamps: np.ndarray, noisy_poses: np.ndarray | None = None) -> None:
        """Wait for every frame's files (`flush`), then write poses.txt (and poses_noisy.txt).

        Parameters
        ----------
        poses : (N, 4, 4) float64
            `T_world_camera` of frames 0..N-1, OpenCV camera axes.
        timestamps : (N,) float64
            Seconds.
        noisy_poses : (N, 4, 4) float64, optional
            Drifted odometry (`sensors.noise.OdometryDrift`).
        """
        self.flush()
        poses = check_poses("poses", poses)
        stamps = np.asarray(timestamps, dtype=np.float64)
        if stamps.shape != (len(poses),) or not np.isfinite(stamps).all():
            raise DatasetError(f"timestamps are {stamps.shape}; expected {len(poses)} finite numbers, one per pose")
        for i in range(len(poses)):
            for folder in ("rgb", "depth"):
                if not (self.root / folder / f"{i:06d}.png").exists():
                    raise DatasetError(f"{len(poses)} poses but {folder}/{i:06d}.png was never written")
        atomic_write(self.root / "poses.txt", tum_bytes(stamps, poses))
        if noisy_poses is not None:
            noisy = check_poses("noisy_poses", noisy_poses)
            if noisy.shape != poses.shape:
                raise DatasetError(f"noisy_poses are {noisy.shape}; expected {poses.shape} like poses")
            atomic_write(self.root / "poses_noisy.txt", tum_bytes(stamps, noisy))


def _write_png(path: Path, filtered: FilteredImage, codec: Deflate) -> None:
    atomic_write(path, filtered.encode(codec))


def drain(queued: deque[Future], pool: ThreadPoolExecutor | None) -> None:
    """Wait for every future in `queued` (emptying it), shut `pool` down, then raise the first
    failure: the work queued after a failed item still finishes, and no failure is lost."""
    failure = None
    while queued:
        try:
            queued.popleft().result()
        except Exception as e:
            failure = failure or e
    if pool is not None:
        pool.shutdown()
    if failure is not None:
        raise failure


def _size_text(shape: tuple[int, ...]) -> str:
    return f"{shape[1]}x{shape[0]}"


@dataclass(frozen=True)
class Categories:
    """The label map of a dataset's semantic ids (categories.json): ground truth's vocabulary.

    Attributes
    ----------
    names : dict of int to str
        Category id -> name.
    objects : frozenset of int
        The ids of kind "object"; the rest is structure (walls, floors).
    """

    names: dict[int, str]
    objects: frozenset[int]

    @property
    def object_names(self) -> list[str]:
        """The names of the object categories, by id."""
        return [self.names[i] for i in sorted(self.objects)]


def read_categories(root: str | os.PathLike) -> Categories:
    """The categories.json of the dataset folder `root`: ``{"categories": [{"id", "name", "kind"}, ...]}``
    with kind "object" or "structure". Ground truth: for oracles, scoring and exports, never the
    vocabulary of a pipeline."""
    path = Path(root) / "categories.json"
    doc = read_json(path, f"missing {path}: the label map of the semantic ids (simharness render writes it)")
    items = doc.get("categories") if isinstance(doc, dict) else None
    if not isinstance(items, list):
        raise DatasetError(f'{path} has no "categories" list; expected {{"categories": [{{"id", "name", "kind"}}]}}')
    names: dict[int, str] = {}
    objects: set[int] = set()
    for i, item in enumerate(items):
        ok = (isinstance(item, dict) and isinstance(item.get("id"), int) and not isinstance(item["id"], bool)
              and isinstance(item.get("name"), str) and item.get("kind") in ("object", "structure"))
        if not ok:
            raise DatasetError(f"{path} entry {i} = {item!r}: need an integer id, a name and kind "
                               f"'object' or 'structure'")
        names[item["id"]] = item["name"]
        if item["kind"] == "object":
            objects.add(item["id"])
    return Categories(names, frozenset(objects))


def _read_detector_classes(path: Path) -> dict[int, str]:
    doc = read_json(path, f"missing {path}: the detector's class names (simharness render writes it beside the "
                          f"detections; render the dataset again)")
    items = doc.get("classes") if isinstance(doc, dict) else None
    if not isinstance(items, list):
        raise DatasetError(f'{path} has no "classes" list; expected {{"classes": [{{"id", "name"}}]}}')
    out: dict[int, str] = {}
    for i, item in enumerate(items):
        ok = (isinstance(item, dict) and isinstance(item.get("id"), int) and not isinstance(item["id"], bool)
              and isinstance(item.get("name"), str) and item["name"] and item["id"] not in out)
        if not ok:
            raise DatasetError(f"{path} entry {i} = {item!r}: need a new integer id and a non-empty name")
        out[item["id"]] = item["name"]
    return out


class DatasetReader:
    """Reads a dataset folder, checking it as it goes; every problem is a `DatasetError` naming the file.

    Opening checks intrinsics.json, poses.txt and that rgb/ and depth/ (and semantic/, instance/,
    depth_noisy/, rgb_noisy/, detections/ where present) hold exactly one file per pose. Images are
    checked when read: mode, size, and depth units (`METRES_SUSPECT_M`).

    Attributes
    ----------
    root : Path
    intrinsics : Intrinsics
    depth_scale : float
        Depth units per metre of the depth PNGs.
    timestamps : (N,) float64
        Seconds.
    poses : (N, 4, 4) float64
        `T_world_camera`, OpenCV camera axes.
    """

    def __init__(self, root: str | os.PathLike) -> None:
        self.root = Path(root)
        if not self.root.is_dir():
            raise DatasetError(f"no dataset folder at {self.root}")
        self.intrinsics, self.depth_scale = self._read_intrinsics()
        self.timestamps, self.poses = read_tum(self.root / "poses.txt", "poses.txt")
        self._noisy_poses: np.ndarray | None = None
        for folder in ("rgb", "depth"):
            if not (self.root / folder).is_dir():
                raise DatasetError(f"missing folder {folder}/ in {self.root}")
        for folder, exts in (("rgb", ("png",)), ("depth", ("png",)), ("semantic", ("png",)), ("instance", ("png",)),
                             ("depth_noisy", ("png",)), ("rgb_noisy", ("png",)), ("detections", ("png", "json"))):
            if (self.root / folder).is_dir():
                self._check_folder(folder, exts)

    def _read_intrinsics(self) -> tuple[Intrinsics, float]:
        path = self.root / "intrinsics.json"
        doc = read_json(path, f"missing intrinsics.json in {self.root}", "intrinsics.json")
        if not isinstance(doc, dict):
            raise DatasetError(f"intrinsics.json holds a {type(doc).__name__}; expected an object with keys "
                               f"{', '.join(INTRINSICS_KEYS)}")
        missing = [k for k in INTRINSICS_KEYS if k not in doc]
        if missing:
            raise DatasetError(f"intrinsics.json: missing key {missing[0]!r} (needs {', '.join(INTRINSICS_KEYS)})")
        values = {}
        for key in (*INTRINSICS_KEYS, "depth_min", "depth_max"):
            v = doc.get(key)
            if key in doc and (isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v)):
                raise DatasetError(f"intrinsics.json: {key!r} = {v!r} is not a finite number")
            if key in doc:
                values[key] = int(v) if key in ("width", "height") and float(v).is_integer() else v
        scale = float(values.pop("depth_scale"))
        if scale <= 0:
            raise DatasetError(f"intrinsics.json: 'depth_scale' = {scale!r}: must be positive (1000: millimetres)")
        try:
            return Intrinsics(**values, name=str(doc.get("camera", "custom"))), scale
        except CameraError as e:
            raise DatasetError(f"intrinsics.json: {e}") from None

    def _check_folder(self, folder: str, exts: tuple[str, ...]) -> None:
        n = len(self.poses)
        for ext in exts:
            names = {p.name for p in (self.root / folder).iterdir() if _FRAME_FILE.match(p.name) and
                     p.name.endswith(f".{ext}")}
            expected = {f"{i:06d}.{ext}" for i in range(n)}
            if len(names) != n:
                hint = sorted(expected - names)[:1] or sorted(names - expected)[:1]
                raise DatasetError(f"poses.txt has {n} poses but {folder}/ holds {len(names)} .{ext} frames "
                                   f"(first unmatched: {folder}/{hint[0]})")
            if names != expected:
                raise DatasetError(f"missing frame file {folder}/{sorted(expected - names)[0]}")

    def __len__(self) -> int:
        return len(self.poses)

    def __iter__(self) -> Iterator[Frame]:
        """The frames in order (`frame`: without label images)."""
        return (self.frame(i) for i in range(len(self)))

    def has(self, name: str) -> bool:
        """Whether the folder holds `name`: "semantic", "instance", "depth_noisy", "rgb_noisy",
        "detections", "poses_noisy.txt", "scene.json", ..."""
        return (self.root / name).exists()

    def frame(self, i: int, *, noisy: bool = False) -> Frame:
        """Frame `i`: what the sensors gave, so semantic and instance are None (`labels` reads the truth).

        With `noisy`, depth, rgb and pose come from depth_noisy/, rgb_noisy/ and poses_noisy.txt,
        each where the folder has it (else the clean one).
        """
        self._check_index(i)
        depth_dir = "depth_noisy" if noisy and self.has("depth_noisy") else "depth"
        T = (self.noisy_poses() if noisy and self.has("poses_noisy.txt") else self.poses)[i].copy()
        return Frame(i, float(self.timestamps[i]), self.rgb(i, noisy=noisy), self.depth(i, folder=depth_dir),
                     None, None, T, self.intrinsics.K)

    def labels(self, i: int) -> LabelImages:
        """The ground-truth semantic and instance images of frame `i`; `DatasetError` where the folder
        has none (real robot data)."""
        self._check_index(i)
        for kind in _LABEL_KINDS:
            if not self.has(kind):
                raise DatasetError(f"{self.root}: no {kind}/ images (real robot data has no ground truth)")
        return LabelImages(i, self._image(f"semantic/{i:06d}.png", "semantic"),
                           self._image(f"instance/{i:06d}.png", "instance"))

    def categories(self) -> Categories:
        """The label map of semantic/ (categories.json, ground truth: `read_categories`)."""
        return read_categories(self.root)

    def detector_classes(self) -> dict[int, str]:
        """Category id -> class name of the detections (detections/classes.json): the detector's vocabulary."""
        return _read_detector_classes(self.root / "detections" / "classes.json")

    # One image of a frame: a PNG decode is most of a frame's cost, and scoring or cropping needs one kind.
    def rgb(self, i: int, *, noisy: bool = False) -> np.ndarray:
        """(H, W, 3) uint8 colour of frame `i` (from rgb_noisy/ with `noisy`, where the folder has it)."""
        self._check_index(i)
        folder = "rgb_noisy" if noisy and self.has("rgb_noisy") else "rgb"
        return self._image(f"{folder}/{i:06d}.png", "rgb")

    def label(self, i: int, kind: str) -> np.ndarray | None:
        """(H, W) uint16 `kind` ("semantic" or "instance") of frame `i`; None where the folder has none."""
        if kind not in _LABEL_KINDS:
            raise DatasetError(f"label kind {kind!r}: expected one of {', '.join(_LABEL_KINDS)}")
        self._check_index(i)
        return self._image(f"{kind}/{i:06d}.png", kind) if self.has(kind) else None

    def _check_index(self, i: int) -> None:
        if not 0 <= i < len(self):
            raise IndexError(f"frame {i}: the dataset has {len(self)} frames (0..{len(self) - 1})")

    def depth(self, i: int, *, folder: str = "depth") -> np.ndarray:
        """(H, W) float32 metres of frame `i` from `folder` (depth or depth_noisy); 0 = invalid."""
        rel = f"{folder}/{i:06d}.png"
        units = self._image(rel, "depth")
        valid = units > 0
        limit = METRES_SUSPECT_M * self.depth_scale
        if valid.any() and units[valid].max() < limit:
            want = "millimetres" if self.depth_scale == 1000 else f"units of 1/{self.depth_scale:g} m"
            raise DatasetError(f"{rel}: every valid depth is below {limit:g} (at most {int(units.max())}), which "
                               f"looks like metres; expected {want} (depth_scale {self.depth_scale:g})")
        depth = depth_from_units(units, self.depth_scale)
        near = depth[valid] < self.intrinsics.depth_min
        if near.size and near.mean() > NEAR_SUSPECT_SHARE:
            raise DatasetError(f"{rel}: {near.mean():.0%} of its valid depths lie nearer than the camera's minimum range "
                               f"{self.intrinsics.depth_min:g} m (intrinsics.json depth_min), which no camera measures: "
                               f"it looks like other units than depth_scale {self.depth_scale:g} says (centimetres "
                               f"where millimetres go?)")
        return depth

    def noisy_poses(self) -> np.ndarray:
        """(N, 4, 4) float64 drifted `T_world_camera` from poses_noisy.txt (read once, then a copy)."""
        if self._noisy_poses is None:
            _, poses = read_tum(self.root / "poses_noisy.txt", "poses_noisy.txt")
            if len(poses) != len(self):
                raise DatasetError(f"poses_noisy.txt has {len(poses)} poses; poses.txt has {len(self)}")
            self._noisy_poses = poses
        return self._noisy_poses.copy()

    def detections(self, i: int) -> list[Detection]:
        """The simulated detections of frame `i` (detections/NNNNNN.json + .png)."""
        stem = f"detections/{i:06d}"
        try:
            json_bytes, index_png = read_bounded(self.root / f"{stem}.json"), read_bounded(self.root / f"{stem}.png")
        except FileNotFoundError as e:
            raise DatasetError(f"missing detections file {Path(e.filename).relative_to(self.root)}") from None
        except OSError as e:
            raise DatasetError(f"cannot read {e.filename}: {e.strerror or e}") from None
        dets = detections_from_files(json_bytes, index_png, name=stem)
        if dets and dets[0].mask.shape != (self.intrinsics.height, self.intrinsics.width):
            raise DatasetError(f"{stem}.png is {_size_text(dets[0].mask.shape)}; intrinsics.json says "
                               f"{self.intrinsics.width}x{self.intrinsics.height}")
        return dets

    def _image(self, rel: str, kind: str) -> np.ndarray:
        """An image file checked for mode and size: rgb (H, W, 3) uint8, else (H, W) uint16 raw values."""
        try:
            data = read_bounded(self.root / rel)
        except FileNotFoundError:
            raise DatasetError(f"missing frame file {rel}") from None
        except OSError as e:
            raise DatasetError(f"frame file {rel}: {e.strerror or e}") from None
        mode, array = decode_png(data, rel)
        if kind == "rgb":
            if mode != "RGB":
                raise DatasetError(f"{rel} has mode {mode}; rgb must be 8-bit RGB")
        elif mode not in MODES_16BIT:
            bits = "is 8-bit" if mode in ("L", "P", "1") else f"has mode {mode}"
            what = "millimetres" if kind == "depth" else _LABEL_KINDS[kind]
            raise DatasetError(f"{rel} {bits}; {kind} must be 16-bit {what}")
        if array.shape[:2] != (self.intrinsics.height, self.intrinsics.width):
            raise DatasetError(f"{rel} is {_size_text(array.shape)}; intrinsics.json says "
                               f"{self.intrinsics.width}x{self.intrinsics.height}")
        return array if kind == "rgb" else array.astype(np.uint16)
