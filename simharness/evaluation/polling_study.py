"""The room-polling study of the paper, on rooms whose labels are known.

1. Direct classification of every room (rooms with at least one object) over all room types.
2. Typical labels: the types whose direct accuracy reaches a threshold (the paper's method).
3. Polling over the typical labels: L votes, a label only on agreement, a description otherwise.
4. Table I (method, accuracy, rooms annotated, coverage), the accuracy-coverage curve over k-of-L,
   accuracy per room type and per object category, and the unlabeled rooms with their votes
   (Table II), written as Markdown, JSON and PNG plots.
"""

from __future__ import annotations

import json
import os
from collections import Counter, defaultdict
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path

from sg_pipeline.llm.port import LLM
from sg_pipeline.room_classification import (MAX_CONCURRENCY, PollingConfig, RoomLabel, RoomQuery, classify_direct,
                                             classify_polling)
from simharness.errors import UsageError, check_range
from simharness.llm.mocks.oracle import RoomTruth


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
    """

    key: str
    label: str
    labels: tuple[str, ...]
    multifunctional: bool
    objects: tuple[str, ...]

    def query(self) -> RoomQuery:
        return RoomQuery(self.key, self.objects)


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
    typical : tuple of str or None
        A fixed typical label set, instead of selecting it from the direct run.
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
    typical: tuple[str, ...] | None = None
    concurrency: int = 8
    max_llm_failures: float = 0.1

    def __post_init__(self) -> None:
        if not 0.0 <= self.threshold <= 1.0:
            raise UsageError(f"threshold = {self.threshold!r}: must be in [0, 1]")
        if not 0.0 <= self.max_llm_failures <= 1.0:
            raise UsageError(f"max_llm_failures = {self.max_llm_failures!r}: must be a share in [0, 1]")
        if self.min_rooms < 1:
            raise UsageError(f"min_rooms = {self.min_rooms!r}: must be >= 1")
        check_range("rounds", self.rounds, 1, 100, integer=True)
        check_range("temperature", self.temperature, 0.0, 2.0)
        check_range("seed", self.seed, 0, float("inf"), integer=True)
        check_range("concurrency", self.concurrency, 1, MAX_CONCURRENCY, integer=True)


@dataclass
class EvalResult:
    """Everything the study measured."""

    config: EvalConfig
    labels: tuple[str, ...]
    rooms: list[EvalRoom]
    direct: list[RoomLabel]
    polling: list[RoomLabel]
    typical: tuple[str, ...]
    direct_by_type: dict[str, float] = field(default_factory=dict)
    llm: dict = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)

    def gate(self) -> str | None:
        """Why the study fails its quality gate (too many failed LLM calls), None when it passes."""
        from sg_pipeline.llm.counting import failure_gate

        return failure_gate(int(self.llm.get("calls") or 0), self.failures()["failed_calls"],
                            self.config.max_llm_failures)

    def table(self) -> list[dict]:
        """Table I: one row per method."""
        n = len(self.rooms)
        rows = []
        for method, res in (("direct", self.direct), ("polling", self.polling)):
            labeled = [(r, x) for r, x in zip(self.rooms, res) if x.label is not None]
            correct = sum(x.label == r.label for r, x in labeled)
            acc = correct / n if method == "direct" else (correct / len(labeled) if labeled else 0.0)
            rows.append({"method": method if method == "direct" else f"polling (L={self.config.rounds})",
                         "accuracy": acc, "rooms_annotated": len(labeled), "rooms": n,
                         "coverage": len(labeled) / n if n else 0.0, "correct": correct})
        return rows

    def curve(self) -> list[dict]:
        """Accuracy on labeled rooms and coverage for every k-of-L agreement rule."""
        out = []
        for k in range(self.config.rounds, 0, -1):
            labels = [x.label_at(k) for x in self.polling]
            got = [(r, lab) for r, lab in zip(self.rooms, labels) if lab is not None]
            correct = sum(lab == r.label for r, lab in got)
            out.append({"k": k, "accuracy": correct / len(got) if got else 0.0,
                        "coverage": len(got) / len(self.rooms) if self.rooms else 0.0, "rooms_annotated": len(got)})
        return out

    def per_type(self) -> list[dict]:
        groups: dict[str, list[int]] = defaultdict(list)
        for i, r in enumerate(self.rooms):
            groups[r.label].append(i)
        return [self._row(t, idx) for t, idx in sorted(groups.items())]

    def per_object(self) -> list[dict]:
        groups: dict[str, list[int]] = defaultdict(list)
        for i, r in enumerate(self.rooms):
            for c in sorted(set(r.objects)):
                groups[c].append(i)
        return [self._row(c, idx) for c, idx in sorted(groups.items())]

    def _row(self, name: str, idx: list[int]) -> dict:
        direct = sum(self.direct[i].label == self.rooms[i].label for i in idx)
        labeled = [i for i in idx if self.polling[i].label is not None]
        good = sum(self.polling[i].label == self.rooms[i].label for i in labeled)
        return {"name": name, "rooms": len(idx), "direct_accuracy": direct / len(idx),
                "polling_accuracy": good / len(labeled) if labeled else None,
                "polling_coverage": len(labeled) / len(idx), "typical": name in self.typical}

    def unlabeled(self) -> list[dict]:
        """Table II: rooms polling left without a label, with their votes and description."""
        out = []
        for r, x in zip(self.rooms, self.polling):
            if x.label is None:
                out.append({"room": r.key, "truth": list(r.labels), "objects": dict(sorted(Counter(r.objects).items())),
                            "votes": x.votes, "invalid": x.invalid, "failed": x.failed, "description": x.description})
        return out

    def multifunctional(self) -> dict:
        mf = [x for r, x in zip(self.rooms, self.polling) if r.multifunctional]
        return {"rooms": len(mf), "unlabeled": sum(x.label is None for x in mf)}

    def failures(self) -> dict:
        calls = sum(x.failed for x in self.direct + self.polling)
        rooms = sorted({r.key for r, a, b in zip(self.rooms, self.direct, self.polling) if a.failed or b.failed})
        return {"failed_calls": calls, "rooms_with_failures": rooms,
                "errors": sorted({e for x in self.direct + self.polling for e in x.errors})[:20]}

    def to_dict(self) -> dict:
        return {
            "schema": "simharness.evaluation.polling_study/1",
            "config": asdict(self.config), "labels": list(self.labels), "typical": list(self.typical),
            "direct_accuracy_by_type": self.direct_by_type,
            "table": self.table(), "curve": self.curve(), "per_type": self.per_type(),
            "per_object": self.per_object(), "unlabeled": self.unlabeled(),
            "multifunctional": self.multifunctional(), "failures": self.failures(), "llm": self.llm,
            "notes": list(self.notes), "gate": self.gate(),
            "rooms": [{"room": r.key, "truth": r.label, "labels": list(r.labels), "objects": list(r.objects),
                       "direct": d.label, "direct_answer": d.answers[0] if d.answers else "",
                       "polling": p.label, "votes": p.votes, "invalid": p.invalid, "failed": p.failed,
                       "description": p.description}
                      for r, d, p in zip(self.rooms, self.direct, self.polling)],
        }


def select_typical(rooms: Sequence[EvalRoom], direct: Sequence[RoomLabel], threshold: float,
                   min_rooms: int) -> tuple[tuple[str, ...], dict[str, float]]:
    """The paper's typical labels: types whose direct accuracy is at least `threshold`."""
    hits: Counter[str] = Counter()
    counts: Counter[str] = Counter()
    for r, d in zip(rooms, direct):
        counts[r.label] += 1
        hits[r.label] += d.label == r.label
    acc = {t: hits[t] / n for t, n in sorted(counts.items())}
    typical = tuple(t for t, a in acc.items() if a >= threshold and counts[t] >= min_rooms)
    return typical, acc


