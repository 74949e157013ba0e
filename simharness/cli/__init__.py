"""The `simharness` command line. Options are generated from the config dataclasses
(`simharness.cli.options`), whose field docstrings become the help text, so the CLI and the code
never disagree; the subcommands live in the ``commands_*`` modules of this package.

This module loads nothing heavy by itself: `main` installs the signal handlers first
(`simharness.signals`), then loads the commands, so Ctrl-C at any moment is handled the same way.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import threading

from simharness import __version__, signals

__all__ = ["build_parser", "field_help", "main", "parse_seeds"]


def __getattr__(name: str):
    # Importable from here as ever, loaded on first use: they pull in the packages below.
    if name == "field_help":
        from simharness.cli.options import field_help

        return field_help
    if name == "parse_seeds":
        from simharness.cli.common import parse_seeds

        return parse_seeds
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


class _Parser(argparse.ArgumentParser):
    """argparse with a short usage on errors: the generated options make a usage of a hundred lines,
    and a bad value is named in two (``--help`` lists every option). No abbreviations (the subcommands'
    parsers are of this class too): with hundreds of generated options, ``--floors`` must mean the
    apartment's floors, never "ambiguous: --floors.gap or --floors.quantile"."""

    def __init__(self, *args, **kwargs) -> None:
        kwargs.setdefault("allow_abbrev", False)
        super().__init__(*args, **kwargs)

    def error(self, message: str):
        self.exit(2, f"usage: {self.prog} [options] (--help lists them)\n{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    from simharness.cli import (commands_benchmark, commands_explore, commands_export, commands_llm, commands_pipeline,
                                commands_scene, commands_sweep, commands_tasks)

    parser = _Parser(prog="simharness", description="A simulation-in-the-loop test harness for "
                                     "hierarchical 3D scene graph pipelines: generate apartments, render RGB-D "
                                     "datasets, build and score scene graphs, run the whole loop and check it "
                                     "against a baseline, evaluate LLM room polling and tasks executed by the robot.")
    parser.add_argument("--version", action="version", version=f"simharness {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    commands_scene.add_parsers(sub)
    commands_pipeline.add_parsers(sub)
    commands_explore.add_parsers(sub)
    commands_benchmark.add_parser(sub)
    commands_sweep.add_parser(sub)
    commands_export.add_parsers(sub)
    commands_llm.add_parsers(sub)
    commands_tasks.add_parsers(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run one command line; its exit code: 0, 1 (a regression or failed gate), 2 (bad input), 3 (a
    bug), or 128 + N when signal N (Ctrl-C, SIGTERM) stopped it (`simharness.signals`).

    With `argv` None (this process's own command line), a stopped command ends the process once its
    message is out, without waiting for worker threads still busy (an LLM call in flight, a mesh
    being written): what they would finish is redone by the next run, which clears unfinished stages.
    """
    command, code = "simharness", None
    with signals.handlers():
        try:
            with signals.held():  # the commands' modules load whole, then an interruption is handled
                from simharness.errors import ERRORS

                parser = build_parser()
            args = parser.parse_args(argv)
            command = f"simharness {args.command}"
            code = _run(args, command, ERRORS)
        except KeyboardInterrupt:
            pass
        stopped = signals.received()
    if stopped is None and code is None:
        stopped = signal.SIGINT  # a KeyboardInterrupt raised by code, not by a signal
    if stopped is None:
        return code
    print(f"{command}: interrupted ({signal.Signals(stopped).name}): what it finished is kept; give the same "
          f"command again (with --resume where it has one) to go on", file=sys.stderr)
    code = signals.exit_code(stopped)
    if argv is None and threading.active_count() > 1:
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)
    return code


def _run(args: argparse.Namespace, command: str, errors: tuple[type[Exception], ...]) -> int | None:
    """The command's exit code; None where it failed because a signal stopped it."""
    from simharness.errors import UsageError

    try:
        if getattr(args, "resume", False) and getattr(args, "force", False):
            raise UsageError("--resume and --force contradict each other: --resume goes on with the output folder, "
                             "--force clears it first; give one")
        code = args.func(args)
    except errors as e:
        if signals.received():
            return None  # a reader that stopped because its writer was interrupted, say
        print(f"{command}: error: {e}", file=sys.stderr)
        return 2
    except OSError as e:
        if signals.received():
            return None
        # A path the user gave that cannot be read or written (a file where a folder goes, no
        # permission, a full disk): bad input, named, never 1, which says "regression".
        where = f" {e.filename}:" if e.filename else ""
        print(f"{command}: error:{where} {e.strerror or e}", file=sys.stderr)
        return 2
    except Exception:
        if signals.received():
            return None  # raised by the interruption (a module whose start-up it cut short), not a bug
        # A bug of ours: its traceback helps the report, and 3 keeps it apart from 1 (a regression).
        import traceback

        traceback.print_exc()
        print(f"{command}: internal error (a bug: please report it with the traceback above)", file=sys.stderr)
        return 3
    return None if signals.received() else code


if __name__ == "__main__":
    sys.exit(main())
