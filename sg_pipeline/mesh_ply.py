"""The labelled mesh of layer 1 (`LabelledMesh`) and its file, a binary PLY with a label and its
confidence per vertex (``mesh.ply`` beside graph.json)."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sensors.dataset import atomic_write
from sensors.files import read_bounded
from sg_pipeline.errors import PipelineError


@dataclass
class LabelledMesh:
    """A triangle mesh with a label per vertex, world frame.

    Attributes
    ----------
    vertices : (n, 3) float64
        Metres.
    faces : (m, 3) int64
        Vertex indices, counter-clockwise seen from outside.
    colors : (n, 3) uint8
        RGB.
    labels : (n,) int32
        Label index (0: none), the most voted label of the labelled voxel nearest the vertex.
    label_confidence : (n,) float32
        That label's share of the voxel's votes, in [0, 1]; 0 where the label is 0.
    """

    vertices: np.ndarray
    faces: np.ndarray
    colors: np.ndarray
    labels: np.ndarray
    label_confidence: np.ndarray


_PLY_VERTEX = np.dtype([("x", "<f8"), ("y", "<f8"), ("z", "<f8"), ("red", "u1"), ("green", "u1"), ("blue", "u1"),
                        ("label", "<i4"), ("confidence", "<f4")])
_PLY_TYPES = {"double": "<f8", "float": "<f4", "float64": "<f8", "float32": "<f4", "uchar": "u1", "uint8": "u1",
              "char": "i1", "int8": "i1", "ushort": "<u2", "uint16": "<u2", "short": "<i2", "int16": "<i2",
              "uint": "<u4", "uint32": "<u4", "int": "<i4", "int32": "<i4"}


def write_ply(mesh: LabelledMesh, path: str | os.PathLike) -> None:
    """Write `mesh` as a binary little-endian PLY, atomically (a temporary file, then a rename).

    Vertex properties: ``double x y z``, ``uchar red green blue``, ``int label``, ``float confidence``;
    faces: ``list uchar int vertex_indices``.
    """
    n, m = len(mesh.vertices), len(mesh.faces)
    for name, a, shape in (("vertices", mesh.vertices, (n, 3)), ("colors", mesh.colors, (n, 3)),
                           ("labels", mesh.labels, (n,)), ("label_confidence", mesh.label_confidence, (n,)),
                           ("faces", mesh.faces, (m, 3))):
        if np.shape(a) != shape:
            raise PipelineError(f"mesh {name} is {np.shape(a)}; expected {shape} for {n} vertices and {m} faces")
    if m and (mesh.faces.min() < 0 or mesh.faces.max() >= n):
        raise PipelineError(f"mesh faces index [{mesh.faces.min()}, {mesh.faces.max()}]; must be in [0, {n - 1}]")
    v = np.empty(n, _PLY_VERTEX)
    v["x"], v["y"], v["z"] = mesh.vertices.T
    v["red"], v["green"], v["blue"] = np.asarray(mesh.colors, np.uint8).T
    v["label"], v["confidence"] = mesh.labels, mesh.label_confidence
    f = np.empty(m, [("n", "u1"), ("i", "<i4", (3,))])
    f["n"], f["i"] = 3, mesh.faces
    props = "".join(f"property {t} {k}\n" for k, t in (("x", "double"), ("y", "double"), ("z", "double"),
                                                       ("red", "uchar"), ("green", "uchar"), ("blue", "uchar"),
                                                       ("label", "int"), ("confidence", "float")))
    header = (f"ply\nformat binary_little_endian 1.0\ncomment sg_pipeline labelled mesh\nelement vertex {n}\n{props}"
              f"element face {m}\nproperty list uchar int vertex_indices\nend_header\n")
    atomic_write(path, b"".join((header.encode("ascii"), v.tobytes(), f.tobytes())))


def read_ply(path: str | os.PathLike) -> LabelledMesh:
    """Read a binary little-endian PLY with x y z, red green blue and label vertex properties and
    triangle faces (`write_ply`'s files); a missing confidence property reads as 1 where labelled."""
    path = Path(path)
    data = read_bounded(path)
    end = data.find(b"end_header\n")
    if not data.startswith(b"ply\n") or end < 0:
        raise PipelineError(f"{path} is not a PLY file (no 'ply' magic or no end_header)")
    lines = data[:end].decode("ascii", errors="replace").splitlines()
    if "format binary_little_endian 1.0" not in lines:
        raise PipelineError(f"{path}: only binary_little_endian PLY is read")
    elements: list[tuple[str, int, list[tuple[str, str]]]] = []
    face_list: tuple[str, str] | None = None
    for line in lines:
        w = line.split()
        if w[:1] == ["element"]:
            elements.append((w[1], int(w[2]), []))
        elif w[:2] == ["property", "list"] and elements and elements[-1][0] == "face":
            face_list = (w[2], w[3])
        elif w[:1] == ["property"] and elements:
            if w[1] not in _PLY_TYPES:
                raise PipelineError(f"{path}: property type {w[1]!r} of {w[2]!r} is not supported")
            elements[-1][2].append((w[2], _PLY_TYPES[w[1]]))
    names = [e[0] for e in elements]
    if names[:1] != ["vertex"] or (len(names) > 1 and names[1] != "face"):
        raise PipelineError(f"{path}: elements {names}; expected vertex then face")
    vdtype = np.dtype(elements[0][2])
    for need in ("x", "y", "z", "red", "green", "blue", "label"):
        if need not in vdtype.names:
            raise PipelineError(f"{path}: vertex property {need!r} missing (has {', '.join(vdtype.names)})")
    n = elements[0][1]
    offset = end + len(b"end_header\n")
    v = np.frombuffer(data, vdtype, count=n, offset=offset)
    offset += n * vdtype.itemsize
    m = elements[1][1] if len(elements) > 1 else 0
    faces = np.zeros((0, 3), np.int64)
    if m:
        if face_list is None:
            raise PipelineError(f"{path}: face element without a vertex_indices list property")
        fdtype = np.dtype([("n", _PLY_TYPES[face_list[0]]), ("i", _PLY_TYPES[face_list[1]], (3,))])
        f = np.frombuffer(data, fdtype, count=m, offset=offset)
        if (f["n"] != 3).any():
            raise PipelineError(f"{path}: face {int(np.argmax(f['n'] != 3))} has {f['n'][f['n'] != 3][0]} vertices; "
                                f"only triangles are read")
        faces = f["i"].astype(np.int64)
    labels = v["label"].astype(np.int32)
    conf = (v["confidence"].astype(np.float32) if "confidence" in vdtype.names
            else (labels > 0).astype(np.float32))
    return LabelledMesh(np.stack([v["x"], v["y"], v["z"]], axis=1).astype(np.float64), faces,
                        np.stack([v["red"], v["green"], v["blue"]], axis=1).astype(np.uint8), labels, conf)
