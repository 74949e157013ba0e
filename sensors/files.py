"""Reading a file a user names, bounded: a regular file of at most a given size, or an `OSError` naming it.

A path to a device (``/dev/zero``), a pipe or a folder where a file goes, or a file far larger than
any the format holds, is refused before it is read, instead of being read until memory runs out.
The error is an `OSError` with the path as its ``filename``, so every reader's handling of an
unreadable file applies, and the CLI names the path (exit 2). `scenes.io.read_bounded` is the
same rule for scene files (`scenes` imports nothing of ours).
"""

from __future__ import annotations

import errno
import json
import os
import stat
from pathlib import Path
from typing import Any

from sensors.errors import DatasetError

#: The largest file read by default: far beyond any frame, pose list, graph or answer these formats hold.
MAX_READ_BYTES = 1 << 30


def read_bounded(path: str | os.PathLike, limit: int = MAX_READ_BYTES) -> bytes:
    """The bytes of the regular file `path`, at most `limit` of them (see the module docstring)."""
    path = Path(path)
    info = path.stat()  # FileNotFoundError as any read gives
    if stat.S_ISDIR(info.st_mode):
        raise IsADirectoryError(errno.EISDIR, "is a folder, not a file", str(path))
    if not stat.S_ISREG(info.st_mode):
        raise OSError(errno.EINVAL, "is a device, pipe or socket, not a regular file", str(path))
    if info.st_size > limit:
        raise OSError(errno.EFBIG, f"holds {info.st_size} bytes, more than the {limit} a file of it may", str(path))
    with open(path, "rb") as f:
        data = f.read(limit + 1)
    if len(data) > limit:
        raise OSError(errno.EFBIG, f"grew past {limit} bytes while it was read", str(path))
    return data


def read_json(path: Path, missing: str, shown: str | None = None) -> Any:
    """The JSON document of a dataset file, read bounded; a `DatasetError` saying `missing` where it
    is absent, else naming it (as `shown`, default its path): unreadable, or not JSON."""
    try:
        return json.loads(read_bounded(path))
    except FileNotFoundError:
        raise DatasetError(missing) from None
    except OSError as e:
        raise DatasetError(f"cannot read {path}: {e.strerror or e}") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise DatasetError(f"{shown or path} is not JSON: {e}") from None
