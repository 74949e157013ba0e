"""The room-polling study of the paper, on rooms whose labels are known.

1. Direct classification of every room (rooms with at least one object) over all room types.
2. Typical labels: the types whose direct accuracy reaches a threshold (the paper's method),
   measured on calibration rooms, disjoint from the evaluated ones where a split is given
   (other seeds, or half the Stanford homes by name), so the set is not chosen on the rooms it
   is scored on.
3. Polling over the typical labels: L votes, a label only on agreement, a description otherwise.
4. Each prompt variant (`sg_pipeline.room_classification.CUES`: the object list alone, and with
   the room's structure cues) runs steps 1 to 3 on its own, side by side.
5. Table I (variant, method, accuracy, rooms annotated, coverage), the accuracy-coverage curve over
   k-of-L, accuracy per room type and per object category, and the unlabeled rooms with their
   votes (Table II), written by `simharness.evaluation.polling_report`.
"""

from __future__ import annotations

import os
from collections import Counter, defaultdict
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field

from sg_pipeline.llm.port import LLM
from sg_pipeline.room_classification import (CUES, MAX_CONCURRENCY, PollingConfig, RoomLabel, RoomQuery,
                                             classify_direct, classify_polling)
from sg_pipeline.room_structure import RoomStructure
from simharness.errors import UsageError, check_range
from simharness.llm.mocks.oracle import RoomTruth

#: The schema of results.json.
SCHEMA = "simharness.evaluation.polling_study/1"


@dataclass(frozen=True)
class EvalRoom:
    """A room with a known label, as the study uses it.

    Attributes
    ----------
    key : str
        ``"seed7/R3"`` (generated) or ``"Allensville/12"`` (Stanford 3DSG).
    label : str
        The ground-truth room type; a prediction is right when it equals this.
    labels : tuple of str
        Every function of the room (two for a multi-functional room).
    objects : tuple of str
        One category name per object in the room.
    structure : RoomStructure or None
        The room's structure cues from its home's ground-truth graph; None where unknown.
    """

    key: str
    label: str
    labels: tuple[str, ...]
    multifunctional: bool
    objects: tuple[str, ...]
    structure: RoomStructure | None = None

    @property
    def home(self) -> str:
        """The home the room is in: the key's part before the slash."""
        return self.key.partition("/")[0]

    def query(self) -> RoomQuery:
        return RoomQuery(self.key, self.objects, self.structure)


