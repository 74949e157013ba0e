"""Poses as TUM trajectory text ("timestamp tx ty tz qx qy qz qw" per line, `T_world_camera`) and
the quaternions it holds: written with fixed precision for stable bytes, read with the line at
fault named."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from sensors.errors import DatasetError
from sensors.files import read_bounded

#: Tolerance on the norm of a TUM quaternion and on the orthonormality of a written rotation.
QUATERNION_TOL = 1e-3
ROTATION_TOL = 1e-6


def matrix_to_quaternion(R: np.ndarray) -> np.ndarray:
    """(4,) float64 unit quaternion (qx, qy, qz, qw), qw >= 0, of a (3, 3) rotation matrix."""
    R = np.asarray(R, dtype=np.float64)
    trace = R[0, 0] + R[1, 1] + R[2, 2]
    # Shepperd's method: divide by the largest of the four candidates for numerical stability.
    if trace > max(R[0, 0], R[1, 1], R[2, 2]):
        s = 2.0 * math.sqrt(1.0 + trace)
        q = [(R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s, s / 4]
    elif R[0, 0] >= R[1, 1] and R[0, 0] >= R[2, 2]:
        s = 2.0 * math.sqrt(max(1.0 + R[0, 0] - R[1, 1] - R[2, 2], 0.0))
        q = [s / 4, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s, (R[2, 1] - R[1, 2]) / s]
    elif R[1, 1] >= R[2, 2]:
        s = 2.0 * math.sqrt(max(1.0 + R[1, 1] - R[0, 0] - R[2, 2], 0.0))
        q = [(R[0, 1] + R[1, 0]) / s, s / 4, (R[1, 2] + R[2, 1]) / s, (R[0, 2] - R[2, 0]) / s]
    else:
        s = 2.0 * math.sqrt(max(1.0 + R[2, 2] - R[0, 0] - R[1, 1], 0.0))
        q = [(R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, s / 4, (R[1, 0] - R[0, 1]) / s]
    q = np.array(q)
    q /= np.linalg.norm(q)
    return -q if q[3] < 0 else q


def quaternion_to_matrix(q: Sequence[float]) -> np.ndarray:
    """(3, 3) float64 rotation of a quaternion (qx, qy, qz, qw), normalised first (must not be zero)."""
    x, y, z, w = np.asarray(q, dtype=np.float64) / np.linalg.norm(q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def check_poses(what: str, poses: np.ndarray) -> np.ndarray:
    """(N, 4, 4) float64 `poses` (`T_world_camera`), checked finite, rigid and homogeneous;
    `DatasetError` names the pose at fault, calling them `what`."""
    poses = np.asarray(poses, dtype=np.float64)
    if poses.ndim != 3 or poses.shape[1:] != (4, 4):
        raise DatasetError(f"{what} are {poses.shape}; expected (N, 4, 4) T_world_camera")
    for i, T in enumerate(poses):
        R = T[:3, :3]
        if not np.isfinite(T).all():
            raise DatasetError(f"{what}[{i}] is not finite")
        if np.abs(R.T @ R - np.eye(3)).max() > ROTATION_TOL or np.linalg.det(R) < 0:
            raise DatasetError(f"{what}[{i}]: rotation is not orthonormal with det +1 (tolerance {ROTATION_TOL})")
        if not np.array_equal(T[3], [0.0, 0.0, 0.0, 1.0]):
            raise DatasetError(f"{what}[{i}]: bottom row is {T[3].tolist()}; expected [0, 0, 0, 1]")
    return poses


def tum_bytes(timestamps: np.ndarray, poses: np.ndarray) -> bytes:
    """TUM trajectory text, "timestamp tx ty tz qx qy qz qw" per line, fixed precision for stable bytes."""
    lines = []
    for t, T in zip(timestamps, poses):
        x, y, z = T[:3, 3]
        qx, qy, qz, qw = matrix_to_quaternion(T[:3, :3])
        lines.append(f"{t:.6f} {x:.6f} {y:.6f} {z:.6f} {qx:.9f} {qy:.9f} {qz:.9f} {qw:.9f}\n")
    return "".join(lines).encode()


def read_tum(path: Path, name: str) -> tuple[np.ndarray, np.ndarray]:
    """((N,) timestamps, (N, 4, 4) poses) of a TUM file; `#` lines and blank lines are skipped.

    `DatasetError` names the line: a wrong column count, a non-number, NaN or inf, or a quaternion
    whose norm is off 1 by more than `QUATERNION_TOL` (not an orthonormal rotation).
    """
    try:
        text = read_bounded(path).decode()
    except FileNotFoundError:
        raise DatasetError(f"missing {name} in {path.parent}") from None
    except OSError as e:
        raise DatasetError(f"{name} is unreadable: {path} {e.strerror or e}") from None
    except UnicodeDecodeError as e:
        raise DatasetError(f"{name} is unreadable ({e})") from None
    return parse_tum(text, name)


def parse_tum(text: str, name: str) -> tuple[np.ndarray, np.ndarray]:
    """`read_tum` of the text of a TUM file called `name` (in its errors)."""
    stamps, poses = [], []
    for number, line in enumerate(text.splitlines(), start=1):
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        cols = line.split()
        if len(cols) != 8:
            raise DatasetError(f"{name} line {number}: {len(cols)} columns; TUM lines have 8 "
                               f"(timestamp tx ty tz qx qy qz qw)")
        try:
            values = [float(c) for c in cols]
        except ValueError:
            raise DatasetError(f"{name} line {number}: {line.strip()!r} holds something that is not a number") from None
        if not all(math.isfinite(v) for v in values):
            raise DatasetError(f"{name} line {number}: not a finite number ({line.strip()!r})")
        q = np.array(values[4:])
        norm = float(np.linalg.norm(q))
        if abs(norm - 1.0) > QUATERNION_TOL:
            raise DatasetError(f"{name} line {number}: quaternion norm {norm:.6g} is not 1 (tolerance "
                               f"{QUATERNION_TOL}): not an orthonormal rotation")
        T = np.eye(4)
        T[:3, :3] = quaternion_to_matrix(q)
        T[:3, 3] = values[1:4]
        stamps.append(values[0])
        poses.append(T)
    return np.array(stamps, dtype=np.float64), np.array(poses, dtype=np.float64).reshape(-1, 4, 4)
