"""Dataset exports for other pipelines: one `DatasetFormat` per layout, in one registry by name.

Our poses are ``T_world_camera`` with OpenCV camera axes (x right, y down, z forward) in a z-up
world; each format module says what its loader expects and converts to it.
"""

from __future__ import annotations

import os
from pathlib import Path

from sensors.dataset import DatasetReader
from simharness.errors import UsageError, unknown_name_error
from simharness.outdir import clear, entries, locked
from simharness.interop.dataset_common import DatasetFormat, ExportSummary
from simharness.interop.dataset_hydra import HydraFormat
from simharness.interop.dataset_replica import ReplicaFormat
from simharness.interop.dataset_scannet import ScanNetFormat
from simharness.interop.dataset_tum import TumFormat

#: Layout name -> its exporter.
DATASET_FORMATS: dict[str, DatasetFormat] = {f.name: f for f in (ReplicaFormat(), ScanNetFormat(), HydraFormat(),
                                                                  TumFormat())}


def dataset_format(name: str) -> DatasetFormat:
    """The registered layout `name`; `UsageError` with the nearest name otherwise."""
    if name not in DATASET_FORMATS:
        raise unknown_name_error("dataset format", name, DATASET_FORMATS)
    return DATASET_FORMATS[name]


def export_dataset(dataset: str | os.PathLike, name: str, out: str | os.PathLike) -> ExportSummary:
    """Export the dataset folder `dataset` in layout `name` into `out`, which must be empty or absent;
    under `out`'s lock, and emptied again where the export fails (a damaged frame half-way)."""
    fmt = dataset_format(name)
    reader = DatasetReader(dataset)
    out = Path(out)
    if out.exists() and (not out.is_dir() or entries(out)):
        raise UsageError(f"--out {out}: exists and is not an empty folder; give a new folder (exports are "
                         "never merged into other files)")
    sequence = Path(dataset).resolve().name or "scene"
    with locked(out) as folder:
        try:
            return fmt.export(reader, folder, sequence=sequence)
        except BaseException:
            clear(folder)  # a frame that cannot be read half-way: nothing is left to block the rerun
            raise
