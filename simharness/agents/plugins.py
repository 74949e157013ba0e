"""A user's class named by import path (``module:Class``): the one loader of task agents and
exploration policies, whose errors name the kind, the name and what is valid."""

from __future__ import annotations

import importlib

from simharness.errors import UsageError, did_you_mean


def import_class(kind: str, name: str, members: tuple[str, ...], protocol: str, known: tuple[str, ...]) -> type:
    """The class ``module:Class`` names, checked to have `members` (those of `protocol`, a dotted
    path the message shows). `kind` (``agent``, ``policy``) and `known` (the built-in names) go into
    the `UsageError` raised for an unknown name, a module that does not import, a class it lacks, or a
    class without the members."""
    module, sep, attr = name.partition(":")
    if not sep or not module or not attr:
        raise UsageError(f"unknown {'exploration ' if kind == 'policy' else ''}{kind} {name!r}."
                         f"{did_you_mean(name, known)} Known: {', '.join(known)}, or MODULE:CLASS for your own")
    try:
        mod = importlib.import_module(module)
    except Exception as e:  # noqa: BLE001 - any failure of a user's module is theirs to read
        raise UsageError(f"{kind} {name!r}: module {module!r} does not import ({type(e).__name__}: {e})") from None
    cls = getattr(mod, attr, None)
    if cls is None:
        public = [n for n in vars(mod) if not n.startswith("_")]
        raise UsageError(f"{kind} {name!r}: module {module!r} has no {attr!r}.{did_you_mean(attr, public)}")
    missing = [m for m in members if not hasattr(cls, m)]
    if missing or not callable(cls):
        article = "an" if kind[0] in "aeiou" else "a"
        raise UsageError(f"{kind} {name!r}: {attr} lacks {', '.join(missing) or 'a constructor'}; {article} {kind} "
                         f"class has {', '.join(members)} ({protocol}) and is built as Class(setup)")
    return cls
