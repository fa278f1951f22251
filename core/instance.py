"""The instance type and its on-disk format.

An instance is a folder holding
  poses.parquet       one row per candidate pose that survived the filters (pose_id, ...)
  points.parquet      one row per control point (point_id, x, y, z, weight)
  visibility.parquet  long table (point_id, pose_id): which pose sees which point
  positions.parquet   every candidate mount position (position_id, x, y, z, nx, ny, nz)
  meta.json           name, profile, every parameter, source hash, versions, timings, counts
  vehicle.ply         (optional) the vehicle's surface in the instance's frame
  occluders.parquet   (thesis profile) the vehicle voxels the cov_self test counts
Loading returns an immutable :class:`Instance`; writing is atomic (a temporary folder
renamed into place).
"""

from __future__ import annotations

import hashlib
import json
import os
import re
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import scipy.sparse as sp

from cpo.core import schema
from cpo.core.atomic import atomic_directory, atomic_write_bytes
from cpo.core.camera import Camera
from cpo.core.checksum import sha256_of
from cpo.core.errors import InputError
from cpo.core.variants import SAMPLED_VARIANTS

FORMAT_VERSION = schema.VERSIONS["instance metadata"][1]  # 2: meta["rule"] and occluders.parquet; 3: meta's sha256
FILES = ("poses.parquet", "points.parquet", "visibility.parquet", "positions.parquet", "meta.json")
REQUIRED_POSE_COLUMNS = ("pose_id", "position_id", "orientation", "x", "y", "z", "dx", "dy", "dz", "ux", "uy", "uz")
REQUIRED_POINT_COLUMNS = ("point_id", "x", "y", "z", "weight")
POSE_GEOMETRY = (
    "position_id",
    "orientation",
    "x",
    "y",
    "z",
    "dx",
    "dy",
    "dz",
    "ux",
    "uy",
    "uz",
    "rx",
    "ry",
    "rz",
    "yaw_deg",
    "yaw_offset_deg",
    "pitch_deg",
    "n_points",
)


def _freeze(value: Any) -> Any:
    if isinstance(value, dict):
        return MappingProxyType({k: _freeze(v) for k, v in value.items()})
    if isinstance(value, list | tuple):
        return tuple(_freeze(v) for v in value)
    return value


