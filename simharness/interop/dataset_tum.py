"""The TUM RGB-D benchmark layout.

::

    OUT/rgb.txt               "timestamp filename" per frame (after three '#' header lines)
    OUT/depth.txt             the same for depth
    OUT/groundtruth.txt       "timestamp tx ty tz qx qy qz qw" per frame
    OUT/rgb/T.png             colour, named by its timestamp (six decimals)
    OUT/depth/T.png           uint16 depth, 5000 units per metre (0 = invalid)
    OUT/camera.yaml           fx, fy, cx, cy, width, height, depth_scale (TUM publishes these per
                              sensor rather than in the folder)

Loaders (TUM's associate.py, and the SLAM loaders built on it) read the three lists, skip '#'
lines, match rgb and depth by timestamp and divide depth by 5000. The ground truth is the pose of
the colour camera's optical centre (OpenCV axes) in the world: our ``T_world_camera`` as it is.
Depth beyond 65535 / 5000 = 13.1 m is stored as 0.
"""

from __future__ import annotations

from pathlib import Path

from sensors.dataset import DatasetReader, tum_bytes
from sensors.png import png_bytes
from simharness.interop.dataset_common import ExportSummary, scaled_depth, text, write

#: Depth units per metre of TUM's depth PNGs.
DEPTH_SCALE = 5000.0


class TumFormat:
    name = "tum"
    description = "TUM RGB-D: rgb.txt, depth.txt, groundtruth.txt, rgb/ and depth/ (5000 per metre)"

    def export(self, dataset: DatasetReader, out: Path, *, sequence: str) -> ExportSummary:
        k = dataset.intrinsics
        rgb_lines = ["# color images", f"# file: '{sequence}'", "# timestamp filename"]
        depth_lines = ["# depth maps", f"# file: '{sequence}'", "# timestamp filename"]
        for i in range(len(dataset)):
            stamp = f"{float(dataset.timestamps[i]):.6f}"
            write(out, f"rgb/{stamp}.png", png_bytes(dataset.rgb(i)))
            write(out, f"depth/{stamp}.png", png_bytes(scaled_depth(dataset.depth(i), DEPTH_SCALE)))
            rgb_lines.append(f"{stamp} rgb/{stamp}.png")
            depth_lines.append(f"{stamp} depth/{stamp}.png")
        write(out, "rgb.txt", text(rgb_lines))
        write(out, "depth.txt", text(depth_lines))
        header = text(["# ground truth trajectory", f"# file: '{sequence}'", "# timestamp tx ty tz qx qy qz qw"])
        write(out, "groundtruth.txt", header + tum_bytes(dataset.timestamps, dataset.poses))
        write(out, "camera.yaml", text([f"width: {k.width}", f"height: {k.height}", f"fx: {k.fx!r}",
                                        f"fy: {k.fy!r}", f"cx: {k.cx!r}", f"cy: {k.cy!r}",
                                        f"depth_scale: {DEPTH_SCALE}"]))
        return ExportSummary(self.name, out, len(dataset), ("rgb.txt", "depth.txt", "groundtruth.txt", "camera.yaml"))