def run(llm: LLM, rooms: Sequence[EvalRoom], labels: Sequence[str], config: EvalConfig = EvalConfig(), *,
        progress: Callable[[str, int], Callable[[int], None]] | None = None) -> EvalResult:
    """Run the study. `progress(stage, total)` returns a callback advanced once per request."""
    if not rooms:
        raise UsageError("no rooms with objects to evaluate")
    queries = [r.query() for r in rooms]
    tick = progress("direct", len(rooms)) if progress else None
    direct = classify_direct(llm, queries, labels, temperature=config.temperature, seed=config.seed,
                             concurrency=config.concurrency, progress=tick)
    typical, by_type = select_typical(rooms, direct, config.threshold, config.min_rooms)
    if config.typical is not None:
        unknown = [t for t in config.typical if t not in labels]
        if unknown:
            raise UsageError(f"typical labels {unknown} are not room types; known: {', '.join(labels)}")
        typical = tuple(config.typical)
    notes = []
    if typical:
        pc = PollingConfig(rounds=config.rounds, temperature=config.temperature, seed=config.seed,
                           concurrency=config.concurrency)
        tick = progress("polling", len(rooms) * config.rounds) if progress else None
        polling = classify_polling(llm, queries, typical, pc, progress=tick)
    else:
        # A finding, not a usage error: under a failing or poor LLM no type may qualify, and the
        # report (with its failed calls) is what the user needs to see why.
        notes.append(f"No room type reached direct accuracy {config.threshold:g} over {config.min_rooms}+ rooms "
                     f"(accuracies: {', '.join(f'{t} {a:.2f}' for t, a in by_type.items())}), so polling had no "
                     f"typical labels and left every room unlabeled; lower --threshold or give --typical.")
        polling = [RoomLabel(q.key, "polling", None) for q in queries]
    return EvalResult(config, tuple(labels), list(rooms), direct, polling, typical, by_type, notes=notes)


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
    """Rooms with at least one object of the apartments of `seeds` (the paper's evaluation set rule)."""
    from scenes import ApartmentSpec, generate

    base = base or ApartmentSpec()
    out = []
    for seed in seeds:
        # Geometry is not looked at here, so the exact collision check is skipped.
        scene = generate(base.with_seed(seed), check=False)
        objs: dict[str, list[str]] = defaultdict(list)
        for o in scene.objects:
            objs[o.room].append(o.category)
        for r in scene.rooms:
            if objs[r.id]:
                out.append(EvalRoom(f"seed{seed}/{r.id}", r.label, r.labels, r.multifunctional, tuple(objs[r.id])))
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