def _thaw(value: Any) -> Any:
    if isinstance(value, MappingProxyType | dict):
        return {k: _thaw(v) for k, v in value.items()}
    if isinstance(value, tuple | list):
        return [_thaw(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.asarray(a)
    if a.flags.writeable:
        a = a.copy()
        a.flags.writeable = False
    return a


def as_numpy(column) -> np.ndarray:
    """A pyarrow column (Array or ChunkedArray) as a numpy array: fixed-width numbers without
    nulls straight from their buffers (pyarrow's own to_numpy imports pandas, 0.3 s of a
    command's start), anything else through to_numpy."""
    chunks = column.chunks if isinstance(column, pa.ChunkedArray) else [column]
    t = column.type
    if not (pa.types.is_integer(t) or pa.types.is_floating(t)) or any(c.null_count for c in chunks):
        return column.to_numpy()
    dt = np.dtype(t.to_pandas_dtype())
    parts = [np.frombuffer(c.buffers()[1], dtype=dt, count=len(c), offset=c.offset * dt.itemsize) for c in chunks]
    if not parts:
        return np.zeros(0, dt)
    return parts[0] if len(parts) == 1 else np.concatenate(parts)


@dataclass(frozen=True, eq=False)
class Instance:
    """A camera-placement instance: candidate poses, control points and who sees what.

    poses: pyarrow Table, one row per pose, ``pose_id`` = row number; columns at least
        pose_id, position_id, orientation, x, y, z (camera position), dx, dy, dz (view
        vector), ux, uy, uz (camera up).
    points: pyarrow Table, one row per control point, ``point_id`` = row number; columns
        point_id, x, y, z, weight.
    visibility: (n_points, n_poses) scipy CSC bool matrix; visibility[j, p] is True when
        pose p sees point j. Read-only.
    positions: pyarrow Table of every candidate position (before orientation and filters).
    meta: read-only mapping with name, profile, params, source, versions, timings, counts.
    vehicle: optional (vertices (V, 3), faces (F, 3)) surface of the vehicle in the
        instance's frame, for scenes and plots (file vehicle.ply).
    occluders: optional (V, 3) vehicle points of the thesis's cov_self test (file
        occluders.parquet), needed to evaluate cameras that are not poses of the instance.
    """

    poses: pa.Table
    points: pa.Table
    visibility: sp.csc_matrix
    positions: pa.Table
    meta: MappingProxyType = field(default_factory=lambda: MappingProxyType({}))
    vehicle: tuple[np.ndarray, np.ndarray] | None = None
    occluders: np.ndarray | None = None

    def __post_init__(self):
        for col in REQUIRED_POSE_COLUMNS:
            if col not in self.poses.column_names:
                raise InputError(f"instance poses table: missing column {col!r}")
        for col in REQUIRED_POINT_COLUMNS:
            if col not in self.points.column_names:
                raise InputError(f"instance points table: missing column {col!r}")
        vis = sp.csc_matrix(self.visibility, dtype=bool)
        vis.sum_duplicates()
        vis.sort_indices()
        if vis.shape != (self.points.num_rows, self.poses.num_rows):
            raise InputError(
                f"instance visibility: expected shape (n_points, n_poses) = "
                f"({self.points.num_rows}, {self.poses.num_rows}), got {vis.shape}"
            )
        for a in ("data", "indices", "indptr"):
            getattr(vis, a).flags.writeable = False
        object.__setattr__(self, "visibility", vis)
        if not isinstance(self.meta, MappingProxyType):
            object.__setattr__(self, "meta", _freeze(dict(self.meta)))
        if self.vehicle is not None:
            v, f = (np.asarray(a) for a in self.vehicle)
            if v.ndim != 2 or v.shape[1] != 3 or f.ndim != 2 or f.shape[1] != 3:
                raise InputError("instance vehicle: expected (vertices (V, 3), faces (F, 3))")
            object.__setattr__(self, "vehicle", (_readonly(v.astype(np.float64)), _readonly(f.astype(np.int64))))
        if self.occluders is not None:
            occ = np.asarray(self.occluders, dtype=np.float64)
            if occ.ndim != 2 or occ.shape[1] != 3:
                raise InputError(f"instance occluders: expected (V, 3) points, got shape {occ.shape}")
            object.__setattr__(self, "occluders", _readonly(occ))
        w = as_numpy(self.points.column("weight")) if "weight" in self.points.column_names else None
        if w is not None and len(w) and not (np.all(np.isfinite(w)) and w.min() >= 0):
            raise InputError("instance points table: every weight must be a finite number >= 0")
        for tab, key in ((self.poses, "pose_id"), (self.points, "point_id")):
            ids = as_numpy(tab.column(key))
            if len(ids) and not np.array_equal(ids, np.arange(len(ids))):
                raise InputError(f"instance: {key} must be 0..n-1 in row order")

    @classmethod
    def from_matrix(
        cls, visibility, positions=None, weights=None, costs=None, name: str = "matrix", meta: dict | None = None
    ) -> Instance:
        """An instance without geometry from a (n_points, n_poses) 0/1 matrix: every pose
        its own position unless ``positions`` says otherwise; optional point weights and
        pose costs (column ``cost``). Coordinates are NaN."""
        A = sp.csc_matrix(visibility, dtype=bool)
        J, P = A.shape
        pos = np.arange(P) if positions is None else np.asarray(positions, dtype=np.int64)
        if pos.shape != (P,):
            raise InputError(f"positions: expected {P} values, got {pos.shape}")
        w = np.ones(J) if weights is None else np.asarray(weights, dtype=np.float64)
        if w.shape != (J,) or np.any(~np.isfinite(w)) or np.any(w < 0):
            raise InputError(f"weights: expected {J} finite values >= 0")
        nan_p, nan_j = np.full(P, np.nan), np.full(J, np.nan)
        cols = {
            "pose_id": np.arange(P, dtype=np.int32),
            "position_id": pos.astype(np.int32),
            "orientation": np.zeros(P, np.int16),
            "x": nan_p,
            "y": nan_p,
            "z": nan_p,
            "dx": nan_p,
            "dy": nan_p,
            "dz": nan_p,
            "ux": nan_p,
            "uy": nan_p,
            "uz": nan_p,
            "n_points": np.diff(A.indptr).astype(np.int32),
        }
        if costs is not None:
            c = np.asarray(costs, dtype=np.float64)
            if c.shape != (P,):
                raise InputError(f"costs: expected {P} values, got {c.shape}")
            cols["cost"] = c
        upos = np.unique(pos)
        m = {
            "name": name,
            "profile": "matrix",
            "variant": "matrix",
            "rule": {"kind": "matrix"},
            "counts": {
                "n_positions": len(upos),
                "n_candidate_poses": P,
                "n_poses": P,
                "n_points": J,
                "nnz": int(A.nnz),
                "n_coverable_points": int((A.getnnz(axis=1) > 0).sum()),
            },
        }
        m.update(meta or {})
        return cls(
            pa.table(cols),
            pa.table({"point_id": np.arange(J, dtype=np.int32), "x": nan_j, "y": nan_j, "z": nan_j, "weight": w}),
            A,
            pa.table({"position_id": upos.astype(np.int32)}),
            m,
        )

    # -- sizes ---------------------------------------------------------------------
    @property
    def name(self) -> str:
        return str(self.meta.get("name", ""))

    @property
    def n_poses(self) -> int:
        return self.poses.num_rows

    @property
    def n_points(self) -> int:
        return self.points.num_rows

    @property
    def nnz(self) -> int:
        return int(self.visibility.nnz)

    # -- convenient read-only arrays -------------------------------------------------
    @cached_property
    def weights(self) -> np.ndarray:
        """(n_points,) float64 point weights."""
        return _readonly(as_numpy(self.points.column("weight")).astype(np.float64))

    @cached_property
    def position_of_pose(self) -> np.ndarray:
        """(n_poses,) int64 candidate position of each pose."""
        return _readonly(as_numpy(self.poses.column("position_id")).astype(np.int64))

    @cached_property
    def by_point(self) -> sp.csr_matrix:
        """The visibility matrix in CSR form (rows = points), read-only."""
        m = self.visibility.tocsr()
        for a in ("data", "indices", "indptr"):
            getattr(m, a).flags.writeable = False
        return m

    def column(self, table: str, name: str) -> np.ndarray:
        """A read-only numpy copy of one column of ``poses``, ``points`` or ``positions``."""
        tab = {"poses": self.poses, "points": self.points, "positions": self.positions}[table]
        return _readonly(as_numpy(tab.column(name)))

    @cached_property
    def _pose_columns(self) -> dict[str, np.ndarray]:
        names = [c for c in POSE_GEOMETRY if c in self.poses.column_names]
        return {c: as_numpy(self.poses.column(c)) for c in names}

    def pose(self, p: int) -> dict[str, Any]:
        """One pose as a dict of plain values (pose_id, position_id, orientation, x, y, z,
        dx, dy, dz, ux, uy, uz and, where present, rx, ry, rz, yaw_deg, pitch_deg, ...)."""
        if not 0 <= int(p) < self.n_poses:
            raise InputError(f"pose id {p}: expected 0..{self.n_poses - 1}")
        return {c: v[int(p)].item() for c, v in self._pose_columns.items()}

    def cameras(self, pose_ids) -> tuple:
        """The :class:`cpo.core.camera.Camera` of each pose id, in the given order."""

        def vec(r, a, b, c):
            v = (r.get(a), r.get(b), r.get(c))
            return v if all(x is not None and np.isfinite(x) for x in v) else None

        def num(x):  # a pose column's null (a pose added without it) reads as nan: no value
            return None if x is None or not np.isfinite(x) else x

        out = []
        for p in pose_ids:
            r = self.pose(p)
            out.append(
                Camera(
                    position=vec(r, "x", "y", "z"),
                    view=vec(r, "dx", "dy", "dz"),
                    up=vec(r, "ux", "uy", "uz"),
                    right=vec(r, "rx", "ry", "rz"),
                    pose_id=int(p),
                    position_id=r["position_id"],
                    orientation=r["orientation"],
                    source="instance",
                    yaw_deg=num(r.get("yaw_deg")),
                    pitch_deg=num(r.get("pitch_deg")),
                    yaw_offset_deg=num(r.get("yaw_offset_deg")),
                )
            )
        return tuple(out)

    @property
    def has_geometry(self) -> bool:
        return bool(self.n_poses) and bool(np.all(np.isfinite(self._pose_columns["x"])))

    @property
    def sampling_seed(self) -> int | None:
        """The seed of the instance's own random draws (a Pub1 instance samples its positions
        and control points: ``-s seed=N``), or None for an instance built without chance."""
        if self.meta.get("variant") not in SAMPLED_VARIANTS:
            return None
        return int(self.meta.get("params", {}).get("seed", 0))

    def provenance(self) -> dict[str, Any]:
        """What produced this instance: name, folder, profile, variant, parameter digest
        (the cache key), source file and sha256, generator version, rule, counts."""
        m = self.meta
        src = _thaw(m.get("source", {}))
        return {
            "instance": self.name,
            "folder": m.get("folder"),
            "catalog_entry": m.get("catalog_entry"),
            "profile": m.get("profile"),
            "variant": m.get("variant"),
            "preset": m.get("preset"),
            "params_digest": m.get("cache_key"),
            "overrides": _thaw(m.get("overrides", {})),
            "source": {k: src.get(k) for k in ("kind", "file", "sha256", "shape", "size") if k in src},
            "generator_version": m.get("generator_version"),
            **({"sampling_seed": self.sampling_seed} if self.sampling_seed is not None else {}),
            "rule": _thaw(m.get("rule", {})),
            "counts": self.summary(),
        }

    def restrict(self, pose_ids) -> tuple[Instance, np.ndarray]:
        """The instance with only the given poses (renumbered 0..k-1 in the given order), and
        the (k,) original pose id of each; points, positions and geometry are shared."""
        ids = np.asarray(list(pose_ids), dtype=np.int64)
        poses = self.poses.take(pa.array(ids))
        poses = poses.set_column(0, "pose_id", pa.array(np.arange(len(ids), dtype=np.int32)))
        meta = _thaw(self.meta)
        meta.pop("cache_key", None)  # a part of a built instance is not that instance (bounds are cached by key)
        meta["restricted_from"] = self.name
        sub = Instance(
            poses, self.points, self.visibility[:, ids], self.positions, _freeze(meta), self.vehicle, self.occluders
        )
        if "rule" in self.__dict__:
            sub.__dict__["rule"] = self.__dict__["rule"]  # the same geometry: share the built rule
        return sub, ids

    def cut(self, positions, points) -> Instance:
        """A smaller instance of the same vehicle, camera and rule: only the poses at the given
        candidate positions and only the given control points (both renumbered in order;
        positions keep their rows). Toys for reference models such as the MINLP."""
        pos = np.asarray(sorted(set(int(p) for p in positions)), dtype=np.int64)
        pts = np.asarray(sorted(set(int(j) for j in points)), dtype=np.int64)
        ids = np.flatnonzero(np.isin(self.position_of_pose, pos))
        remap = -np.ones(self.positions.num_rows, np.int64)
        remap[pos] = np.arange(len(pos))
        poses = self.poses.take(pa.array(ids))
        poses = poses.set_column(0, "pose_id", pa.array(np.arange(len(ids), dtype=np.int32)))
        k = poses.column_names.index("position_id")
        poses = poses.set_column(k, "position_id", pa.array(remap[self.position_of_pose[ids]].astype(np.int32)))
        points = self.points.take(pa.array(pts))
        points = points.set_column(0, "point_id", pa.array(np.arange(len(pts), dtype=np.int32)))
        positions = self.positions.take(pa.array(pos))
        positions = positions.set_column(0, "position_id", pa.array(np.arange(len(pos), dtype=np.int32)))
        meta = _thaw(self.meta)
        meta.pop("cache_key", None)
        meta["name"] = f"{self.name}/cut-{len(pos)}x{len(pts)}"
        meta["cut_from"] = {"instance": self.name, "positions": pos.tolist(), "points": pts.tolist()}
        vis = self.visibility[pts][:, ids]
        return Instance(poses, points, vis, positions, _freeze(meta), self.vehicle, self.occluders)

    def coverage(self, selected) -> float:
        """Total weight of the points seen by at least one of the selected pose ids."""
        sel = np.asarray(list(selected), dtype=np.int64)
        if sel.size == 0:
            return 0.0
        if sel.min() < 0 or sel.max() >= self.n_poses:
            raise InputError(f"pose ids must lie in 0..{self.n_poses - 1}, got {sel.min()}..{sel.max()}")
        seen = np.asarray(self.visibility[:, sel].sum(axis=1)).ravel() > 0
        return float(self.weights[seen].sum())

    def summary(self) -> dict:
        return dict(_thaw(self.meta.get("counts", {})))

    def with_meta(self, **updates) -> Instance:
        meta = _thaw(self.meta)
        meta.update(updates)
        return Instance(
            self.poses, self.points, self.visibility, self.positions, _freeze(meta), self.vehicle, self.occluders
        )

    def __repr__(self) -> str:
        return (
            f"Instance(name={self.name!r}, profile={self.meta.get('profile')!r}, n_poses={self.n_poses}, "
            f"n_points={self.n_points}, nnz={self.nnz})"
        )


# -- files ----------------------------------------------------------------------------


def _visibility_table(vis: sp.csc_matrix) -> pa.Table:
    pose = np.repeat(np.arange(vis.shape[1], dtype=np.int32), np.diff(vis.indptr))
    return pa.table({"point_id": vis.indices.astype(np.int32), "pose_id": pose})


def save_instance(instance: Instance, folder: str | os.PathLike) -> Path:
    """Write ``instance`` to ``folder`` atomically (the folder is replaced as a whole)."""
    folder = Path(folder)
    meta = _thaw(instance.meta)
    meta.pop("folder", None)
    meta["format_version"] = FORMAT_VERSION
    with atomic_directory(folder) as tmp:
        pq.write_table(instance.poses, tmp / "poses.parquet", compression="zstd")
        pq.write_table(instance.points, tmp / "points.parquet", compression="zstd")
        pq.write_table(instance.positions, tmp / "positions.parquet", compression="zstd")
        pq.write_table(_visibility_table(instance.visibility), tmp / "visibility.parquet", compression="zstd")
        if instance.vehicle is not None:
            _write_ply(tmp / "vehicle.ply", *instance.vehicle)
        if instance.occluders is not None:
            occ = instance.occluders
            pq.write_table(
                pa.table({"x": occ[:, 0], "y": occ[:, 1], "z": occ[:, 2]}),
                tmp / "occluders.parquet",
                compression="zstd",
            )
        meta["files"] = {f.name: _file_digest(f) for f in sorted(tmp.iterdir()) if f.name != "meta.json"}
        write_meta(tmp, meta)
    return folder


def write_meta(folder: str | os.PathLike, meta: dict) -> Path:
    """Write ``meta`` as ``folder``/meta.json (atomically) with its own sha256 as the last key
    (taken over the file with that value zeroed; :func:`read_meta` checks it). A tool that
    writes or edits an instance folder by other means signs its metadata with this."""
    meta = {k: v for k, v in meta.items() if k != META_DIGEST}
    meta["format_version"] = meta.get("format_version", FORMAT_VERSION)
    meta[META_DIGEST] = _UNSIGNED
    meta = schema.finite(json.loads(json.dumps(meta, default=_json_default)))
    body = (json.dumps(meta, indent=2, sort_keys=False, allow_nan=False) + "\n").encode()
    digest = hashlib.sha256(body).hexdigest().encode()
    path = Path(folder) / "meta.json"
    head, _, tail = body.rpartition(b'"' + _UNSIGNED.encode() + b'"')  # the last key's value
    atomic_write_bytes(path, head + b'"' + digest + b'"' + tail)
    return path


META_DIGEST = "meta_sha256"
_UNSIGNED = "0" * 64
_DIGEST_LINE = re.compile(rb'\n  "meta_sha256": "([0-9a-f]{64})"\n}\n$')


def _check_meta_digest(path: Path, raw: bytes) -> None:
    """Refuse a meta.json whose bytes are not the ones its own sha256 was taken of (any
    changed byte, a changed digest or a digest line that is not where save_instance wrote it)."""
    m = _DIGEST_LINE.search(raw)
    if m is None:
        raise InputError(
            f"{path}: its checksum line is missing or damaged (rebuild the instance: cpo instance NAME --force)"
        )
    unsigned = raw[: m.start(1)] + _UNSIGNED.encode() + raw[m.end(1) :]
    if hashlib.sha256(unsigned).hexdigest().encode() != m.group(1):
        raise InputError(
            f"{path}: its checksum differs from its content: the file changed or is damaged "
            "(rebuild the instance: cpo instance NAME --force)"
        )


def _file_digest(path: Path) -> dict:
    """{"bytes": size, "sha256": hex digest} of a file (the data store's streaming hash)."""
    return {"bytes": path.stat().st_size, "sha256": sha256_of(path)}


def _check_files(folder: Path, meta: dict) -> None:
    """Refuse an instance folder whose data files are not the ones its meta.json records
    (their size and checksum; folders written before the checksums are read as they are)."""
    files = meta.get("files")
    if files is None:
        return
    if not isinstance(files, dict):
        raise InputError(f"{folder}/meta.json: 'files' must be a table of the data files' checksums")
    for name, want in files.items():
        path = folder / str(name)
        if not isinstance(want, dict) or Path(str(name)).name != name or not path.is_file():
            raise InputError(f"{folder}: {name} is missing or not a recorded data file")
        got = _file_digest(path)
        if got != want:
            what = "its size" if got["bytes"] != want.get("bytes") else "its checksum"
            raise InputError(
                f"{path}: {what} differs from what meta.json records: the file changed or is damaged "
                "(rebuild the instance: cpo instance NAME --force)"
            )


def _write_ply(path: Path, vertices: np.ndarray, faces: np.ndarray) -> None:
    """Binary little-endian PLY of a triangle mesh."""
    header = (
        f"ply\nformat binary_little_endian 1.0\nelement vertex {len(vertices)}\n"
        "property float x\nproperty float y\nproperty float z\n"
        f"element face {len(faces)}\nproperty list uchar int vertex_indices\nend_header\n"
    ).encode()
    v = np.asarray(vertices, dtype="<f4")
    f = np.empty(len(faces), dtype=[("n", "u1"), ("i", "<i4", (3,))])
    f["n"] = 3
    f["i"] = np.asarray(faces)
    path.write_bytes(header + v.tobytes() + f.tobytes())


def _read_ply(path: Path) -> tuple[np.ndarray, np.ndarray]:
    data = path.read_bytes()
    end = data.index(b"end_header\n") + len(b"end_header\n")
    head = data[:end].decode().split("\n")
    nv = int(next(h for h in head if h.startswith("element vertex")).split()[2])
    nf = int(next(h for h in head if h.startswith("element face")).split()[2])
    v = np.frombuffer(data, "<f4", nv * 3, end).reshape(nv, 3).astype(np.float64)
    f = np.frombuffer(data, [("n", "u1"), ("i", "<i4", (3,))], nf, end + nv * 12)["i"].astype(np.int64)
    return v, f


def _json_default(o):
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, Path):
        return str(o)
    raise TypeError(f"not JSON serializable: {type(o).__name__}")


_COUNT = schema.optional(schema.any_of(schema.whole(0), schema.number(0.0)))
META_FIELDS = {
    "name": schema.text(max_len=200),
    "profile": schema.text(),
    "variant": schema.optional(schema.text()),
    "counts": schema.table(_COUNT),
    "params": schema.table(),
    "frame": schema.table(),
    "rule": schema.table(),
    "source": schema.table(),
    "source_params": schema.table(),
    "overrides": schema.table(),
    "files": schema.table(schema.table()),
    "cache_key": schema.text(),
    META_DIGEST: schema.text(),
}


def read_meta(folder: str | os.PathLike) -> dict:
    """The metadata of an instance folder (``meta.json``), its version, own checksum (format
    3) and the types of its known keys checked (``META_FIELDS``)."""
    path = Path(folder) / "meta.json"
    if not path.exists():
        raise InputError(f"{folder}: not an instance folder (no meta.json)")
    raw = schema.read_bytes(path, "instance metadata")  # read once: parsed, and its checksum checked
    meta = schema.parse_document(raw, path, "instance metadata")
    version = schema.check_version(meta, "instance metadata", str(path))
    if version >= 3:
        _check_meta_digest(path, raw)
    meta = schema.check(meta, META_FIELDS, f"{path}: corrupt metadata", others=True)
    meta["format_version"] = version
    return meta


def _read_visibility(vt: pa.Table, n_pts: int, n_poses: int, folder: Path) -> sp.csc_matrix:
    """The (n_pts, n_poses) CSC matrix of a visibility table. save_instance writes it
    pose-major with sorted points: then the columns are the CSC arrays as they are (int32,
    no sort, no int64 copies; the largest instances load in a fraction of the memory of a
    COO conversion); any other order goes through COO."""
    pt = as_numpy(vt.column("point_id"))
    po = as_numpy(vt.column("pose_id"))
    if len(pt) and (pt.min() < 0 or pt.max() >= n_pts or po.min() < 0 or po.max() >= n_poses):
        raise InputError(f"{folder}: visibility.parquet refers to points or poses that do not exist")
    if len(po) == 0 or bool(np.all(po[:-1] <= po[1:])):
        indptr = np.zeros(n_poses + 1, np.int64)
        np.cumsum(np.bincount(po, minlength=n_poses), out=indptr[1:])
        vis = sp.csc_matrix((np.ones(len(pt), bool), np.array(pt, dtype=np.int32), indptr), shape=(n_pts, n_poses))
        vis.sum_duplicates()  # sorts the points of each pose if needed (a no-op for cpo's files)
        return vis
    return sp.csc_matrix(
        (np.ones(len(pt), dtype=bool), (pt.astype(np.int64), po.astype(np.int64))), shape=(n_pts, n_poses)
    )


LOADED_KEEP = 2  # instances a process keeps after reading them (one process, many solves)
_LOADED: dict[tuple, Instance] = {}


def load_instance_folder(folder: str | os.PathLike) -> Instance:
    """Read an instance folder written by :func:`save_instance`. A process keeps the last
    LOADED_KEEP instances it read: reading a folder again whose files are the same (path,
    inode, size, modification time of each) returns the same immutable Instance, so that a
    notebook or a sweep of ``cpo.solve`` calls pays the reading once."""
    folder = Path(folder)
    key = _stamp(folder)
    if key is not None and key in _LOADED:
        return _LOADED[key]
    inst = _read_instance_folder(folder)
    if key is not None:
        _LOADED[key] = inst
        while len(_LOADED) > LOADED_KEEP:
            _LOADED.pop(next(iter(_LOADED)))
    return inst


def _stamp(folder: Path) -> tuple | None:
    """What identifies an instance folder's files as they are now (None: unreadable)."""
    try:
        names = [*FILES, *(n for n in ("vehicle.ply", "occluders.parquet") if (folder / n).is_file())]
        stats = [(n, (st := (folder / n).stat()).st_ino, st.st_size, st.st_mtime_ns) for n in names]
    except OSError:
        return None
    return (str(folder.resolve()), *stats)


def _read_instance_folder(folder: Path) -> Instance:
    meta = read_meta(folder)
    if meta.get("format_version", 1) != FORMAT_VERSION:
        raise InputError(
            f"{folder}/meta.json: instance format {meta.get('format_version', 1)}, this cpo reads format "
            f"{FORMAT_VERSION} (rebuild it: cpo instance NAME --force)"
        )
    missing = [f for f in FILES if not (folder / f).is_file()]
    if missing:
        raise InputError(f"{folder}: incomplete instance, missing {', '.join(missing)}")
    _check_files(folder, meta)
    try:
        # ParquetFile reads a whole file without pyarrow.dataset (read_table's path), which
        # imports pandas: 0.3 s of every command's start otherwise
        poses, points, positions, vt = (
            pq.ParquetFile(folder / f).read() for f in ("poses.parquet", "points.parquet", "positions.parquet",
                                                        "visibility.parquet")
        )  # fmt: skip
    except (OSError, pa.ArrowException) as e:
        raise InputError(f"{folder}: unreadable parquet file ({e})") from None
    vis = _read_visibility(vt, points.num_rows, poses.num_rows, folder)
    del vt
    # Arrow's allocator keeps the freed read buffers (about 130 MB for bulldozer-128's
    # visibility) for reuse; hand them back before the solvers need the memory
    pa.default_memory_pool().release_unused()
    vehicle = None
    if (folder / "vehicle.ply").is_file():
        try:
            vehicle = _read_ply(folder / "vehicle.ply")
        except (ValueError, StopIteration) as e:
            raise InputError(f"{folder}/vehicle.ply: unreadable ({e})") from None
    occluders = None
    if (folder / "occluders.parquet").is_file():
        try:
            t = pq.ParquetFile(folder / "occluders.parquet").read()
            occluders = np.stack([as_numpy(t.column(c)) for c in ("x", "y", "z")], axis=1)
        except (OSError, KeyError, pa.ArrowException) as e:
            raise InputError(f"{folder}/occluders.parquet: unreadable ({e})") from None
    meta = dict(meta)
    meta["folder"] = str(folder.resolve())
    return Instance(poses, points, vis, positions, meta, vehicle, occluders)
