"""Every setting reachable from the command line has help text of its own, and ``--help`` stays a
screen or two: the nested settings (the pipeline's layers, the robot) are listed by ``--help-all``."""

import argparse
import contextlib
import dataclasses
import io
import re

import pytest

from simharness.cli import build_parser
from simharness.cli.options import add_config_options
from tests.simharness.cli.test_option_names import parsers

DEFAULT_TEXT = re.compile(r"\s*\((default[^)]*|required)\)\s*$")


def undocumented(parser: argparse.ArgumentParser) -> list[str]:
    """``prog: --option`` for each generated option whose help is only its default."""
    out = []
    for action in parser._actions:
        if not action.dest.startswith("cfg:"):
            continue
        text = getattr(action, "full_help", action.help) or ""
        if not DEFAULT_TEXT.sub("", text).strip():
            out.append(f"{parser.prog}: {action.option_strings[0]}")
    return out


def help_text(argv: list[str]) -> str:
    out = io.StringIO()
    with contextlib.redirect_stdout(out), pytest.raises(SystemExit):
        build_parser().parse_args(argv)
    return out.getvalue()


@dataclasses.dataclass(frozen=True)
class Planted:
    """A planted config.

    Attributes
    ----------
    documented : int
        What it is.
    near, far : float
        Documented together.
    """

    documented: int = 1
    near: float = 0.1
    far: float = 5.0
    bare: float = 2.0


def test_every_setting_of_every_command_has_help_text():
    every = list(parsers(build_parser()))
    generated = [a for p in every for a in p._actions if a.dest.startswith("cfg:")]
    assert len(generated) > 500
    assert [line for p in every for line in undocumented(p)] == []


def test_the_check_catches_an_undocumented_field():
    parser = argparse.ArgumentParser(prog="planted")
    add_config_options(parser, Planted, Planted())
    assert undocumented(parser) == ["planted: --bare"]
    assert "Documented together. (default 5.0)" == next(a.help for a in parser._actions if a.dest == "cfg:far")


def test_run_help_is_two_screens_and_help_all_lists_every_option():
    short, full = help_text(["run", "--help"]), help_text(["run", "--help-all"])
    assert len(short.splitlines()) <= 160 < len(full.splitlines())
    assert "--seed N" in short and "--segmenter NAME" in short and "--help-all" in short
    # The layers' internals, the robot mount and the exploration's settings: --help-all only.
    for hidden in ("--mesh.sdf-trunc-voxels", "--robot-speed", "--max-frames"):
        assert hidden not in short and hidden in full, hidden
    (run,) = [p for p in parsers(build_parser()) if p.prog == "simharness run"]
    for action in run._actions:
        for option in action.option_strings:
            assert option in full, option
