"""The subcommands that hand our files to other tools: `export`, `export-dataset` and `export-gt`."""

from __future__ import annotations

import argparse

from simharness.cli.common import out_parent
from simharness.cli.options import choice, path


def add_parsers(sub) -> None:
    from simharness.interop.datasets import DATASET_FORMATS
    from simharness.interop.ground_truth import GT_FORMATS

    ex = sub.add_parser("export", help="export a graph.json to the Spark-DSG JSON format (Hydra's tools)",
                        description="Export graph.json to Spark-DSG JSON (needs the spark-dsg package). Floors, "
                                    "which Spark-DSG has no layer for, go into room and building metadata.")
    ex.add_argument("graph", metavar="GRAPH", help="graph.json")
    ex.add_argument("--spark", type=path, required=True, metavar="FILE.json", help="the Spark-DSG file to write")
    ex.set_defaults(func=cmd_export)

    ed = sub.add_parser("export-dataset", help="a dataset folder in the layout another pipeline reads",
                        parents=[out_parent("a new (or empty) folder")],
                        description="Copy a dataset folder (simharness render) into the layout of another "
                                    "pipeline's loader, with its axis conventions and camera config: "
                                    + "; ".join(f"{f.name}: {f.description}" for f in DATASET_FORMATS.values()))
    ed.add_argument("dataset", metavar="DATASET", help="a dataset folder written by simharness render")
    ed.add_argument("--format", required=True, type=choice(DATASET_FORMATS),
                    metavar="{" + ",".join(DATASET_FORMATS) + "}", help="the layout to write")
    ed.set_defaults(func=cmd_export_dataset)

    eg = sub.add_parser("export-gt", help="ground truth in the format of another tool's evaluator",
                        parents=[out_parent("the file to write (rooms.yaml, scene_info.json)", metavar="FILE")],
                        description="Write a scene's ground truth for another evaluator: "
                                    + "; ".join(f"{f.name}: {f.description}" for f in GT_FORMATS.values()))
    eg.add_argument("scene", metavar="SCENE_OR_DATASET", help="scene.json, its folder, or a dataset folder")
    eg.add_argument("--format", required=True, type=choice(GT_FORMATS), metavar="{" + ",".join(GT_FORMATS) + "}",
                    help="the evaluator's format")
    eg.set_defaults(func=cmd_export_gt)


def cmd_export(args: argparse.Namespace) -> int:
    from sg_pipeline.graph import SceneGraph
    from sg_pipeline.spark_export import export_spark
    from simharness.outdir import writable_file

    writable_file(args.spark, "--spark")
    summary = export_spark(SceneGraph.read(args.graph), args.spark)
    print(f"wrote {summary.path}: {summary.places} places, {summary.objects} objects, {summary.rooms} rooms, "
          f"{summary.buildings} building, {summary.edges} edges (floors in metadata: {summary.floors})")
    return 0


def cmd_export_dataset(args: argparse.Namespace) -> int:
    from simharness.interop.datasets import export_dataset

    summary = export_dataset(args.dataset, args.format, args.out)
    print(f"wrote {summary.frames} frames in the {summary.format} layout to {summary.out} "
          f"({', '.join(summary.files)})")
    return 0


def cmd_export_gt(args: argparse.Namespace) -> int:
    from scenes import read_scene
    from simharness.interop.ground_truth import export_gt
    from simharness.outdir import writable_file

    writable_file(args.out)
    scene = read_scene(args.scene)  # a dataset folder holds its scene's copy, read like a scene folder
    paths = export_gt(scene, args.format, args.out)
    print(f"wrote {', '.join(str(p) for p in paths)}: {len(scene.rooms)} rooms, {len(scene.objects)} objects "
          f"on {len(scene.floors)} floors ({args.format})")
    return 0
