"""The `simharness` command line. Options are generated from the config dataclasses
(`simharness.cli.options`), whose field docstrings become the help text, so the CLI and the code
never disagree; the subcommands live in the ``commands_*`` modules of this package."""

from __future__ import annotations

import argparse
import sys

from simharness import __version__
from simharness.cli.common import parse_seeds
from simharness.cli.options import field_help
from simharness.errors import ERRORS, UsageError

__all__ = ["build_parser", "field_help", "main", "parse_seeds"]


class _Parser(argparse.ArgumentParser):
    """argparse with a short usage on errors: the generated options make a usage of a hundred lines,
    and a bad value is named in two (``--help`` lists every option)."""

    def error(self, message: str):
        self.exit(2, f"usage: {self.prog} [options] (--help lists them)\n{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    from simharness.cli import commands_export, commands_llm, commands_pipeline, commands_scene
    from simharness.suites import benchmark, sweep_cli

    parser = _Parser(prog="simharness", description="A simulation-in-the-loop test harness for "
                                     "hierarchical 3D scene graph pipelines: generate apartments, render RGB-D "
                                     "datasets, build and score scene graphs, run the whole loop and check it "
                                     "against a baseline, evaluate LLM room polling.")
    parser.add_argument("--version", action="version", version=f"simharness {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    commands_scene.add_parsers(sub)
    commands_pipeline.add_parsers(sub)
    benchmark.add_parser(sub)
    sweep_cli.add_parser(sub)
    commands_export.add_parsers(sub)
    commands_llm.add_parsers(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        if getattr(args, "resume", False) and getattr(args, "force", False):
            raise UsageError("--resume and --force contradict each other: --resume goes on with the output folder, "
                             "--force clears it first; give one")
        return args.func(args)
    except ERRORS as e:
        print(f"simharness {args.command}: error: {e}", file=sys.stderr)
        return 2
    except OSError as e:
        # A path the user gave that cannot be read or written (a file where a folder goes, no
        # permission, a full disk): bad input, named, never 1, which says "regression".
        where = f" {e.filename}" if e.filename else ""
        print(f"simharness {args.command}: error:{where}: {e.strerror or e}", file=sys.stderr)
        return 2
    except Exception:
        # A bug of ours: its traceback helps the report, and 3 keeps it apart from 1 (a regression).
        import traceback

        traceback.print_exc()
        print(f"simharness {args.command}: internal error (a bug: please report it with the traceback above)",
              file=sys.stderr)
        return 3


if __name__ == "__main__":
    sys.exit(main())
