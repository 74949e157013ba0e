"""The pipeline's free space as a 2D map per floor, saved beside graph.json (``free_space.npz``).

A robot that acts on a built graph later (a navigation study, another tool) needs to know where it
can drive, not only what is where. Per floor, the voxels of the robot's band of heights
(`PlacesConfig.band`, from just above the floor to the robot's height) collapse to one cell state:
occupied when the column holds an occupied voxel, free when it is observed free as the places
layer demands (`places.band_cells`), unknown otherwise. It is an output only: graph.json does not
change because of it.

``free_space.npz`` is a zip of ``.npy`` arrays (``numpy.load`` reads it), written with fixed
timestamps so that the same build gives the same bytes:

- ``schema``: the string ``"sg_pipeline.free_space/1"``;
- ``floors``: the number of floors F (int64);
- for each floor k in 0..F-1, ascending elevation: ``floor{k}_states`` (ny, nx) int8, `UNKNOWN`
  (0), `FREE` (1) or `OCCUPIED` (2), row i and column j the cell whose minimum corner is
  ``origin + (j * resolution, i * resolution)``; ``floor{k}_origin`` (2,) float64 world (x, y) in
  metres; ``floor{k}_resolution`` and ``floor{k}_elevation`` float64 scalars in metres;
  ``floor{k}_band`` (2,) float64, the heights above the floor in metres the states stand for.
"""

from __future__ import annotations

import io
import os
import zipfile
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from sensors.dataset import atomic_write
from sg_pipeline.errors import PipelineError
from sg_pipeline.mesh_layer import FREE, OCCUPIED, UNKNOWN, VoxelGrid
from sg_pipeline.places import PlacesConfig, band_cells

SCHEMA = "sg_pipeline.free_space/1"
#: The file's name beside graph.json.
FILE_NAME = "free_space.npz"
_FIELDS = ("states", "origin", "resolution", "elevation", "band")
#: Zip entries carry this date (the earliest a zip can hold), so the bytes never depend on the clock.
_ZIP_DATE = (1980, 1, 1, 0, 0, 0)


