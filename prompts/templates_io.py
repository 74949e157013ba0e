"""Loading and filling prompt templates, and the paper's way of listing objects."""

from __future__ import annotations

import difflib
import re
import string
from collections import Counter
from collections.abc import Iterable
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

TEMPLATE_DIR = Path(__file__).parent / "templates"
_FILE = re.compile(r"^(?P<name>[a-z_]+)@(?P<version>\d+)\.txt$")


class PromptError(ValueError):
    """An unknown template, a missing variable, or a malformed template file."""


def did_you_mean(name: object, known: Iterable[str], cutoff: float = 0.6) -> str:
    """``" Did you mean 'x'?"`` for the known name closest to `name`, or ``""`` when none is close.

    The one "did you mean" of `prompts`, which imports nothing of ours.
    """
    close = difflib.get_close_matches(str(name), list(known), n=1, cutoff=cutoff)
    return f" Did you mean {close[0]!r}?" if close else ""


@dataclass(frozen=True)
class Template:
    """A prompt template: `system` and `user` texts with ``$variables``."""

    name: str
    version: int
    system: str
    user: str
    variables: tuple[str, ...]

    @property
    def id(self) -> str:
        return f"{self.name}@{self.version}"

    def render(self, **values: object) -> Prompt:
        missing = [v for v in self.variables if v not in values]
        extra = [v for v in values if v not in self.variables]
        if missing or extra:
            raise PromptError(f"template {self.id} takes {list(self.variables)}; "
                              f"missing {missing}, unexpected {extra}")
        text = {k: str(v) for k, v in values.items()}
        return Prompt(self.id, string.Template(self.system).substitute(text),
                      string.Template(self.user).substitute(text))


@dataclass(frozen=True)
class Prompt:
    """A filled template: what goes into a chat request."""

    template: str  # "name@version"
    system: str
    user: str


def names() -> list[str]:
    """Names of the available templates."""
    return sorted({m.group("name") for p in TEMPLATE_DIR.iterdir() if (m := _FILE.match(p.name))})


@lru_cache(maxsize=None)
def load(name: str, version: int | None = None) -> Template:
    """The template `name` at `version` (default: its newest)."""
    found = {}
    for p in TEMPLATE_DIR.iterdir():
        m = _FILE.match(p.name)
        if m and m.group("name") == name:
            found[int(m.group("version"))] = p
    if not found:
        raise PromptError(f"unknown prompt template {name!r}.{did_you_mean(name, names())} "
                          f"Known: {', '.join(names())}")
    v = max(found) if version is None else version
    if v not in found:
        raise PromptError(f"template {name!r} has no version {v}; versions: {sorted(found)}")
    return _parse(name, v, found[v].read_text())


def render(name: str, **values: object) -> Prompt:
    """Fill the newest version of template `name`."""
    return load(name).render(**values)


def _parse(name: str, version: int, text: str) -> Template:
    lines = [ln for ln in text.splitlines() if not ln.startswith("#")]
    sections: dict[str, list[str]] = {}
    current = None
    for ln in lines:
        if ln.strip() in ("[system]", "[user]"):
            current = ln.strip()[1:-1]
            sections[current] = []
        elif current is not None:
            sections[current].append(ln)
    if set(sections) != {"system", "user"}:
        raise PromptError(f"template {name}@{version} needs a [system] and a [user] section")
    system, user = ("\n".join(sections[k]).strip() for k in ("system", "user"))
    variables = tuple(sorted({m.group("named") or m.group("braced")
                              for m in string.Template.pattern.finditer(system + "\n" + user)
                              if m.group("named") or m.group("braced")}))
    return Template(name, version, system, user, variables)


_IRREGULAR = {"mouse": "mice", "scissors": "scissors", "shelf": "shelves", "knife": "knives", "person": "people",
              "skis": "skis", "glass": "glasses"}


def pluralize(noun: str) -> str:
    """English plural of a category name: "chair" -> "chairs", "wine glass" -> "wine glasses"."""
    head, _, last = noun.rpartition(" ")
    prefix = head + " " if head else ""
    if last in _IRREGULAR:
        return prefix + _IRREGULAR[last]
    if re.search(r"(s|x|z|ch|sh)$", last):
        return prefix + last + "es"
    if re.search(r"[^aeiou]y$", last):
        return prefix + last[:-1] + "ies"
    return prefix + last + "s"


def format_objects(categories: Iterable[str]) -> str:
    """Objects listed like the paper: ``"1 bowl, 3 chairs, 3 potted plants"`` (sorted by name)."""
    counts = Counter(categories)
    if not counts:
        return "no objects"
    return ", ".join(f"{n} {c if n == 1 else pluralize(c)}" for c, n in sorted(counts.items()))
