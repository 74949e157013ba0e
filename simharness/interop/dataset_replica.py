"""The Replica layout (the iMAP / NICE-SLAM sequences) that ConceptGraphs and HOV-SG read.

::

    OUT/cam_params.json               {"camera": {w, h, fx, fy, cx, cy, scale}} (HOV-SG reads it in
                                      the parent of the sequence folder; a copy lies inside it too)
    OUT/dataconfig_replica.yaml       ConceptGraphs' dataset config (dataset_name, camera_params)
    OUT/SEQ/traj.txt                  one camera-to-world 4x4 per line, row-major, 16 numbers
    OUT/SEQ/results/frame000000.jpg   colour
    OUT/SEQ/results/depth000000.png   uint16 depth, 6553.5 units per metre (0 = invalid)

ConceptGraphs (`ReplicaDataset`) globs ``results/frame*.jpg`` and ``results/depth*.png``,
natsorts them, divides depth by the config's ``png_depth_scale`` and reshapes each traj.txt line
to a 4x4 that it uses as camera-to-world unchanged; HOV-SG walks ``results/`` for names starting
with "frame" and "depth", sorts them, divides depth by cam_params' ``scale`` and back-projects
with OpenCV axes before applying the pose. Both therefore take our ``T_world_camera`` (OpenCV
axes, z-up world) as it is; no axis change. Depth beyond 65535 / 6553.5 = 10.0 m is stored as 0.
"""

from __future__ import annotations

import json
from pathlib import Path

from sensors.dataset import DatasetReader
from sensors.png import png_bytes
from simharness.interop.dataset_common import ExportSummary, conceptgraphs_config, jpeg_bytes, scaled_depth, text, write

#: Depth units per metre of Replica's depth PNGs.
DEPTH_SCALE = 6553.5


def _row_major(T) -> str:
    return " ".join(f"{v:.9f}" for v in T.reshape(16))


class ReplicaFormat:
    name = "replica"
    description = "Replica (ConceptGraphs, HOV-SG): results/frame*.jpg, results/depth*.png, traj.txt"

    def export(self, dataset: DatasetReader, out: Path, *, sequence: str) -> ExportSummary:
        k = dataset.intrinsics
        seq = out / sequence
        for i in range(len(dataset)):
            write(seq, f"results/frame{i:06d}.jpg", jpeg_bytes(dataset.rgb(i)))
            write(seq, f"results/depth{i:06d}.png", png_bytes(scaled_depth(dataset.depth(i), DEPTH_SCALE)))
        write(seq, "traj.txt", text([_row_major(T) for T in dataset.poses]))
        cam = {"camera": {"w": k.width, "h": k.height, "fx": k.fx, "fy": k.fy, "cx": k.cx, "cy": k.cy,
                          "scale": DEPTH_SCALE}}
        cam_bytes = (json.dumps(cam, indent=1) + "\n").encode()
        write(out, "cam_params.json", cam_bytes)
        write(seq, "cam_params.json", cam_bytes)
        write(out, "dataconfig_replica.yaml", conceptgraphs_config("replica", k, DEPTH_SCALE, [
            "# ConceptGraphs dataset config of this export (--dataset_config); --dataset_root is this folder,",
            f"# --scene_id {sequence}"]))
        return ExportSummary(self.name, seq, len(dataset),
                             ("cam_params.json", f"{sequence}/cam_params.json", "dataconfig_replica.yaml",
                              f"{sequence}/traj.txt"))
