"""The files of the room-polling study (`simharness.evaluation.polling_study`): results.json,
report.md and its plots, every prompt variant side by side."""

from __future__ import annotations

import json
import os
from pathlib import Path

from scenes.io import atomic_write
from simharness.evaluation.report_plots import plot_curve, plot_per_object, plot_per_type

#: How the report names each prompt variant.
CUES_NAMES = {"objects": "objects", "structure": "objects + structure"}


def write_report(result, out_dir: str | os.PathLike) -> dict[str, Path]:
    """report.md, results.json and the PNG plots of an `EvalResult`, written atomically into
    `out_dir`: ``per_type.png`` of the first variant, ``per_type-<cues>.png`` of each other."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    doc = result.to_dict()
    paths = {"results.json": out / "results.json", "report.md": out / "report.md",
             "accuracy_coverage.png": out / "accuracy_coverage.png", "per_object.png": out / "per_object.png"}
    atomic_write(paths["results.json"], (json.dumps(doc, indent=1, sort_keys=False) + "\n").encode())
    atomic_write(paths["accuracy_coverage.png"],
                 plot_curve([(CUES_NAMES[c], v["curve"], v["table"][0]) for c, v in doc["variants"].items()]))
    for i, (cues, v) in enumerate(doc["variants"].items()):
        name = "per_type.png" if i == 0 else f"per_type-{cues}.png"
        paths[name] = out / name
        atomic_write(paths[name], plot_per_type(v["per_type"], CUES_NAMES[cues]))
    atomic_write(paths["per_object.png"], plot_per_object(doc["per_object"]))
    atomic_write(paths["report.md"], markdown(doc).encode())
    return paths


def _split_line(split: dict) -> str:
    if not split.get("held_out"):
        return (f"Typical labels chosen on the evaluated rooms themselves ({split.get('evaluation_rooms', 0)} rooms): "
                f"give a calibration split (`--calibration-seeds`, `--split-homes`) for a held-out figure.")
    homes = split.get("calibration")
    shown = f" ({', '.join(map(str, homes[:12]))}{', ...' if len(homes) > 12 else ''})" if homes else ""
    return (f"Typical labels chosen on {split['calibration_rooms']} calibration rooms{shown}, evaluated on "
            f"{split['evaluation_rooms']} other rooms; split: {split.get('rule', '')}.")


def markdown(doc: dict) -> str:
    """The Markdown report of a results document."""
    c = doc["config"]
    variants = doc["variants"]
    lines = ["# Room polling evaluation", "",
             f"{doc['table'][0]['rooms']} rooms with objects; {len(doc['labels'])} room types; L = {c['rounds']}, "
             f"temperature {c['temperature']:g}; prompt variants: {', '.join(CUES_NAMES[v] for v in variants)}.", "",
             _split_line(doc.get("split") or {}), ""]
    for cues, v in variants.items():
        lines.append(f"Typical labels, {CUES_NAMES[cues]} (direct accuracy >= {c['threshold']:g}): "
                     f"{', '.join(v['typical']) or 'none'}.")
    lines += ["", "## Table I: accuracy and coverage", "",
              "| prompt | method | accuracy | rooms annotated | coverage |", "|---|---|---:|---:|---:|"]
    for row in doc["comparison"]:
        lines.append(f"| {CUES_NAMES[row['cues']]} | {row['method']} | {row['accuracy']:.4f} | "
                     f"{row['rooms_annotated']} / {row['rooms']} | {row['coverage']:.1%} |")
    for cues, v in variants.items():
        mf = v["multifunctional"]
        if mf["rooms"]:
            lines += ["", f"Multi-functional rooms ({CUES_NAMES[cues]}): {mf['rooms']}, left unlabeled by polling: "
                          f"{mf['unlabeled']} ({mf['unlabeled'] / mf['rooms']:.0%})."]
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
    return "\n".join(lines + _curves(doc) + _per_type(doc) + _per_object(doc) + _unlabeled(doc)) + "\n"


def _curves(doc: dict) -> list[str]:
    rounds = doc["config"]["rounds"]
    lines = ["", "## Accuracy and coverage over k-of-L agreement", "", "![curve](accuracy_coverage.png)", "",
             "Accuracy and coverage of the rooms labelled with at least k of L votes, and the accuracy of the "
             "rooms whose label won exactly k.", "",
             "| prompt | k of L | accuracy | coverage | rooms annotated | accuracy at exactly k | rooms |",
             "|---|---:|---:|---:|---:|---:|---:|"]
    for cues, v in doc["variants"].items():
        for r in v["curve"]:
            exact = "-" if r["exact_accuracy"] is None else f"{r['exact_accuracy']:.4f}"
            lines.append(f"| {CUES_NAMES[cues]} | {r['k']} of {rounds} | {r['accuracy']:.4f} | {r['coverage']:.1%} | "
                         f"{r['rooms_annotated']} | {exact} | {r['exact_rooms']} |")
    return lines


def _per_type(doc: dict) -> list[str]:
    variants = doc["variants"]
    lines = ["", "## Per room type", ""]
    lines += [f"![per type, {CUES_NAMES[c]}]({'per_type.png' if i == 0 else f'per_type-{c}.png'})"
              for i, c in enumerate(variants)]
    head = "".join(f" direct ({CUES_NAMES[c]}) | typical | polling coverage | polling accuracy |" for c in variants)
    lines += ["", "| room type | rooms |" + head, "|---|---:|" + "---:|:-:|---:|---:|" * len(variants)]
    rows = {c: {r["name"]: r for r in v["per_type"]} for c, v in variants.items()}
    for name in sorted(next(iter(rows.values()))):
        cells = []
        for c in variants:
            r = rows[c][name]
            pa = "-" if r["polling_accuracy"] is None else f"{r['polling_accuracy']:.3f}"
            cells.append(f" {r['direct_accuracy']:.3f} | {'yes' if r['typical'] else ''} | "
                         f"{r['polling_coverage']:.1%} | {pa} |")
        lines.append(f"| {name} | {rows[next(iter(rows))][name]['rooms']} |" + "".join(cells))
    return lines


def _per_object(doc: dict) -> list[str]:
    lines = ["", f"## Per object category (rooms containing it; {CUES_NAMES[doc['cues']]})", "",
             "![per object](per_object.png)", "",
             "| object | rooms | direct accuracy | polling coverage | polling accuracy |", "|---|---:|---:|---:|---:|"]
    for r in doc["per_object"]:
        pa = "-" if r["polling_accuracy"] is None else f"{r['polling_accuracy']:.3f}"
        lines.append(f"| {r['name']} | {r['rooms']} | {r['direct_accuracy']:.3f} | {r['polling_coverage']:.1%} | {pa} |")
    return lines


def _unlabeled(doc: dict) -> list[str]:
    lines = ["", "## Table II: rooms left unlabeled"]
    for cues, v in doc["variants"].items():
        lines += ["", f"### {CUES_NAMES[cues]}", "", "| room | truth | objects | votes | description |",
                  "|---|---|---|---|---|"]
        for r in v["unlabeled"]:
            objs = ", ".join(f"{n} {k}" for k, n in r["objects"].items())
            votes = ", ".join(f"{k} {n}" for k, n in r["votes"].items())
            extra = (f", invalid {r['invalid']}" if r["invalid"] else "") + (f", failed {r['failed']}" if r["failed"] else "")
            desc = (r["description"] or "").replace("|", "/").replace("\n", " ")
            lines.append(f"| {r['room']} | {' + '.join(r['truth'])} | {objs} | {votes}{extra} | {desc} |")
    return lines