@dataclass(frozen=True)
class EvalConfig:
    """Settings of the study.

    Attributes
    ----------
    rounds : int
        L, votes per room in polling (the paper: 5).
    temperature : float
        Sampling temperature of every query (the paper: 0.1).
    seed : int
        Seed of the first polling round (and of direct queries).
    threshold : float
        A room type is typical when its direct accuracy is at least this, in [0, 1].
    min_rooms : int
        ... over at least this many rooms; rarer types are not typical.
    min_precision : float
        ... and at least this share of the rooms directly classified as the type must be of it, in
        [0, 1] (0: the paper's rule, accuracy alone): a type that rooms of other types fall into
        (corridor, where staircases look like corridors) would label those rooms wrongly.
    typical : tuple of str or None
        A fixed typical label set, instead of selecting it from the direct run.
    cues : tuple of str
        The prompt variants to run, side by side: ``objects`` (the paper's object list) and
        ``structure`` (with the room's structure cues; only rooms that have them).
    concurrency : int
        LLM requests in flight at once.
    max_llm_failures : float
        The quality gate: a study whose share of LLM calls that failed after retries is above
        this, in [0, 1], exits 1 (its report is still written).
    """

    rounds: int = 5
    temperature: float = 0.1
    seed: int = 0
    threshold: float = 0.8
    min_rooms: int = 1
    min_precision: float = 0.5
    typical: tuple[str, ...] | None = None
    cues: tuple[str, ...] = CUES
    concurrency: int = 8
    max_llm_failures: float = 0.1

    def __post_init__(self) -> None:
        for name in ("threshold", "min_precision"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise UsageError(f"{name} = {getattr(self, name)!r}: must be in [0, 1]")
        if not 0.0 <= self.max_llm_failures <= 1.0:
            raise UsageError(f"max_llm_failures = {self.max_llm_failures!r}: must be a share in [0, 1]")
        if self.min_rooms < 1:
            raise UsageError(f"min_rooms = {self.min_rooms!r}: must be >= 1")
        check_range("rounds", self.rounds, 1, 100, integer=True)
        check_range("temperature", self.temperature, 0.0, 2.0)
        check_range("seed", self.seed, 0, float("inf"), integer=True)
        check_range("concurrency", self.concurrency, 1, MAX_CONCURRENCY, integer=True)
        bad = [c for c in self.cues if c not in CUES]
        if bad or not self.cues:
            raise UsageError(f"cues = {','.join(self.cues)!r}: give one or more of {', '.join(CUES)}")


@dataclass
class Variant:
    """One prompt variant's run of the study.

    Attributes
    ----------
    cues : str
    direct : list of RoomLabel
        Direct classification of every evaluated room.
    polling : list of RoomLabel
        Polling of every evaluated room over `typical`.
    typical : tuple of str
    direct_by_type : dict of str to float
        Direct accuracy per true type on the calibration rooms, from which `typical` was chosen.
    calibration : list of RoomLabel
        Direct classification of the calibration rooms (empty where they are the evaluated ones).
    """

    cues: str
    direct: list[RoomLabel]
    polling: list[RoomLabel]
    typical: tuple[str, ...]
    direct_by_type: dict[str, float] = field(default_factory=dict)
    calibration: list[RoomLabel] = field(default_factory=list)


@dataclass
class EvalResult:
    """Everything the study measured, per prompt variant (`variants`, in `EvalConfig.cues` order);
    the methods without a `cues` argument read the first variant."""

    config: EvalConfig
    labels: tuple[str, ...]
    rooms: list[EvalRoom]
    variants: dict[str, Variant]
    split: dict = field(default_factory=dict)
    llm: dict = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)

    def _v(self, cues: str | None) -> Variant:
        return self.variants[cues or next(iter(self.variants))]

    @property
    def direct(self) -> list[RoomLabel]:
        return self._v(None).direct

    @property
    def polling(self) -> list[RoomLabel]:
        return self._v(None).polling

    @property
    def typical(self) -> tuple[str, ...]:
        return self._v(None).typical

    def gate(self) -> str | None:
        """Why the study fails its quality gate (too many failed LLM calls), None when it passes."""
        from sg_pipeline.llm.counting import failure_gate

        return failure_gate(int(self.llm.get("calls") or 0), self.failures()["failed_calls"],
                            self.config.max_llm_failures)

    def table(self, cues: str | None = None) -> list[dict]:
        """Table I: one row per method."""
        v, n = self._v(cues), len(self.rooms)
        rows = []
        for method, res in (("direct", v.direct), ("polling", v.polling)):
            labeled = [(r, x) for r, x in zip(self.rooms, res) if x.label is not None]
            correct = sum(x.label == r.label for r, x in labeled)
            acc = correct / n if method == "direct" else (correct / len(labeled) if labeled else 0.0)
            rows.append({"method": method if method == "direct" else f"polling (L={self.config.rounds})",
                         "accuracy": acc, "rooms_annotated": len(labeled), "rooms": n,
                         "coverage": len(labeled) / n if n else 0.0, "correct": correct})
        return rows

    def curve(self, cues: str | None = None) -> list[dict]:
        """Per k-of-L rule: accuracy and coverage of the rooms labelled under it (at least k votes),
        and the accuracy of the rooms whose label won exactly k votes."""
        v, out = self._v(cues), []
        for k in range(self.config.rounds, 0, -1):
            labels = [x.label_at(k) for x in v.polling]
            got = [(r, lab) for r, lab in zip(self.rooms, labels) if lab is not None]
            exact = [(r, lab) for (r, lab), x in zip(zip(self.rooms, labels), v.polling)
                     if lab is not None and x.votes[lab] == k]
            correct = sum(lab == r.label for r, lab in got)
            out.append({"k": k, "accuracy": correct / len(got) if got else 0.0,
                        "coverage": len(got) / len(self.rooms) if self.rooms else 0.0, "rooms_annotated": len(got),
                        "exact_accuracy": sum(lab == r.label for r, lab in exact) / len(exact) if exact else None,
                        "exact_rooms": len(exact)})
        return out

    def per_type(self, cues: str | None = None) -> list[dict]:
        groups: dict[str, list[int]] = defaultdict(list)
        for i, r in enumerate(self.rooms):
            groups[r.label].append(i)
        return [self._row(self._v(cues), t, idx) for t, idx in sorted(groups.items())]

    def per_object(self, cues: str | None = None) -> list[dict]:
        groups: dict[str, list[int]] = defaultdict(list)
        for i, r in enumerate(self.rooms):
            for c in sorted(set(r.objects)):
                groups[c].append(i)
        return [self._row(self._v(cues), c, idx) for c, idx in sorted(groups.items())]

    def _row(self, v: Variant, name: str, idx: list[int]) -> dict:
        direct = sum(v.direct[i].label == self.rooms[i].label for i in idx)
        labeled = [i for i in idx if v.polling[i].label is not None]
        good = sum(v.polling[i].label == self.rooms[i].label for i in labeled)
        return {"name": name, "rooms": len(idx), "direct_accuracy": direct / len(idx),
                "polling_accuracy": good / len(labeled) if labeled else None,
                "polling_coverage": len(labeled) / len(idx), "typical": name in v.typical}

    def unlabeled(self, cues: str | None = None) -> list[dict]:
        """Table II: rooms polling left without a label, with their votes and description."""
        out = []
        for r, x in zip(self.rooms, self._v(cues).polling):
            if x.label is None:
                out.append({"room": r.key, "truth": list(r.labels), "objects": dict(sorted(Counter(r.objects).items())),
                            "votes": x.votes, "invalid": x.invalid, "failed": x.failed, "description": x.description})
        return out

    def multifunctional(self, cues: str | None = None) -> dict:
        mf = [x for r, x in zip(self.rooms, self._v(cues).polling) if r.multifunctional]
        return {"rooms": len(mf), "unlabeled": sum(x.label is None for x in mf)}

    def failures(self) -> dict:
        """Failed calls of every variant, the calibration runs included."""
        answers = [x for v in self.variants.values() for x in v.direct + v.polling + v.calibration]
        rooms = sorted({x.key for x in answers if x.failed})
        return {"failed_calls": sum(x.failed for x in answers), "rooms_with_failures": rooms,
                "errors": sorted({e for x in answers for e in x.errors})[:20]}

    def variant_dict(self, cues: str) -> dict:
        v = self.variants[cues]
        return {"typical": list(v.typical), "direct_accuracy_by_type": v.direct_by_type, "table": self.table(cues),
                "curve": self.curve(cues), "per_type": self.per_type(cues), "unlabeled": self.unlabeled(cues),
                "multifunctional": self.multifunctional(cues)}

    def to_dict(self) -> dict:
        """results.json: the first variant at the top level (as the paper's study reads), every
        variant under ``variants``, Table I of all of them side by side under ``comparison``."""
        first = next(iter(self.variants))
        variants = {c: self.variant_dict(c) for c in self.variants}
        return {
            "schema": SCHEMA,
            "config": asdict(self.config), "labels": list(self.labels), "split": self.split, "cues": first,
            **{k: variants[first][k] for k in ("typical", "direct_accuracy_by_type", "table", "curve", "per_type")},
            "per_object": self.per_object(), "unlabeled": variants[first]["unlabeled"],
            "multifunctional": variants[first]["multifunctional"], "failures": self.failures(), "llm": self.llm,
            "notes": list(self.notes), "gate": self.gate(), "variants": variants,
            "comparison": [{"cues": c, **row} for c in self.variants for row in variants[c]["table"]],
            "rooms": [self._room_dict(i) for i in range(len(self.rooms))],
        }

    def _room_dict(self, i: int) -> dict:
        r = self.rooms[i]
        d, p = self.direct[i], self.polling[i]
        return {"room": r.key, "truth": r.label, "labels": list(r.labels), "objects": list(r.objects),
                "direct": d.label, "direct_answer": d.answers[0] if d.answers else "", "polling": p.label,
                "votes": p.votes, "invalid": p.invalid, "failed": p.failed, "description": p.description,
                "by_cues": {c: {"direct": v.direct[i].label, "polling": v.polling[i].label, "votes": v.polling[i].votes,
                                "invalid": v.polling[i].invalid} for c, v in self.variants.items()}}


