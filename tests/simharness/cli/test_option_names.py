"""No prefix of an option of any command is taken for another option: abbreviations are off on every
parser, so a prefix such as ``--floors`` of the floors layer's ``--floors.gap`` can never be "ambiguous:
--floors.gap or --floors.quantile"; the checker is shown to catch a planted clash."""

import argparse
import contextlib
import io

import pytest

from simharness.cli import build_parser, main


def parsers(parser: argparse.ArgumentParser):
    """`parser` and every subcommand's parser under it, at any depth."""
    yield parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub in dict.fromkeys(action.choices.values()):  # an alias names the same parser twice
                yield from parsers(sub)


def taken_prefixes(parser: argparse.ArgumentParser) -> list[str]:
    """``prog: PREFIX -> OPTION`` for each prefix of a long option that is no option itself and that
    `parser` would still read as an option (an abbreviation), or refuse as ambiguous."""
    found = []
    strings = set(parser._option_string_actions)
    for option in sorted(s for s in strings if s.startswith("--")):
        for n in range(3, len(option)):
            prefix = option[:n]
            if prefix in strings:
                continue  # an option of its own: typed whole, it is that option
            try:
                with contextlib.redirect_stderr(io.StringIO()):
                    read = parser._parse_optional(prefix)
            except SystemExit:
                read = (None, "ambiguous")
            if read is not None and (read[0] is not None or read[1] == "ambiguous"):
                found.append(f"{parser.prog}: {prefix} -> {read[1]}")
    return found


def test_no_prefix_of_an_option_is_taken_for_an_option_on_any_command():
    every = list(parsers(build_parser()))
    names = {p.prog.removeprefix("simharness").strip() for p in every}
    assert {"", "run", "benchmark", "sweep", "render", "build", "generate", "eval-polling", "mock-llm serve"} <= names
    assert sum(len(p._option_string_actions) for p in every) > 600
    assert [p.prog for p in every if p.allow_abbrev] == []
    assert [line for p in every for line in taken_prefixes(p)] == []


def test_the_check_catches_a_planted_clash():
    planted = argparse.ArgumentParser(prog="planted")  # argparse's default: abbreviations on
    planted.add_argument("--floors.gap")
    planted.add_argument("--floors.quantile")
    planted.add_argument("--rooms")
    found = taken_prefixes(planted)
    assert "planted: --floors -> ambiguous" in found and "planted: --roo -> --rooms" in found
    # The same options with abbreviations off: nothing is taken for them.
    planted.allow_abbrev = False
    assert taken_prefixes(planted) == []


def test_the_apartments_floors_and_the_floors_layers_options_are_apart(capsys):
    from simharness.cli.common import base_config, run_config_from

    args = build_parser().parse_args(["run", "--seed", "5", "--floors", "3", "--rooms", "24", "--floors.gap", "0.8",
                                      "--out", "x"])
    config = run_config_from(args, base_config(args))
    assert (config.spec().seed, config.spec().floors, config.spec().rooms) == (5, 3, 24)
    assert config.build.floors.gap == 0.8
    # An abbreviation is refused, naming the option argparse did not find.
    with pytest.raises(SystemExit) as exit_:
        main(["run", "--seed", "5", "--floor", "3", "--out", "x"])
    assert exit_.value.code == 2
    assert "unrecognized arguments: --floor 3" in capsys.readouterr().err
