"""What the no-ground-truth audits trace: every file a block of code opens, through Python's audit
hook (the "open" event, raised by `open`, `Path.read_bytes`, `os.open` and so by numpy and Pillow
readers alike), and every module a source file imports."""

from __future__ import annotations

import ast
import os
import sys
from collections.abc import Iterator
from contextlib import contextmanager

_opened: list[str] | None = None
_hooked = False


def _record_open(event: str, args: tuple) -> None:
    if event == "open" and _opened is not None and isinstance(args[0], (str, bytes, os.PathLike)):
        _opened.append(os.path.abspath(os.fsdecode(args[0])))


@contextmanager
def traced_opens() -> Iterator[list[str]]:
    """The absolute path of every file opened inside the block, in order."""
    global _opened, _hooked
    if not _hooked:
        sys.addaudithook(_record_open)  # an audit hook cannot be removed: one for the session, switched by _opened
        _hooked = True
    _opened = []
    try:
        yield _opened
    finally:
        _opened = None


def imports(source: str) -> Iterator[tuple[int, str, tuple[str, ...]]]:
    """(line, module, names) of every absolute import in `source`, inside functions too:
    ``import a.b`` gives (line, "a.b", ()), ``from a import b, c`` gives (line, "a", ("b", "c"))."""
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield node.lineno, alias.name, ()
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            yield node.lineno, node.module, tuple(a.name for a in node.names)