def select_typical(rooms: Sequence[EvalRoom], direct: Sequence[RoomLabel], threshold: float, min_rooms: int,
                   min_precision: float = 0.0) -> tuple[tuple[str, ...], dict[str, float]]:
    """The paper's typical labels: types whose direct accuracy is at least `threshold` over at
    least `min_rooms` rooms (and whose precision is at least `min_precision`); with the accuracy
    per type."""
    hits: Counter[str] = Counter()
    counts: Counter[str] = Counter()
    named: Counter[str] = Counter()
    for r, d in zip(rooms, direct):
        counts[r.label] += 1
        hits[r.label] += d.label == r.label
        if d.label is not None:
            named[d.label] += 1
    acc = {t: hits[t] / n for t, n in sorted(counts.items())}
    typical = tuple(t for t, a in acc.items() if a >= threshold and counts[t] >= min_rooms
                    and hits[t] / max(named[t], 1) >= min_precision)
    return typical, acc


def run(llm: LLM, rooms: Sequence[EvalRoom], labels: Sequence[str], config: EvalConfig = EvalConfig(), *,
        calibration: Sequence[EvalRoom] | None = None, split: dict | None = None,
        progress: Callable[[str, int], Callable[[int], None]] | None = None) -> EvalResult:
    """Run the study on `rooms`, choosing the typical labels on `calibration` (default: `rooms`
    themselves); `split` says how the two were drawn (results.json ``split``).
    `progress(stage, total)` returns a callback advanced once per request."""
    if not rooms:
        raise UsageError("no rooms with objects to evaluate")
    if calibration is not None and not calibration:
        raise UsageError("no calibration rooms with objects to choose the typical labels on")
    if config.typical is not None:
        unknown = [t for t in config.typical if t not in labels]
        if unknown:
            raise UsageError(f"typical labels {unknown} are not room types; known: {', '.join(labels)}")
    notes: list[str] = []
    cues = [c for c in config.cues if c != "structure" or all(r.structure is not None for r in rooms)]
    if len(cues) < len(config.cues):
        notes.append("The structure prompt was not run: these rooms have no structure cues (area, doors, stairs).")
    if not cues:
        raise UsageError("no prompt variant to run: the rooms have no structure cues; use --cues objects")
    variants = {c: _variant(llm, c, rooms, calibration, labels, config, notes, progress) for c in cues}
    held_out = calibration is not None
    split = dict(split or {"rule": "calibration split given" if held_out else
                           "none: typical labels chosen on the evaluated rooms themselves"})
    split.update(calibration_rooms=len(calibration) if held_out else len(rooms), evaluation_rooms=len(rooms),
                 held_out=held_out)
    return EvalResult(config, tuple(labels), list(rooms), variants, split, notes=notes)


