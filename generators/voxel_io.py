"""Voxel grids: reading legacy VTK structured points and binvox, writing VTK.

Every grid in cpo is a boolean occupancy array indexed ``[z, y, x]`` (shape
``(nz, ny, nx)``), so that C order is the thesis's scan order (z outer, x inner).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cpo.core.atomic import atomic_write_bytes
from cpo.core.errors import InputError
from cpo.core.memory import check_memory, memory_budget

_VTK_TYPES = {
    "bit": None,
    "unsigned_char": ">u1",
    "char": ">i1",
    "unsigned_short": ">u2",
    "short": ">i2",
    "unsigned_int": ">u4",
    "int": ">i4",
    "unsigned_long": ">u8",
    "long": ">i8",
    "float": ">f4",
    "double": ">f8",
    "vtktypeint8": ">i1",
    "vtktypeuint8": ">u1",
    "vtktypeint16": ">i2",
    "vtktypeuint16": ">u2",
    "vtktypeint32": ">i4",
    "vtktypeuint32": ">u4",
    "vtktypeint64": ">i8",
    "vtktypeuint64": ">u8",
    "vtktypefloat32": ">f4",
    "vtktypefloat64": ">f8",
}


@dataclass(frozen=True)
class VoxelGrid:
    """An occupancy grid.

    occupancy: bool array (nz, ny, nx), indexed [z, y, x], read-only.
    spacing, origin: (x, y, z) size of a voxel and position of voxel (0, 0, 0) in the
    file's own units (binvox: its translate and scale; VTK: its ORIGIN and SPACING).
    up_axis: which index axis is up ("y" for VTK and binvox files from binvox).
    """

    occupancy: np.ndarray
    spacing: tuple[float, float, float] = (1.0, 1.0, 1.0)
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)
    up_axis: str = "y"
    source: str = ""

    def __post_init__(self):
        occ = np.asarray(self.occupancy)
        if occ.ndim != 3:
            raise InputError(f"{self.source or 'voxel grid'}: expected a 3-D occupancy array, got shape {occ.shape}")
        occ = np.ascontiguousarray(occ, dtype=bool)
        occ.flags.writeable = False
        object.__setattr__(self, "occupancy", occ)

    @property
    def shape_xyz(self) -> tuple[int, int, int]:
        nz, ny, nx = self.occupancy.shape
        return nx, ny, nz

    @property
    def n_occupied(self) -> int:
        return int(np.count_nonzero(self.occupancy))


def read_voxels(path: str | os.PathLike) -> VoxelGrid:
    """Read a voxel grid, choosing the reader by the file's content (VTK or binvox)."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: no such voxel file")
    with open(path, "rb") as fh:
        head = fh.read(16)
    if head.startswith(b"# vtk DataFile"):
        return read_vtk(path)
    if head.startswith(b"#binvox"):
        return read_binvox(path)
    raise InputError(
        f"{path}: unknown voxel format; expected a legacy VTK file (starting with '# vtk DataFile') "
        f"or a binvox file (starting with '#binvox'), found {head[:16]!r}"
    )


def _check_size(path: Path, dims) -> None:
    """Refuse a grid whose processing (about 8 bytes per voxel) exceeds the memory budget."""

    n = float(dims[0]) * dims[1] * dims[2]
    check_memory(
        8.0 * n,
        f"{path}: the voxel grid",
        f"{dims[0]} x {dims[1]} x {dims[2]} voxels",
        memory_budget(),
        "use a coarser grid",
    )


def _grid_or_error(path: Path, occ: np.ndarray, **kw) -> VoxelGrid:
    if not occ.any():
        raise InputError(f"{path}: the voxel grid is empty (no occupied voxel)")
    spacing, origin = kw.get("spacing"), kw.get("origin")
    if spacing is not None and not all(math.isfinite(v) and v > 0 for v in spacing):
        raise InputError(f"{path}: the voxel size must be a finite number > 0, the header gives {tuple(spacing)}")
    if origin is not None and not all(math.isfinite(v) for v in origin):
        raise InputError(f"{path}: the grid's origin must be finite numbers, the header gives {tuple(origin)}")
    return VoxelGrid(occ, source=str(path), **kw)


class _Lines:
    """The lines of a VTK header, one at a time, with clear errors (``pos``: where the data starts)."""

    def __init__(self, path: Path, data: bytes):
        self.path, self.data, self.pos, self.count = path, data, 0, 0

    def next(self) -> str:
        if self.pos >= len(self.data):
            raise InputError(f"{self.path}: the VTK header ends early (file truncated?) after {self.count} lines")
        end = self.data.find(b"\n", self.pos)
        end = len(self.data) if end < 0 else end
        raw, self.pos = self.data[self.pos : end], end + 1
        try:
            text = raw.decode("ascii").strip()
        except UnicodeDecodeError:
            raise InputError(f"{self.path}: line {self.count + 1} of the VTK header is not text") from None
        self.count += 1
        return text


