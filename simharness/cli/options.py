"""Command-line options generated from config dataclasses.

Every field of a config becomes one option: its type from the field's annotation
(`typing.get_type_hints`), its help from the field's entry in the class docstring, its default the
command's base config. Nested configs become groups of dotted options (``--objects.min-detection-rate``)
unless the command names a flat prefix for them (``--robot-speed``), and a command may keep an
older flat name for a field (``--rooms-rule`` for ``build.rooms.rule``). Unset options leave the
base config as it is, so a parsed command line is a base config with some paths replaced.
"""

from __future__ import annotations

import argparse
import dataclasses
import inspect
import math
import re
import types
import typing
from collections.abc import Callable, Iterable, Mapping
from typing import Any

from simharness.configs import Fill, config_class, field_types, replace_at
from simharness.errors import did_you_mean

#: The namespace key of a generated option: ``cfg:`` and its dotted path in the command's config.
_DEST = "cfg:"


def field_help(cls: type) -> dict[str, str]:
    """Field name -> its entry in the class docstring's ``Attributes`` section (``%`` escaped for argparse)."""
    doc = inspect.cleandoc(cls.__doc__ or "")
    out: dict[str, str] = {}
    section = doc.split("Attributes", 1)[-1]
    # numpydoc entries ``name : type`` with the text indented below; ``a, b : type`` documents both.
    for m in re.finditer(r"^(\w+(?:, \w+)*) : [^\n]+\n((?:[ ]{4}[^\n]*\n?)+)", section, re.M):
        text = " ".join(line.strip() for line in m.group(2).splitlines()).replace("%", "%%")
        for name in m.group(1).split(", "):
            out[name] = text
    return out


def whole(text: str) -> int:
    """An integer option's value."""
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None


def number(text: str) -> float:
    """A float option's value: finite or infinite, never NaN."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if math.isnan(v):
        raise argparse.ArgumentTypeError(f"{text!r} is not a number")
    return v


def path(text: str) -> str:
    """A path option's value: never empty (an empty path would be the current folder)."""
    if not text.strip():
        raise argparse.ArgumentTypeError(f"{text!r} is an empty path; give a file or folder name ('.' for the "
                                         f"current folder)")
    return text


def share(text: str) -> float:
    """A share's value: a number in [0, 1]."""
    v = number(text)
    if not 0.0 <= v <= 1.0:
        raise argparse.ArgumentTypeError(f"{text!r} is not a share in [0, 1]")
    return v


def names(text: str) -> tuple[str, ...]:
    """A ``tuple[str, ...]`` option's value: ``a,b,c``."""
    return tuple(p.strip() for p in text.split(","))


def pair(text: str) -> tuple[float, float]:
    """A ``tuple[float, float]`` option's value: ``LO,HI``."""
    parts = text.split(",")
    if len(parts) != 2:
        raise argparse.ArgumentTypeError(f"{text!r} is not two numbers LO,HI (e.g. 0.1,1.4)")
    return number(parts[0]), number(parts[1])


def size(text: str) -> tuple[int, int]:
    """An image size ``WIDTHxHEIGHT`` in pixels."""
    m = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", text)
    if not m:
        raise argparse.ArgumentTypeError(f"{text!r} is not WIDTHxHEIGHT in pixels, e.g. 320x240")
    return int(m.group(1)), int(m.group(2))


def choice(known: Iterable[str]) -> Callable[[str], str]:
    """A value that must be one of `known`, refused with the nearest name and all of them."""
    valid = tuple(known)

    def parse(text: str) -> str:
        if text not in valid:
            raise argparse.ArgumentTypeError(f"invalid choice: {text!r}.{did_you_mean(text, valid)} "
                                             f"(choose from {', '.join(valid)})")
        return text

    parse.__name__ = "choice"
    parse.valid = valid  # for its metavar
    return parse


#: The option type of each plain field type a config may have.
TYPES: dict[Any, Callable[[str], Any]] = {int: whole, float: number, str: str,
                                          tuple[str, ...]: names, tuple[float, float]: pair,
                                          tuple[int, int]: size}


def _plain(hint: Any) -> Any:
    """``X | None`` -> X; any other type as it is."""
    args = [a for a in typing.get_args(hint) if a is not type(None)]
    optional = typing.get_origin(hint) in (typing.Union, types.UnionType) and len(args) == 1
    return args[0] if optional else hint


@dataclasses.dataclass(frozen=True)
class Naming:
    """How one command names and types the options of its config.

    Attributes
    ----------
    prefixes : mapping of str to str
        Dotted path of a nested config -> the prefix of its fields' flags (``""``: flat, ``"robot-"``);
        a config not named here gets its parent's prefix and its own name and a dot (``objects.``).
    flags : mapping of str to str
        Dotted path of a field -> its flag, where it keeps an older name (``--rooms-rule``).
    skip : tuple of str
        Dotted paths (fields or whole configs) that get no option.
    types : mapping of str to callable
        Dotted path -> the option type, where the annotation's is not the right one (choices, sizes).
    metavars : mapping of str to str
        Dotted path -> the metavar shown in --help.
    hidden : tuple of str
        Dotted paths of nested configs whose options only ``--help-all`` shows, whatever their depth
        (a run's exploration settings, which matter only with ``--frames explore:POLICY``).
    helps : mapping of str to str
        Dotted path -> the whole help (its default included), where the command gives the field a
        meaning of its own.
    """

    prefixes: Mapping[str, str] = dataclasses.field(default_factory=lambda: {"": ""})
    flags: Mapping[str, str] = dataclasses.field(default_factory=dict)
    skip: tuple[str, ...] = ()
    types: Mapping[str, Callable[[str], Any]] = dataclasses.field(default_factory=dict)
    metavars: Mapping[str, str] = dataclasses.field(default_factory=dict)
    helps: Mapping[str, str] = dataclasses.field(default_factory=dict)
    hidden: tuple[str, ...] = ()

    def prefix(self, parent: str) -> str:
        if parent in self.prefixes:
            return self.prefixes[parent]
        up, _, name = parent.rpartition(".")
        return self.prefix(up) + name.replace("_", "-") + "."

    def flag(self, path: str) -> str:
        if path in self.flags:
            return self.flags[path]
        parent, _, name = path.rpartition(".")
        return "--" + self.prefix(parent) + name.replace("_", "-")


