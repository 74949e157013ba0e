"""Plain-text tables through rich: aligned columns, no colour codes, no wrapping at any width."""

from __future__ import annotations

from simharness.text_table import text_table


def test_columns_align_left_or_right_two_spaces_apart():
    text = text_table(("metric", "value", "status"), [("rooms.precision", "0.9000", "ok"), ("x", "12.5", "regressed")],
                      right=(1,))
    assert text.splitlines() == ["metric            value  status",
                                 "rooms.precision  0.9000  ok",
                                 "x                  12.5  regressed"]


def test_a_long_row_is_never_wrapped_or_cut_and_has_no_escape_codes():
    name = "a" * 250
    lines = text_table(("name", "n"), [(name, "1"), ("b", "22")], right=(1,)).splitlines()
    assert len(lines) == 3 and lines[1] == f"{name}   1" and lines[2].endswith(" 22")
    assert all("\x1b" not in line and line == line.rstrip() for line in lines)


def test_an_empty_table_is_its_header():
    assert text_table(("a", "b"), []) == "a  b"
