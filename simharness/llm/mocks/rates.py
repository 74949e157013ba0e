"""How often a recorded model gives invalid room answers: the rates of the `prior` mock, measured.

`measure_rates` reads a recording (`RecordingLLM`, ``--record FILE``) and sorts every answer to a
room prompt (direct classification and polling votes, either prompt variant) into:

* valid: one allowed room type (`sg_pipeline.llm.parsing.parse_label`);
* hedge: two room types or more with a word of doubt (`is_hedge`);
* off list: a home room type the prompt did not offer;
* hallucination: a room that is no home room type ("attic", "conference room");
* malformed: anything else (empty, evasive, broken JSON).

The allowed types come from each recorded prompt (recordings hold the prompt's text); a recording
made before prompts were kept is read against `labels` for direct classification, and its votes
are skipped. The mock hedges only on a close call (its two best types close, `PriorLLM.close_call`),
so the hedge rate is the recorded hedges over the answers to the prompts that are close calls to
the default mock (all answers, for a recording without prompts); `RecordedRates.options` gives the ``--malformed-rate``,
``--hallucination-rate`` and ``--hedge-rate`` that make the `prior` mock answer the same way.
"""

from __future__ import annotations

import json
import os
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from sg_pipeline.llm.parsing import ROOM_SYNONYMS, is_hedge, normalize, parse_label
from sg_pipeline.room_classification import HOME_ROOM_TYPES
from simharness.errors import UsageError
from simharness.llm.mocks.prior import PriorLLM
from simharness.llm.mocks.reading import read

#: Words that make a short answer a room, if no home room type: a hallucinated room.
_PLACES = ("room", "attic", "basement", "cellar", "balcony", "loft", "porch", "sunroom", "conservatory", "library",
           "studio", "terrace", "patio", "veranda", "mudroom", "chapel", "hall")
KINDS = ("valid", "hedge", "off_list", "hallucination", "malformed")


@dataclass(frozen=True)
class RecordedRates:
    """Invalid room answers of a recording.

    Attributes
    ----------
    backend : str
        The recorded backend's name.
    counts : dict of str to int
        Answers of each kind (`KINDS`).
    close_answers : int
        Answers to the prompts that are close calls to the default `prior` mock (over which
        `hedge_rate` is taken); 0 where the recording holds no prompts.
    skipped : int
        Room answers that could not be read (votes recorded without their prompt).
    """

    backend: str
    counts: dict[str, int] = field(default_factory=dict)
    close_answers: int = 0
    skipped: int = 0

    @property
    def answers(self) -> int:
        return sum(self.counts.values())

    def share(self, kind: str) -> float:
        return self.counts.get(kind, 0) / self.answers if self.answers else 0.0

    @property
    def hedge_rate(self) -> float:
        """Hedges per answer to a close call (per answer, where prompts were not recorded)."""
        if not self.close_answers:
            return self.share("hedge")
        return min(1.0, self.counts.get("hedge", 0) / self.close_answers)

    def options(self) -> list[str]:
        """The command-line options that give the `prior` mock these rates."""
        return [f"--malformed-rate {self.share('malformed'):.4g}",
                f"--hallucination-rate {self.share('hallucination'):.4g}", f"--hedge-rate {self.hedge_rate:.4g}"]


def classify_answer(text: str, allowed: Sequence[str]) -> str:
    """The kind (`KINDS`) of one room answer given the allowed types."""
    if is_hedge(text, allowed):
        return "hedge"
    if parse_label(text, allowed) is not None:
        return "valid"
    if parse_label(text, HOME_ROOM_TYPES) is not None:
        return "off_list"
    norm = normalize(text if isinstance(text, str) else "")
    words = norm.split()
    if 0 < len(words) <= 5 and norm not in ROOM_SYNONYMS and any(w in _PLACES for w in words):
        return "hallucination"
    return "malformed"


def measure_rates(path: str | os.PathLike, labels: Sequence[str] = HOME_ROOM_TYPES) -> RecordedRates:
    """The rates of the recording at `path` (see the module docstring)."""
    p = Path(path)
    try:
        lines = p.read_text().splitlines()
        backend = str(json.loads(lines[0])["backend"])
    except FileNotFoundError:
        raise UsageError(f"no recording at {p}") from None
    except (IndexError, json.JSONDecodeError, KeyError, TypeError):
        raise UsageError(f"{p} is not a recording (its first line must be {{\"backend\": NAME}})") from None
    counts: Counter[str] = Counter()
    close = skipped = 0
    mock = PriorLLM()
    for i, line in enumerate(lines[1:], start=2):
        try:
            doc = json.loads(line)
        except json.JSONDecodeError:
            raise UsageError(f"{p}:{i}: not a recorded answer") from None
        template = str(doc.get("template") or "")
        if not template.startswith(("room_classify", "room_poll")):
            continue
        prompt = read(doc["prompt"]) if doc.get("prompt") else None
        allowed = prompt.labels if prompt else (tuple(labels) if template.startswith("room_classify") else ())
        if not allowed:
            skipped += 1
            continue
        counts[classify_answer(doc.get("text") or "", allowed)] += 1
        close += prompt is not None and mock.close_call(prompt, float(doc.get("temperature", 0.1)))
    return RecordedRates(backend, {k: counts.get(k, 0) for k in KINDS}, close, skipped)