#: Nested configs this deep (the run's ``build.mesh``, ``render.robot``) are shown by ``--help-all``
#: only: ``--help`` stays a screen or two of the options most runs set.
HIDDEN_DEPTH = 2


class HelpAll(argparse.Action):
    """``--help-all``: the help with every option, the nested configs' fields included."""

    def __init__(self, option_strings, dest=argparse.SUPPRESS, default=argparse.SUPPRESS, help=None):
        super().__init__(option_strings, dest, nargs=0, default=default, help=help)

    def __call__(self, parser, namespace, values, option_string=None):
        for action in parser._actions:
            if hasattr(action, "full_help"):
                action.help = action.full_help
        parser.print_help()
        parser.exit()


def add_config_options(parser: argparse.ArgumentParser, cls: type, base: Any, naming: Naming = Naming(),
                       title: str | None = None, root: str = "", depth: int = 0) -> None:
    """One option per field of `cls` (nested configs walked into groups of their own), defaults from `base`.

    Options of configs nested `HIDDEN_DEPTH` deep or more are left out of ``--help`` and shown by
    ``--help-all``, which the parser gets with the first of them."""
    group = parser.add_argument_group(title) if title else parser
    helps = field_help(cls)
    hints = field_types(cls)
    nested = []
    for f in dataclasses.fields(cls):
        path = root + f.name
        hint = hints[f.name]
        if path in naming.skip:
            continue
        value = getattr(base, f.name) if base is not None else _default(f)
        sub = config_class(hint)
        if sub is not None:
            nested.append((sub, value, path, helps.get(f.name)))
            continue
        action = _add_option(group, path, hint, value, helps.get(f.name, ""), naming)
        if depth >= HIDDEN_DEPTH or root.rstrip(".") in naming.hidden:
            action.full_help, action.help = action.help, argparse.SUPPRESS
            if "--help-all" not in parser._option_string_actions:
                parser.add_argument("--help-all", action=HelpAll,
                                    help="show the help with every option, the nested settings' too, and exit")
    for sub, value, path, text in nested:
        add_config_options(parser, sub, value, naming,
                           f"{path} ({sub.__name__})" + (f": {text.rstrip('.')}" if text else ""), path + ".",
                           depth + 1)


def _default(f: dataclasses.Field) -> Any:
    """A field's default (MISSING where it has none: the command must be given it)."""
    return f.default_factory() if f.default_factory is not dataclasses.MISSING else f.default


def _add_option(group, path: str, hint: Any, default: Any, text: str, naming: Naming) -> argparse.Action:
    kw: dict[str, Any] = {"dest": _DEST + path, "default": argparse.SUPPRESS}
    plain = _plain(hint)
    if plain is bool:
        kw["action"] = argparse.BooleanOptionalAction if default else "store_true"
    else:
        kind = naming.types.get(path) or TYPES.get(plain)
        if kind is None:
            raise TypeError(f"config field {path}: no option type for {hint!r}; add one to "
                            f"simharness.cli.options.TYPES or the command's Naming.types")
        kw["type"] = kind
        kw["metavar"] = naming.metavars.get(path) or _metavar(kind, plain)
    given_help = naming.helps.get(path)
    kw["help"] = given_help.replace("%", "%%") if given_help else (text + " " if text else "") + _default_text(default)
    return group.add_argument(naming.flag(path), **kw)


def _default_text(default: Any) -> str:
    if default is dataclasses.MISSING:
        return "(required)"
    if default is None:
        return "(default: unset)"
    shown = ",".join(map(str, default)) if isinstance(default, tuple) else default
    return f"(default {shown})".replace("%", "%%")


def _metavar(kind: Callable, plain: Any) -> str:
    if kind is size:
        return "WxH"
    if hasattr(kind, "valid"):
        return "{" + ",".join(kind.valid) + "}"
    return {whole: "N", number: "X", pair: "LO,HI", names: "NAME,NAME,..."}.get(kind, "VALUE")


def given(args: argparse.Namespace, root: str = "") -> dict[str, Any]:
    """Dotted path (under `root`, relative to it) -> value of every generated option given on the command line."""
    start = _DEST + root
    return {k[len(start):]: v for k, v in vars(args).items() if k.startswith(start)}


def config_from(args: argparse.Namespace, base: Any, root: str = "", fill: Fill | None = None, at: str = "") -> Any:
    """`base` with the value of every option given under `root` put at `at` + its path under `root`
    (`fill` makes a None sub-config on the way, `simharness.configs.replace_at`)."""
    config = base
    for path, value in given(args, root).items():
        config = replace_at(config, at + path, value, fill)
    return config
