"""The ScanNet layout (as ScanNet's SensReader exports a .sens file) that ConceptGraphs and HOV-SG read.

::

    OUT/color/0.jpg                       colour
    OUT/depth/0.png                       uint16 depth in millimetres (0 = invalid)
    OUT/pose/0.txt                        camera-to-world 4x4, four rows of four numbers
    OUT/intrinsic/intrinsic_color.txt     4x4 (K in the top-left 3x3)
    OUT/intrinsic/intrinsic_depth.txt     4x4 (colour and depth share one camera here)
    OUT/intrinsic/extrinsic_color.txt     identity 4x4 (colour camera in the depth camera's frame)
    OUT/intrinsic/extrinsic_depth.txt     identity 4x4
    OUT/dataconfig_scannet.yaml           ConceptGraphs' dataset config (png_depth_scale 1000)

File names are frame numbers without padding, as SensReader writes them. ConceptGraphs natsorts
``color/*.jpg``, ``depth/*.png`` and ``pose/*.txt`` and loads each pose with ``np.loadtxt``;
HOV-SG lists each folder, sorts the names as strings (so ``10`` before ``2``, the same order in
all three folders) and zips them, so pairs stay matched. ScanNet poses are camera-to-world with
OpenCV camera axes in a z-up world: ours as they are.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from sensors.dataset import DatasetReader
from sensors.png import png_bytes
from simharness.interop.dataset_common import (ExportSummary, conceptgraphs_config, jpeg_bytes, matrix_rows,
                                               scaled_depth, text, write)

#: Depth units per metre of ScanNet's depth PNGs (millimetres).
DEPTH_SCALE = 1000.0


class ScanNetFormat:
    name = "scannet"
    description = "ScanNet (SensReader export): color/, depth/ (mm), pose/*.txt, intrinsic/"

    def export(self, dataset: DatasetReader, out: Path, *, sequence: str) -> ExportSummary:
        k = dataset.intrinsics
        for i in range(len(dataset)):
            write(out, f"color/{i}.jpg", jpeg_bytes(dataset.rgb(i)))
            write(out, f"depth/{i}.png", png_bytes(scaled_depth(dataset.depth(i), DEPTH_SCALE)))
            write(out, f"pose/{i}.txt", text(matrix_rows(dataset.poses[i])))
        K4 = np.eye(4)
        K4[:3, :3] = k.K
        files = []
        for name, matrix in (("intrinsic_color", K4), ("intrinsic_depth", K4), ("extrinsic_color", np.eye(4)),
                             ("extrinsic_depth", np.eye(4))):
            write(out, f"intrinsic/{name}.txt", text(matrix_rows(matrix)))
            files.append(f"intrinsic/{name}.txt")
        write(out, "dataconfig_scannet.yaml", conceptgraphs_config("scannet", k, DEPTH_SCALE, [
            "# ConceptGraphs dataset config of this export (--dataset_config); --dataset_root is the folder",
            f"# above this one, --scene_id {out.name}"]))
        return ExportSummary(self.name, out, len(dataset), (*files, "dataconfig_scannet.yaml"))