def write_report(result: EvalResult, out_dir: str | os.PathLike) -> dict[str, Path]:
    """report.md, results.json and the PNG plots, written atomically into `out_dir`."""
    from scenes.io import atomic_write
    from simharness.evaluation.report_plots import plot_curve, plot_per_object, plot_per_type

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {"results.json": out / "results.json", "report.md": out / "report.md",
             "accuracy_coverage.png": out / "accuracy_coverage.png", "per_type.png": out / "per_type.png",
             "per_object.png": out / "per_object.png"}
    doc = result.to_dict()
    atomic_write(paths["results.json"], (json.dumps(doc, indent=1, sort_keys=False) + "\n").encode())
    atomic_write(paths["accuracy_coverage.png"], plot_curve(doc["curve"], doc["table"]))
    atomic_write(paths["per_type.png"], plot_per_type(doc["per_type"]))
    atomic_write(paths["per_object.png"], plot_per_object(doc["per_object"]))
    atomic_write(paths["report.md"], markdown(doc).encode())
    return paths


def markdown(doc: dict) -> str:
    """The Markdown report of a results document."""
    c = doc["config"]
    lines = ["# Room polling evaluation", "",
             f"{doc['table'][0]['rooms']} rooms with objects; {len(doc['labels'])} room types; L = {c['rounds']}, "
             f"temperature {c['temperature']:g}; typical labels (direct accuracy >= {c['threshold']:g}): "
             f"{', '.join(doc['typical']) or 'none'}.", "",
             "## Table I: accuracy and coverage", "",
             "| method | accuracy | rooms annotated | coverage |", "|---|---:|---:|---:|"]
    for row in doc["table"]:
        lines.append(f"| {row['method']} | {row['accuracy']:.4f} | {row['rooms_annotated']} / {row['rooms']} | "
                     f"{row['coverage']:.1%} |")
    mf = doc["multifunctional"]
    if mf["rooms"]:
        lines += ["", f"Multi-functional rooms: {mf['rooms']}, left unlabeled by polling: {mf['unlabeled']} "
                      f"({mf['unlabeled'] / mf['rooms']:.0%})."]
    for note in doc.get("notes") or []:
        lines += ["", f"**Note**: {note}"]
    if doc.get("gate"):
        lines += ["", f"**Quality gate failed**: {doc['gate']}."]
    f = doc["failures"]
    llm = doc.get("llm") or {}
    if llm:
        lines += ["", f"LLM `{llm.get('backend', '')}`: {llm.get('calls', 0)} calls, {llm.get('cached', 0)} answered "
                      f"from the cache, {llm.get('sent', 0)} sent; {f['failed_calls']} failed after retries"
                      f"{' (rooms: ' + ', '.join(f['rooms_with_failures'][:10]) + ')' if f['rooms_with_failures'] else ''}."]
    lines += ["", "## Accuracy and coverage over k-of-L agreement", "", "![curve](accuracy_coverage.png)", "",
              "| k of L | accuracy | coverage | rooms annotated |", "|---:|---:|---:|---:|"]
    lines += [f"| {r['k']} of {c['rounds']} | {r['accuracy']:.4f} | {r['coverage']:.1%} | {r['rooms_annotated']} |"
              for r in doc["curve"]]
    lines += ["", "## Per room type", "", "![per type](per_type.png)", "",
              "| room type | rooms | direct accuracy | typical | polling coverage | polling accuracy |",
              "|---|---:|---:|:-:|---:|---:|"]
    for r in doc["per_type"]:
        pa = "-" if r["polling_accuracy"] is None else f"{r['polling_accuracy']:.3f}"
        lines.append(f"| {r['name']} | {r['rooms']} | {r['direct_accuracy']:.3f} | {'yes' if r['typical'] else ''} | "
                     f"{r['polling_coverage']:.1%} | {pa} |")
    lines += ["", "## Per object category (rooms containing it)", "", "![per object](per_object.png)", "",
              "| object | rooms | direct accuracy | polling coverage | polling accuracy |", "|---|---:|---:|---:|---:|"]
    for r in doc["per_object"]:
        pa = "-" if r["polling_accuracy"] is None else f"{r['polling_accuracy']:.3f}"
        lines.append(f"| {r['name']} | {r['rooms']} | {r['direct_accuracy']:.3f} | {r['polling_coverage']:.1%} | {pa} |")
    lines += ["", "## Table II: rooms left unlabeled", "", "| room | truth | objects | votes | description |",
              "|---|---|---|---|---|"]
    for r in doc["unlabeled"]:
        objs = ", ".join(f"{n} {k}" for k, n in r["objects"].items())
        votes = ", ".join(f"{k} {n}" for k, n in r["votes"].items())
        extra = (f", invalid {r['invalid']}" if r["invalid"] else "") + (f", failed {r['failed']}" if r["failed"] else "")
        desc = (r["description"] or "").replace("|", "/").replace("\n", " ")
        lines.append(f"| {r['room']} | {' + '.join(r['truth'])} | {objs} | {votes}{extra} | {desc} |")
    return "\n".join(lines) + "\n"