def _vtk_fields(path: Path, lines: _Lines) -> dict:
    """The header lines after DATASET, up to LOOKUP_TABLE: dims, spacing, origin, association,
    n_values, dtype."""
    h: dict = {"dims": None, "spacing": None, "origin": None, "association": None, "n_values": None, "dtype": None}
    while True:
        text = lines.next()
        if not text:
            continue
        key, *vals = text.split()
        key = key.upper()
        try:
            if key == "DIMENSIONS":
                h["dims"] = tuple(int(v) for v in vals)
            elif key in ("SPACING", "ASPECT_RATIO"):
                h["spacing"] = tuple(float(v) for v in vals)
            elif key == "ORIGIN":
                h["origin"] = tuple(float(v) for v in vals)
            elif key in ("POINT_DATA", "CELL_DATA"):
                h["association"], h["n_values"] = key, int(vals[0])
            elif key == "SCALARS":
                tname = vals[1].lower() if len(vals) > 1 else ""
                if tname not in _VTK_TYPES:
                    raise InputError(f"{path}: unsupported VTK scalar type {tname!r}")
                ncomp = int(vals[2]) if len(vals) > 2 else 1
                if ncomp != 1:
                    raise InputError(f"{path}: expected one scalar component per voxel, found {ncomp}")
                h["dtype"] = tname
            elif key == "LOOKUP_TABLE":
                return h
            elif key in ("FIELD", "VECTORS", "NORMALS", "COLOR_SCALARS", "TENSORS", "TEXTURE_COORDINATES"):
                raise InputError(f"{path}: expected SCALARS voxel data, found {key}")
        except (ValueError, IndexError):
            raise InputError(f"{path}: malformed VTK header line {text[:60]!r}") from None


def _vtk_values(path: Path, data: bytes, pos: int, fmt: str, dtype: str, n: int) -> np.ndarray:
    """The n voxel values after the header (BINARY big-endian or bit-packed, or ASCII)."""
    if fmt == "BINARY":
        dt = None if dtype == "bit" else np.dtype(_VTK_TYPES[dtype])
        nbytes = (n + 7) // 8 if dt is None else n * dt.itemsize
        if len(data) - pos < nbytes:
            raise InputError(
                f"{path}: expected {nbytes} bytes of voxel data, found {len(data) - pos} (file truncated?)"
            )
        return (
            np.unpackbits(np.frombuffer(data, np.uint8, nbytes, pos))[:n]
            if dt is None
            else np.frombuffer(data, dt, n, pos)
        )
    tokens = data[pos:].split()
    if len(tokens) < n:
        raise InputError(f"{path}: expected {n} ASCII voxel values, found {len(tokens)} (file truncated?)")
    try:
        return np.array([float(t) for t in tokens[:n]])
    except ValueError:
        raise InputError(f"{path}: the ASCII voxel data contains a non-number") from None


def read_vtk(path: str | os.PathLike) -> VoxelGrid:
    """Read a legacy VTK STRUCTURED_POINTS file (BINARY or ASCII scalars); nonzero = occupied."""
    path = Path(path)
    data = path.read_bytes()
    lines = _Lines(path, data)
    first = lines.next()
    if not first.startswith("# vtk DataFile"):
        raise InputError(f"{path}: not a legacy VTK file (first line {first[:40]!r})")
    lines.next()  # title
    fmt = lines.next().upper()
    if fmt not in ("ASCII", "BINARY"):
        raise InputError(f"{path}: expected ASCII or BINARY on line 3, found {fmt[:40]!r}")
    dataset = lines.next().split()
    if len(dataset) != 2 or dataset[0].upper() != "DATASET" or dataset[1].upper() != "STRUCTURED_POINTS":
        raise InputError(f"{path}: expected 'DATASET STRUCTURED_POINTS', found {' '.join(dataset)[:60]!r}")
    h = _vtk_fields(path, lines)
    dims, spacing, origin, association = h["dims"], h["spacing"], h["origin"], h["association"]
    if dims is None or len(dims) != 3 or min(dims) <= 0:
        raise InputError(f"{path}: expected 'DIMENSIONS nx ny nz' with positive sizes, found {dims}")
    if h["dtype"] is None or h["n_values"] is None:
        raise InputError(f"{path}: missing POINT_DATA/CELL_DATA or SCALARS line in the VTK header")
    nx, ny, nz = dims
    if association == "CELL_DATA":
        nx, ny, nz = max(nx - 1, 1), max(ny - 1, 1), max(nz - 1, 1)
    n = nx * ny * nz
    _check_size(path, (nx, ny, nz))
    if h["n_values"] != n:
        raise InputError(f"{path}: {association} says {h['n_values']} values but the dimensions give {n}")
    values = _vtk_values(path, data, lines.pos, fmt, h["dtype"], n)
    if values.dtype.kind == "f" and not np.all(np.isfinite(values)):
        raise InputError(f"{path}: the voxel data contains NaN or infinite values")
    occ = (values != 0).reshape(nz, ny, nx)
    return _grid_or_error(
        path,
        occ,
        spacing=tuple(spacing) if spacing and len(spacing) == 3 else (1.0, 1.0, 1.0),
        origin=tuple(origin) if origin and len(origin) == 3 else (0.0, 0.0, 0.0),
    )


