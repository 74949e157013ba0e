"""The folder layout of Hydra's ROS-free Python pipeline (``hydra_python``).

::

    OUT/camera_info.yaml             width, height, fx, fy, cx, cy
    OUT/poses.csv                    header "timestamp_ns,tx,ty,tz,qw,qx,qy,qz", one row per frame
    OUT/color/rgb_0000000.png        colour
    OUT/depth/depth_0000000.tiff     float32 depth in metres (0 = invalid)
    OUT/labels/labels_0000000.png    uint8 semantic label (our category id, 0 = none)
    OUT/labelspace.yaml              label -> category name of labels/ (Hydra's label_names list)

This is what ``hydra_python``'s `DatasetLogger` writes and its `FileDataLoader` reads: the poses
through `Trajectory.from_csv` (skips the header, an integer nanosecond timestamp, then x, y, z and
the quaternion w, x, y, z of world_T_body), the images with ``imageio.v3.imread``. The loader's
camera has identity extrinsics, so body = camera, and Hydra projects with OpenCV axes: our
``T_world_camera`` as it is. The loader (`FileDataLoader`, and ``hydra run scene DIR``'s
`FileDataInterface`) opens ``rgb_0000000.png``, ``depth_0000000.tiff`` and ``labels_0000000.png`` in
the folder itself while the logger writes them into color/, depth/ and labels/: each image is
written into its subfolder and hard-linked beside camera_info.yaml, so both read it (no copy).
"""

from __future__ import annotations

import io
import json
import os
from pathlib import Path

import numpy as np
from PIL import Image

from sensors.dataset import DatasetReader
from sensors.tum import matrix_to_quaternion
from sensors.png import png_bytes
from simharness.errors import UsageError
from simharness.interop.dataset_common import ExportSummary, text, write


def tiff_bytes(depth: np.ndarray) -> bytes:
    """Uncompressed float32 TIFF bytes of an (H, W) depth image in metres."""
    buf = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(depth, dtype=np.float32), mode="F").save(buf, format="TIFF")
    return buf.getvalue()


def _category_names(dataset: DatasetReader) -> dict[int, str]:
    """Category id -> name of the dataset's categories.json ({} for data without one)."""
    path = dataset.root / "categories.json"
    if not path.exists():
        return {}
    try:
        return {int(c["id"]): str(c["name"]) for c in json.loads(path.read_text())["categories"]}
    except (ValueError, KeyError, TypeError) as e:
        raise UsageError(f"{path}: not a categories.json with a 'categories' list of {{id, name}} ({e})") from None


class HydraFormat:
    name = "hydra"
    description = "Hydra's Python pipeline: camera_info.yaml, poses.csv, color/, depth/ (TIFF, m), labels/"

    def export(self, dataset: DatasetReader, out: Path, *, sequence: str) -> ExportSummary:
        k = dataset.intrinsics
        rows = ["timestamp_ns,tx,ty,tz,qw,qx,qy,qz"]
        for i in range(len(dataset)):
            _write_linked(out, "color", f"rgb_{i:07d}.png", png_bytes(dataset.rgb(i)))
            _write_linked(out, "depth", f"depth_{i:07d}.tiff", tiff_bytes(dataset.depth(i)))
            labels = dataset.label(i, "semantic")
            if labels is None:
                labels = np.zeros((k.height, k.width), np.uint16)
            if labels.max() > 255:
                raise UsageError(f"frame {i}: semantic label {int(labels.max())} does not fit Hydra's 8-bit "
                                 "label images (labels 0-255)")
            _write_linked(out, "labels", f"labels_{i:07d}.png", _gray8(labels.astype(np.uint8)))
            T = dataset.poses[i]
            qx, qy, qz, qw = matrix_to_quaternion(T[:3, :3])
            x, y, z = T[:3, 3]
            stamp = int(round(float(dataset.timestamps[i]) * 1e9))
            rows.append(f"{stamp},{x:.9f},{y:.9f},{z:.9f},{qw:.9f},{qx:.9f},{qy:.9f},{qz:.9f}")
        write(out, "poses.csv", text(rows))
        write(out, "camera_info.yaml", text([
            f"width: {k.width}", f"height: {k.height}", f"fx: {k.fx!r}", f"fy: {k.fy!r}", f"cx: {k.cx!r}",
            f"cy: {k.cy!r}", f"min_range: {k.depth_min!r}", f"max_range: {k.depth_max!r}"]))
        names = _category_names(dataset)
        lines = [f"total_semantic_labels: {max(names, default=0) + 1}", "label_names:"]
        lines += [f"  - {{label: {i}, name: {name!r}}}" for i, name in sorted(names.items())]
        write(out, "labelspace.yaml", text(lines if names else lines[:1] + ["label_names: []"]))
        return ExportSummary(self.name, out, len(dataset), ("camera_info.yaml", "poses.csv", "labelspace.yaml"))


def _write_linked(out: Path, folder: str, name: str, data: bytes) -> None:
    write(out, f"{folder}/{name}", data)
    os.link(out / folder / name, out / name)


def _gray8(image: np.ndarray) -> bytes:
    return png_bytes(np.asarray(image, dtype=np.uint8))  # an (H, W) uint8 image: 8-bit grayscale
