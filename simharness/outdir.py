"""Output paths of the commands: checked before any work, one writer at a time, never half stale.

An output folder is either fresh (absent or empty), resumed with the settings it records, or
refused with a message; ``--force`` clears it first. `locked` keeps a second process out of a
folder that one is writing (two runs of different seeds into one folder would interleave frames).
Paths are checked up front (`writable_dir`, `writable_file`), so a command that cannot write its
output says so before it computes anything, with exit code 2 and no traceback.
"""

from __future__ import annotations

import errno
import fcntl
import os
import shutil
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

from simharness.errors import UsageError

#: The lock file of a folder being written; hidden, and removed when the writer is done.
LOCK_NAME = ".simharness.lock"


def _reason(e: OSError) -> str:
    return e.strerror or type(e).__name__


def writable_dir(path: str | os.PathLike, what: str = "--out") -> Path:
    """`path` as a folder that exists and takes files (created if needed); `UsageError` naming it otherwise."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise UsageError(f"{what} {path}: is a file, not a folder; give a folder path")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise UsageError(f"{what} {path}: cannot create the folder ({_reason(e)})") from None
    # A probe file, not os.access: access() says yes to root on a read-only file system.
    probe = path / f".simharness-probe-{os.getpid()}"
    try:
        fd = os.open(probe, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
        os.close(fd)
        probe.unlink()
    except OSError as e:
        raise UsageError(f"{what} {path}: cannot write into the folder ({_reason(e)})") from None
    return path


def writable_file(path: str | os.PathLike, what: str = "--out") -> Path:
    """`path` as a file that can be written (its folder created if needed); `UsageError` naming it otherwise."""
    path = Path(path)
    if path.is_dir():
        raise UsageError(f"{what} {path}: is a folder; give a file path")
    writable_dir(path.parent if str(path.parent) else Path("."), what=f"{what} {path}: its folder")
    return path


def entries(folder: Path) -> list[Path]:
    """What `folder` holds, its lock file aside; [] when it does not exist."""
    if not folder.is_dir():
        return []
    return sorted(p for p in folder.iterdir() if p.name != LOCK_NAME)


def clear(folder: Path, what: str = "--out", keep: tuple[str, ...] = ()) -> None:
    """Remove everything in `folder` (its lock and the entries named in `keep` aside), refusing folders
    whose loss no flag should risk."""
    folder = Path(folder)
    if not [p for p in entries(folder) if p.name not in keep]:
        return
    resolved = folder.resolve()
    here = Path.cwd().resolve()
    if resolved == Path(resolved.anchor) or resolved == Path.home().resolve() or here.is_relative_to(resolved):
        raise UsageError(f"{what} {folder}: refusing to clear the root, home or current folder (or one above "
                         f"it); give a folder of its own")
    if (resolved / ".git").exists():
        raise UsageError(f"{what} {folder}: refusing to clear a git checkout; give a folder of its own")
    for p in (p for p in entries(folder) if p.name not in keep):
        try:
            if p.is_dir() and not p.is_symlink():
                shutil.rmtree(p)
            else:
                p.unlink()
        except OSError as e:
            raise UsageError(f"{what} {folder}: cannot clear {p.name} ({_reason(e)})") from None


@contextmanager
def locked(folder: str | os.PathLike, what: str = "--out") -> Iterator[Path]:
    """Hold the write lock of `folder` (created if needed) for the ``with`` block.

    Raises `UsageError` at once when another process holds it. The lock is the kernel's (flock),
    so a writer that dies releases it; the file is removed on the way out.
    """
    folder = writable_dir(folder, what)
    path = folder / LOCK_NAME
    while True:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as e:
            os.close(fd)
            if e.errno in (errno.EAGAIN, errno.EACCES):
                raise UsageError(f"{what} {folder}: another simharness process is writing into it; wait for it "
                                 f"to finish or choose another folder") from None
            raise UsageError(f"{what} {folder}: cannot lock it ({_reason(e)})") from None
        # The previous holder may have removed the file between our open and our lock: then we
        # hold a lock on nothing, and must lock the file that is there now.
        try:
            same = os.fstat(fd).st_ino == os.stat(path).st_ino
        except FileNotFoundError:
            same = False
        if same:
            break
        os.close(fd)
    try:
        yield folder
    finally:
        path.unlink(missing_ok=True)
        os.close(fd)


def prepare(folder: Path, *, records: str, same: bool | None, force: bool, what: str = "--out",
            resume_hint: str = "") -> str:
    """Decide what to do with an output folder before writing into it.

    Parameters
    ----------
    folder : Path
        The output folder (it may not exist).
    records : str
        Name of the file that says what the folder holds (run.json, render.json).
    same : bool or None
        Whether that record holds the settings of this call; None when there is no record.
    force : bool
        Clear the folder whatever it holds.
    resume_hint : str
        How to go on with the folder, added to the message of a refusal.

    Returns
    -------
    str
        "fresh" (absent, empty, or cleared by `force`) or "same" (it holds this call's settings).
        A folder that holds anything else raises `UsageError`, naming what it holds and `--force`.
    """
    if force:
        clear(folder, what)
        return "fresh"
    if not entries(folder):
        return "fresh"
    if same:
        return "same"
    if same is None:
        raise UsageError(f"{what} {folder}: the folder is not empty and holds no {records}, so it is no earlier "
                         f"output of this command; choose an empty or new folder, or give --force to clear it")
    raise UsageError(f"{what} {folder}: holds an earlier output with other settings ({records}); "
                     f"{resume_hint + ', ' if resume_hint else ''}choose another folder, or give --force to clear it")


def publish_folder(partial: Path, final: Path, *, keep: Callable[[Path], bool] | None = None) -> bool:
    """Move a finished folder into place in one rename, so that no reader sees half of it.

    simharness's one publisher of whole folders (files go through `scenes.io.atomic_write`). A
    `final` that holds something is replaced, unless ``keep(final)`` says it is another writer's
    finished result: then that is kept, `partial` is removed, and the return is False.
    """
    try:
        os.rename(partial, final)  # `final` absent or empty
        return True
    except OSError:
        pass
    if keep is not None and keep(final):
        shutil.rmtree(partial, ignore_errors=True)
        return False
    shutil.rmtree(final, ignore_errors=True)  # a failed, stale or altered earlier attempt
    os.rename(partial, final)
    return True