def read_binvox(path: str | os.PathLike) -> VoxelGrid:
    """Read a binvox file (run-length encoded; flat index x-slowest, then z, then y fastest)."""
    path = Path(path)
    data = path.read_bytes()
    pos = 0
    header: dict[str, list[str]] = {}
    first = True
    while True:
        end = data.find(b"\n", pos)
        if end < 0:
            raise InputError(f"{path}: the binvox header has no 'data' line (file truncated?)")
        try:
            text = data[pos:end].decode("ascii").strip()
        except UnicodeDecodeError:
            raise InputError(f"{path}: the binvox header is not text") from None
        pos = end + 1
        if first:
            if not text.startswith("#binvox"):
                raise InputError(f"{path}: not a binvox file (first line {text[:40]!r})")
            first = False
            continue
        if text == "data":
            break
        if text:
            key, *vals = text.split()
            header[key] = vals
    try:
        dims = [int(v) for v in header["dim"]]
        translate = tuple(float(v) for v in header.get("translate", ["0", "0", "0"]))
        scale = float(header.get("scale", ["1"])[0])
    except (KeyError, ValueError, IndexError):
        raise InputError(f"{path}: expected 'dim', 'translate' and 'scale' lines in the binvox header") from None
    if len(dims) != 3 or min(dims) <= 0:
        raise InputError(f"{path}: expected 'dim d d d' with positive sizes, found {header.get('dim')}")
    n = dims[0] * dims[1] * dims[2]
    _check_size(path, dims)
    rle = np.frombuffer(data, np.uint8, offset=pos)
    if rle.size % 2:
        raise InputError(f"{path}: the run-length data has an odd number of bytes (file truncated?)")
    values, counts = rle[0::2], rle[1::2].astype(np.int64)
    total = int(counts.sum())
    if total != n:
        raise InputError(
            f"{path}: the run-length data holds {total} voxels but 'dim' gives {n} (file truncated or corrupt?)"
        )
    flat = np.repeat(values != 0, counts)
    occ_xzy = flat.reshape(dims)  # binvox axis order: x, z, y (y fastest), as binvox_rw reads it
    occ = np.ascontiguousarray(occ_xzy.transpose(1, 2, 0))  # -> [z, y, x]
    pitch = scale / max(dims)
    return _grid_or_error(path, occ, spacing=(pitch, pitch, pitch), origin=translate)


def write_vtk(path: str | os.PathLike, occupancy: np.ndarray, binary: bool = True, value: int = 128) -> Path:
    """Write a boolean [z, y, x] grid as legacy VTK structured points (unsigned_char), atomically."""
    occ = np.asarray(occupancy, dtype=bool)
    nz, ny, nx = occ.shape
    header = (
        "# vtk DataFile Version 3.0\n"
        "written by cpo\n"
        f"{'BINARY' if binary else 'ASCII'}\n"
        "DATASET STRUCTURED_POINTS\n"
        f"DIMENSIONS {nx} {ny} {nz}\n"
        "ORIGIN 0 0 0\n"
        "SPACING 1 1 1\n"
        f"POINT_DATA {occ.size}\n"
        "SCALARS voxel_data unsigned_char\n"
        "LOOKUP_TABLE default\n"
    ).encode()
    vals = (occ.ravel() * value).astype(np.uint8)
    body = vals.tobytes() if binary else (" ".join(map(str, vals.tolist())) + "\n").encode()
    return atomic_write_bytes(path, header + body)


def grid_to_y_up(occ: np.ndarray, up_axis: str) -> np.ndarray:
    """Re-index a [z, y, x] grid whose up axis is ``up_axis`` so that y is up."""
    a = np.asarray(occ)
    if up_axis == "y":
        return a
    if up_axis == "z":  # (x, y, z) -> (x, z, -y)
        return np.ascontiguousarray(np.flip(a.transpose(1, 0, 2), axis=0))
    if up_axis == "x":  # (x, y, z) -> (y, x, z): x becomes up
        return np.ascontiguousarray(a.transpose(0, 2, 1))
    if up_axis == "-y":
        return np.ascontiguousarray(np.flip(a, axis=1))
    raise InputError(f"unsupported up axis {up_axis!r} for a voxel grid; expected y, -y, z or x")