def _variant(llm: LLM, cues: str, rooms: Sequence[EvalRoom], calibration: Sequence[EvalRoom] | None,
             labels: Sequence[str], config: EvalConfig, notes: list[str], progress) -> Variant:
    """Steps 1 to 3 of the study with the prompt variant `cues`."""
    queries = [r.query() for r in rooms]

    def direct(qs: list[RoomQuery], stage: str) -> list[RoomLabel]:
        tick = progress(stage, len(qs)) if progress else None
        return classify_direct(llm, qs, labels, temperature=config.temperature, seed=config.seed,
                               concurrency=config.concurrency, cues=cues, progress=tick)

    evaluated = direct(queries, f"direct ({cues})")
    cal = direct([r.query() for r in calibration], f"calibration ({cues})") if calibration is not None else []
    typical, by_type = select_typical(calibration if calibration is not None else rooms, cal or evaluated,
                                      config.threshold, config.min_rooms, config.min_precision)
    if config.typical is not None:
        typical = tuple(config.typical)
    if typical:
        pc = PollingConfig(rounds=config.rounds, temperature=config.temperature, seed=config.seed,
                           concurrency=config.concurrency)
        tick = progress(f"polling ({cues})", len(rooms) * config.rounds) if progress else None
        polling = classify_polling(llm, queries, typical, pc, cues=cues, progress=tick)
    else:
        # A finding, not a usage error: under a failing or poor LLM no type may qualify, and the
        # report (with its failed calls) is what the user needs to see why.
        notes.append(f"No room type reached direct accuracy {config.threshold:g} over {config.min_rooms}+ "
                     f"calibration rooms with the {cues} prompt (accuracies: "
                     f"{', '.join(f'{t} {a:.2f}' for t, a in by_type.items())}), so polling had no typical labels "
                     f"and left every room unlabeled; lower --threshold or give --typical.")
        polling = [RoomLabel(q.key, "polling", None) for q in queries]
    return Variant(cues, evaluated, polling, typical, by_type, cal)