@dataclass(frozen=True, eq=False)
class FloorGrid:
    """The 2D free map of one floor.

    Attributes
    ----------
    index : int
        The floor's index, 0 for the lowest.
    elevation : float
        World z of the floor surface, metres.
    origin : (2,) float64
        World (x, y) in metres of the minimum corner of cell (0, 0).
    resolution : float
        Cell edge in metres.
    states : (ny, nx) int8
        `UNKNOWN`, `FREE` or `OCCUPIED`; row i is y, column j is x: cell (i, j) spans
        ``origin + (j, i) * resolution`` to ``origin + (j + 1, i + 1) * resolution``.
    band : (float, float)
        Heights above the floor in metres whose voxels a cell's state stands for.
    """

    index: int
    elevation: float
    origin: np.ndarray
    resolution: float
    states: np.ndarray
    band: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self) -> None:
        states = np.asarray(self.states)
        origin = np.asarray(self.origin, np.float64)
        if states.ndim != 2 or states.dtype != np.int8 or not np.isin(states, (UNKNOWN, FREE, OCCUPIED)).all():
            raise PipelineError(f"floor {self.index}: states are {states.dtype} {states.shape}; expected a (ny, nx) "
                                f"int8 grid of {UNKNOWN} (unknown), {FREE} (free) and {OCCUPIED} (occupied)")
        if origin.shape != (2,) or not np.isfinite(origin).all():
            raise PipelineError(f"floor {self.index}: origin {origin.tolist()}: expected 2 finite metres")
        if not (np.isfinite(self.resolution) and self.resolution > 0):
            raise PipelineError(f"floor {self.index}: resolution {self.resolution!r}: must be > 0 metres")
        if not np.isfinite(self.elevation):
            raise PipelineError(f"floor {self.index}: elevation {self.elevation!r}: must be finite metres")
        object.__setattr__(self, "origin", origin)
        object.__setattr__(self, "states", states)

    @property
    def shape(self) -> tuple[int, int]:
        """(ny, nx)."""
        return self.states.shape

    def cells(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(rows, cols) int64 of the cells holding the world points `xy` ((k, 2) metres); outside
        the grid they are out of range (see `inside`)."""
        xy = np.asarray(xy, np.float64).reshape(-1, 2)
        ij = np.floor((xy - self.origin) / self.resolution).astype(np.int64)
        return ij[:, 1], ij[:, 0]

    def inside(self, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """(k,) bool: which cells lie in the grid."""
        ny, nx = self.shape
        return (rows >= 0) & (rows < ny) & (cols >= 0) & (cols < nx)

    def centres(self, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """(k, 2) float64 world (x, y) in metres of the centres of cells (rows, cols)."""
        return self.origin + (np.stack([np.asarray(cols), np.asarray(rows)], axis=-1) + 0.5) * self.resolution

    def state_at(self, xy: np.ndarray) -> np.ndarray:
        """(k,) int8 state of the cells holding the points `xy` ((k, 2) metres); `UNKNOWN` outside."""
        rows, cols = self.cells(xy)
        ok = self.inside(rows, cols)
        out = np.full(len(rows), UNKNOWN, np.int8)
        out[ok] = self.states[rows[ok], cols[ok]]
        return out


def floor_grids(free_space: VoxelGrid, floor_heights: Sequence[float],
                config: PlacesConfig = PlacesConfig()) -> tuple[FloorGrid, ...]:
    """The 2D free map of every floor of `free_space` (floor elevations in metres, ascending)."""
    out = []
    for k, h in enumerate(sorted(float(h) for h in floor_heights)):
        free, occupied, origin, res = band_cells(free_space, h, config)
        states = np.where(occupied, OCCUPIED, np.where(free, FREE, UNKNOWN)).astype(np.int8).T.copy()
        out.append(FloorGrid(k, h, origin, float(res), states, (float(config.band[0]), float(config.band[1]))))
    return tuple(out)


def write_free_map(path: str | os.PathLike, floors: Sequence[FloorGrid]) -> None:
    """Write `floors` as ``free_space.npz`` (see the module docstring), atomically, byte-stable."""
    arrays: dict[str, np.ndarray] = {"schema": np.array(SCHEMA), "floors": np.array(len(floors), np.int64)}
    for k, f in enumerate(floors):
        arrays.update({f"floor{k}_states": f.states, f"floor{k}_origin": f.origin,
                       f"floor{k}_resolution": np.array(f.resolution, np.float64),
                       f"floor{k}_elevation": np.array(f.elevation, np.float64),
                       f"floor{k}_band": np.array(f.band, np.float64)})
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
        for name, a in arrays.items():
            entry = io.BytesIO()
            np.lib.format.write_array(entry, np.asarray(a), allow_pickle=False)
            info = zipfile.ZipInfo(f"{name}.npy", date_time=_ZIP_DATE)
            info.compress_type = zipfile.ZIP_DEFLATED
            z.writestr(info, entry.getvalue(), compresslevel=6)
    atomic_write(path, buf.getvalue())


def read_free_map(path: str | os.PathLike) -> tuple[FloorGrid, ...]:
    """The floors of a ``free_space.npz``; `PipelineError` naming the file and what is wrong with it."""
    try:
        with np.load(path, allow_pickle=False) as z:
            doc = {k: z[k] for k in z.files}
    except FileNotFoundError:
        raise PipelineError(f"no free-space map at {path} (a build writes {FILE_NAME} beside graph.json)") from None
    except (OSError, ValueError, zipfile.BadZipFile) as e:
        raise PipelineError(f"{path} is not a free-space map ({FILE_NAME}: a zip of .npy arrays): {e}") from None
    schema = str(doc["schema"]) if "schema" in doc else None
    if schema != SCHEMA:
        raise PipelineError(f"{path}: schema {schema!r} is not {SCHEMA!r}")
    floors = []
    for k in range(int(doc.get("floors", 0))):
        missing = [f"floor{k}_{f}" for f in _FIELDS if f"floor{k}_{f}" not in doc]
        if missing:
            raise PipelineError(f"{path}: floor {k} lacks {', '.join(missing)}")
        band = doc[f"floor{k}_band"].astype(np.float64).reshape(-1)
        try:
            floors.append(FloorGrid(k, float(doc[f"floor{k}_elevation"]), doc[f"floor{k}_origin"],
                                    float(doc[f"floor{k}_resolution"]), doc[f"floor{k}_states"],
                                    (float(band[0]), float(band[-1]))))
        except (PipelineError, TypeError, ValueError, IndexError) as e:
            raise PipelineError(f"{path}: {e}") from None
    return tuple(floors)
