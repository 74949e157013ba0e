"""Plain-text tables through rich, for what the commands print and the reports hold.

The text has no colour codes and no width limit (a row is never wrapped or cut to a terminal's
width), so a log, a pipe or a test reads the same table as a terminal shows.
"""

from __future__ import annotations

import io
from collections.abc import Collection, Sequence

from rich.console import Console
from rich.table import Column, Table


def text_table(header: Sequence[str], rows: Sequence[Sequence[str]], *, right: Collection[int] = ()) -> str:
    """The table of `rows` under `header` as text, columns two spaces apart.

    Parameters
    ----------
    header : sequence of str
        Column titles.
    rows : sequence of sequences of str
        One cell per column each (cells are already formatted: numbers to their decimals).
    right : collection of int
        Indices of the columns aligned right (numbers, so that their decimal points line up);
        the others are aligned left.

    Returns
    -------
    str
        One line for the header, one per row, no trailing spaces and no final newline.
    """
    table = Table(*(_column(i, h, right) for i, h in enumerate(header)), box=None, show_edge=False,
                  pad_edge=False, padding=(0, 1), header_style="", expand=False)
    for r in rows:
        table.add_row(*r)
    out = io.StringIO()
    widths = [max(len(str(c)) for c in col) for col in zip(header, *rows)] if rows else [len(h) for h in header]
    console = Console(file=out, width=sum(widths) + 2 * len(widths) + 2, color_system=None, force_terminal=False,
                      legacy_windows=False, soft_wrap=False)
    console.print(table)
    return "\n".join(line.rstrip() for line in out.getvalue().splitlines())


def _column(index: int, title: str, right: Collection[int]) -> Column:
    return Column(title, justify="right" if index in right else "left", no_wrap=True)
