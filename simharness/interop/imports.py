"""Graphs made elsewhere, scored like ours: one `PredictionFormat` per file kind, by name, and a sniffer.

``graph`` is our graph.json (scored as it is); ``spark`` a Spark-DSG file (`import_spark`);
``objects`` the plain objects JSON (`import_objects`). An import becomes a graph.json in a
temporary folder (with the point clouds it brings), which `simharness.evaluation.scoring.score` scores like
any other; metrics.json then says what was imported (``prediction``) and which layers were not
scored (``not_scored``).
"""

from __future__ import annotations

import json
import os
import tempfile
from dataclasses import asdict
from pathlib import Path
from typing import Protocol, runtime_checkable

from scenes.model import Scene
from sensors.files import read_bounded
from sg_pipeline.graph import SCHEMA, SceneGraph
from simharness.errors import UsageError, unknown_name_error
from simharness.evaluation.scoring import ScoreConfig, match_objects, score, seen_objects


@runtime_checkable
class PredictionFormat(Protocol):
    """A kind of prediction file that becomes our graph records."""

    name: str
    description: str

    def graph_json(self, path: Path, workdir: Path, label_map: dict[str, str]) -> tuple[Path, dict]:
        """(a graph.json to score, what the import kept and left out) of the file at `path`; what
        the import writes goes into the empty folder `workdir`."""
        ...


def _written(graph: SceneGraph, workdir: Path) -> Path:
    graph.write(workdir / "graph.json")
    return workdir / "graph.json"


class GraphJson:
    name = "graph"
    description = "our graph.json (sg_pipeline.graph/1)"

    def graph_json(self, path: Path, workdir: Path, label_map: dict[str, str]) -> tuple[Path, dict]:
        return path, {}  # scored in place, beside the mesh and point clouds it names


class SparkJson:
    name = "spark"
    description = "Spark-DSG JSON as Hydra writes it (layers mapped, labels through the labelspace and label map)"

    def graph_json(self, path: Path, workdir: Path, label_map: dict[str, str]) -> tuple[Path, dict]:
        from simharness.interop.import_spark import read_spark

        graph, report = read_spark(path, label_map)
        return _written(graph, workdir), asdict(report)


class ObjectsJson:
    name = "objects"
    description = "a plain JSON of objects: class, box, aabb or points, optional room (simharness.objects/1)"

    def graph_json(self, path: Path, workdir: Path, label_map: dict[str, str]) -> tuple[Path, dict]:
        from simharness.interop.import_objects import read_objects

        graph = read_objects(path, workdir, label_map)
        return _written(graph, workdir), {"layers": {"objects": graph.g.number_of_nodes()}}


#: Prediction format name -> its reader.
PRED_FORMATS: dict[str, PredictionFormat] = {f.name: f for f in (GraphJson(), SparkJson(), ObjectsJson())}


def sniff(path: str | os.PathLike) -> str:
    """The format of a prediction file from its content: our schema, Spark-DSG's header, or an objects list."""
    path = Path(path)
    try:
        data = read_bounded(path)
    except FileNotFoundError:
        raise UsageError(f"--pred {path}: no such file") from None
    except IsADirectoryError:
        inside = " (it holds graph.json: give that)" if (path / "graph.json").is_file() else ""
        raise UsageError(f"--pred {path}: is a folder; give the prediction file{inside}") from None
    except OSError as e:
        raise UsageError(f"--pred {path}: {e.strerror or e}") from None
    try:
        doc = json.loads(data)
    except ValueError as e:
        if SCHEMA.encode() in data or path.name == "graph.json":
            return "graph"  # our graph.json cut short or damaged: its reader says what is wrong
        if data.lstrip()[:1] in (b"{", b"["):
            raise UsageError(f"--pred {path}: is not valid JSON ({e}): a JSON prediction cut short or damaged") \
                from None
        return "spark"  # not JSON: Spark-DSG's binary form is the only one of ours that is not
    if isinstance(doc, dict):
        if isinstance(doc.get("graph"), dict) and doc["graph"].get("schema") == SCHEMA:
            return "graph"
        if "SPARK_DSG_header" in doc or {"nodes", "edges", "layer_names"} <= doc.keys():
            return "spark"
        if isinstance(doc.get("objects"), list):
            return "objects"
    if not isinstance(doc, dict) or path.name == "graph.json":
        return "graph"  # the graph validator says exactly what is wrong with it
    raise UsageError(f"--pred {path}: cannot tell its format (not a graph.json, a Spark-DSG file or an objects "
                     f"file); give --pred-format ({', '.join(PRED_FORMATS)})")


def read_label_map(path: str | os.PathLike | None) -> dict[str, str]:
    """A label map file: a JSON object {their label: our category}."""
    if path is None:
        return {}
    try:
        doc = json.loads(read_bounded(path))
    except (OSError, ValueError) as e:
        raise UsageError(f"--label-map {path}: not a readable JSON file ({e})") from None
    if not isinstance(doc, dict) or not all(isinstance(k, str) and isinstance(v, str) for k, v in doc.items()):
        raise UsageError(f"--label-map {path}: must be a JSON object of strings, {{\"their label\": \"our category\"}}")
    return doc


def score_prediction(scene: Scene, pred: str | os.PathLike, fmt: str | None = None,
                     dataset: str | os.PathLike | None = None, config: ScoreConfig = ScoreConfig(),
                     label_map: dict[str, str] | None = None) -> dict:
    """metrics.json of a prediction file of format `fmt` (sniffed when None) against `scene`."""
    fmt = fmt or sniff(pred)
    if fmt not in PRED_FORMATS:
        raise unknown_name_error("prediction format", fmt, PRED_FORMATS)
    with tempfile.TemporaryDirectory(prefix="simharness-import-") as tmp:
        graph_path, report = PRED_FORMATS[fmt].graph_json(Path(pred), Path(tmp), label_map or {})
        metrics = score(scene, graph_path, dataset, config)
        if fmt == "objects":
            from sensors.dataset import DatasetReader
            from simharness.interop.import_objects import room_label_accuracy

            seen = seen_objects(DatasetReader(dataset), config) if dataset is not None else None
            match = match_objects(scene, SceneGraph.read(graph_path), seen, config)
            metrics["objects"]["room_label_accuracy"] = room_label_accuracy(scene, match)
    metrics["prediction"] = {"format": fmt, **report}
    return metrics