def truth_table(rooms: Sequence[EvalRoom]) -> dict[str, RoomTruth]:
    """What the oracle mock may know of these rooms."""
    out = {}
    for r in rooms:
        if len(r.labels) > 1:
            desc = f"A {r.labels[0].replace('_', ' ')} that also serves as a {r.labels[1].replace('_', ' ')}."
        else:
            desc = f"A {r.label.replace('_', ' ')}."
        out[r.key] = RoomTruth(r.label, desc)
    return out


def rooms_from_seeds(seeds: Sequence[int], base=None) -> list[EvalRoom]:
    """Rooms with at least one object of the apartments of `seeds` (the paper's evaluation set rule),
    with their structure cues read from each apartment's ground-truth graph."""
    from scenes import ApartmentSpec, generate

    base = base or ApartmentSpec()
    # Geometry is not looked at here, so the exact collision check is skipped.
    return rooms_from_scenes([generate(base.with_seed(seed), check=False) for seed in seeds])


def rooms_from_scenes(scenes: Sequence) -> list[EvalRoom]:
    """`rooms_from_seeds` of generated `scenes.model.Scene` objects (keys ``seed<seed>/<room id>``)."""
    from scenes.io import scene_to_dict
    from sg_pipeline.room_structure import room_structures
    from simharness.evaluation.gt_graph import gt_graph

    out = []
    for scene in scenes:
        structure = room_structures(gt_graph(scene_to_dict(scene)))
        objs: dict[str, list[str]] = defaultdict(list)
        for o in scene.objects:
            objs[o.room].append(o.category)
        for r in scene.rooms:
            if objs[r.id]:
                out.append(EvalRoom(f"seed{scene.seed}/{r.id}", r.label, r.labels, r.multifunctional, tuple(objs[r.id]),
                                    structure[r.id]))
    return out


def rooms_from_stanford(directory: str | os.PathLike, *, trust_pickle: bool = False) -> list[EvalRoom]:
    """The paper's set: labeled rooms with at least one object, from a Stanford 3DSG folder."""
    from scenes.stanford import load_dataset

    out = []
    for b in load_dataset(directory, trust_pickle=trust_pickle):
        for r in b.evaluation_rooms():
            objs = tuple(o.category for o in b.objects_in(r.id))
            out.append(EvalRoom(f"{b.name}/{r.id}", r.label, (r.label,), False, objs))
    return out


def split_by_home(rooms: Sequence[EvalRoom]) -> tuple[list[EvalRoom], list[EvalRoom], dict]:
    """(calibration, evaluation, split) of rooms by their home's name: the homes sorted by name,
    every other one (the first, third, ...) calibrates; the others are evaluated."""
    homes = sorted({r.home for r in rooms})
    cal_homes = set(homes[0::2])
    split = {"rule": "homes sorted by name, every other one (first, third, ...) calibrates",
             "calibration": sorted(cal_homes), "evaluation": sorted(set(homes) - cal_homes)}
    return [r for r in rooms if r.home in cal_homes], [r for r in rooms if r.home not in cal_homes], split
