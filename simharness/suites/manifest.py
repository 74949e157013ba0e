"""A suite's manifest: one JSON line per item, and the hashes that tell a finished item's folder.

``manifest.jsonl`` holds one line per item, sorted by seed, rewritten whole (atomically) each time
an item finishes, so a suite killed at any moment leaves a manifest of the items it finished. Its
lines hold only what an item's bytes depend on and what they are (spec, settings, tree hash, file
count, sizes, status, error): no host, executor, time of day or seconds, so two runs of one suite
give the same manifest bytes on any executor. What a run took goes to ``timings.json`` beside it.

Each finished item folder holds ``SHA256SUMS`` (``sha256sum -c SHA256SUMS`` checks it): one line
``<sha256>  <path>`` per file, sorted by path. The item's tree hash is the sha256 of those bytes.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from scenes.io import atomic_write
from simharness.errors import UsageError

MANIFEST_NAME = "manifest.jsonl"


def item_name(seed: int) -> str:
    """The folder of a seed's item: ``seed-0007``."""
    return f"seed-{seed:04d}"

TIMINGS_NAME = "timings.json"
SUMS_NAME = "SHA256SUMS"


@dataclass(frozen=True)
class TreeDigest:
    """What an item folder holds.

    Attributes
    ----------
    tree_sha256 : str
        sha256 (hex) of the folder's SHA256SUMS bytes: one value for every byte of every file.
    files : int
        Number of files (SHA256SUMS aside).
    bytes : int
        Their total size in bytes.
    sizes : dict
        Bytes per top-level entry of the folder ("scene", "dataset"), for loaders to budget by.
    """

    tree_sha256: str
    files: int
    bytes: int
    sizes: dict[str, int]


@dataclass(frozen=True)
class ItemRecord:
    """One line of the manifest.

    Attributes
    ----------
    item : str
        The item's folder name under the suite folder ("seed-0007").
    seed : int
        The apartment's seed (also the seed of its tours and noise).
    status : str
        "done" (the folder holds every file, as `digest` says) or "failed" (after every retry).
    spec : dict
        The `ApartmentSpec` generated, as scene.json records it.
    settings : dict
        The render settings every item of the suite shares (camera, size, renderer, noise, robot).
    digest : TreeDigest or None
        The folder's hashes and sizes where done; None where failed.
    error : str or None
        ``"ExceptionType: message"`` of the last attempt where failed; None where done.
    """

    item: str
    seed: int
    status: str
    spec: dict[str, Any]
    settings: dict[str, Any]
    digest: TreeDigest | None = None
    error: str | None = None

    def to_json(self) -> str:
        doc = asdict(self)
        digest = doc.pop("digest") or {"tree_sha256": None, "files": None, "bytes": None, "sizes": None}
        return json.dumps({**doc, **digest}, sort_keys=True)

    @classmethod
    def from_json(cls, line: str) -> ItemRecord:
        doc = json.loads(line)
        digest = {k: doc.pop(k) for k in ("tree_sha256", "files", "bytes", "sizes")}
        return cls(**doc, digest=TreeDigest(**digest) if digest["tree_sha256"] else None)


def _file_sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def sums_bytes(folder: Path) -> tuple[bytes, dict[str, int]]:
    """The SHA256SUMS text of every file under `folder` (its own SHA256SUMS aside) and bytes per top entry."""
    lines, sizes = [], {}
    for path in sorted(p for p in folder.rglob("*") if p.is_file()):
        rel = path.relative_to(folder).as_posix()
        if rel == SUMS_NAME:
            continue
        lines.append(f"{_file_sha256(path)}  {rel}\n")
        top = rel.split("/", 1)[0]
        sizes[top] = sizes.get(top, 0) + path.stat().st_size
    return "".join(lines).encode(), sizes


def seal(folder: Path) -> TreeDigest:
    """Write `folder`'s SHA256SUMS and return its digest (called by the item, on its own folder)."""
    data, sizes = sums_bytes(folder)
    atomic_write(folder / SUMS_NAME, data)
    return TreeDigest(hashlib.sha256(data).hexdigest(), data.count(b"\n"), sum(sizes.values()), sizes)


def verify(folder: Path, digest: TreeDigest) -> bool:
    """Whether `folder` holds exactly the files `digest` was made of (every byte read again)."""
    if not folder.is_dir():
        return False
    data, _ = sums_bytes(folder)
    return hashlib.sha256(data).hexdigest() == digest.tree_sha256


def read_manifest(out: Path) -> dict[int, ItemRecord]:
    """The records of ``out/manifest.jsonl`` by seed; {} where there is none.

    Raises `UsageError` naming the line that is not a record (a manifest edited by hand or cut).
    """
    path = out / MANIFEST_NAME
    if not path.exists():
        return {}
    records = {}
    for n, line in enumerate(path.read_text().splitlines(), 1):
        try:
            record = ItemRecord.from_json(line)
            if isinstance(record.seed, bool) or not isinstance(record.seed, int) or record.seed < 0:
                raise ValueError(f"seed {record.seed!r} is not an integer >= 0")
            if record.item != item_name(record.seed):
                # An item is the suite's folder of its seed: a name such as ../elsewhere points out of the suite.
                raise ValueError(f"item {record.item!r} is not the folder of seed {record.seed}, "
                                 f"{item_name(record.seed)!r}")
        except (ValueError, TypeError, KeyError, AttributeError) as e:
            raise UsageError(f"{path}: line {n} is no manifest record ({e}); give --force to build the suite "
                             f"again from scratch") from None
        records[record.seed] = record
    return records


def write_manifest(out: Path, records: dict[int, ItemRecord]) -> None:
    """Rewrite ``out/manifest.jsonl`` whole, sorted by seed (the order never depends on who finished first)."""
    text = "".join(records[s].to_json() + "\n" for s in sorted(records))
    atomic_write(out / MANIFEST_NAME, text.encode())


def write_timings(out: Path, doc: dict[str, Any]) -> None:
    """``out/timings.json``: what this run took (executor, workers, seconds and attempts per item)."""
    atomic_write(out / TIMINGS_NAME, (json.dumps(doc, indent=1, sort_keys=True) + "\n").encode())


def read_timings(out: Path) -> dict[str, Any]:
    """The item timings of an earlier run, to carry over for items skipped now; {} where unreadable."""
    try:
        doc = json.loads((out / TIMINGS_NAME).read_text())
    except (OSError, ValueError):
        return {}
    items = doc.get("items") if isinstance(doc, dict) else None
    return items if isinstance(items, dict) else {}

