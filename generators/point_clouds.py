"""Point cloud files for the supervoxel method: reading a cloud (positions, colours,
normals) with open3d, and writing labelled clouds (PLY with a per-point label, or .npy).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from cpo.core.atomic import atomic_write_bytes
from cpo.core.errors import InputError
from cpo.core.memory import check_memory, memory_budget

CLOUD_SUFFIXES = (".ply", ".pcd", ".xyz", ".xyzn", ".xyzrgb", ".pts")
BYTES_PER_POINT = 200  # open3d's cloud and cpo's arrays while reading, measured about 150
OUT_SUFFIXES = (".ply", ".npy")


def read_cloud(path: str | os.PathLike):
    """(points (N, 3), colors (N, 3) 0..255 or None, normals (N, 3) or None) of a point
    cloud file (open3d: PLY, PCD, XYZ, XYZN, XYZRGB, PTS). The memory budget
    (:func:`cpo.core.memory.memory_budget`) is checked against the most points the file's size
    allows before it is read."""
    p = Path(path)
    if p.suffix.lower() not in CLOUD_SUFFIXES:
        kinds = ", ".join(CLOUD_SUFFIXES)
        raise InputError(f"{p}: expected a point cloud file ({kinds}), got {p.suffix or 'no suffix'}")
    if not p.exists():
        raise InputError(f"{p}: no such file")
    if not p.is_file():
        raise InputError(f"{p}: not a regular file")
    size = p.stat().st_size
    # the smallest record is 12 bytes (binary float xyz): the most points the file can hold
    check_memory(
        size // 12 * BYTES_PER_POINT,
        f"reading {p.name}",
        f"{size / 1e6:.1f} MB may hold {size // 12:,} points at {BYTES_PER_POINT} B each",
        memory_budget(),
        "give a smaller cloud or raise --max-memory",
    )
    import open3d as o3d

    pcd = o3d.io.read_point_cloud(str(p))
    pts = np.asarray(pcd.points, dtype=np.float64)
    if len(pts) == 0:
        raise InputError(f"{p}: no points could be read (an empty or unreadable {p.suffix} file)")
    colors = np.asarray(pcd.colors, dtype=np.float64) * 255.0 if pcd.has_colors() else None
    normals = np.asarray(pcd.normals, dtype=np.float64) if pcd.has_normals() else None
    if normals is not None and not (np.linalg.norm(normals, axis=1) > 0).all():
        normals = None  # some writers store zero normals: estimate them instead
    return pts, colors, normals


def label_colors(labels: np.ndarray, seed: int = 0) -> np.ndarray:
    """(N, 3) uint8 colours, one random colour per label, black for -1 (unassigned)."""
    labels = np.asarray(labels, np.int64)
    k = int(labels.max()) + 1 if len(labels) and labels.max() >= 0 else 0
    palette = np.random.default_rng(seed).integers(40, 256, (max(k, 1), 3)).astype(np.uint8)
    out = np.zeros((len(labels), 3), np.uint8)
    on = labels >= 0
    out[on] = palette[labels[on]]
    return out


def write_labels(path: str | os.PathLike, points: np.ndarray, labels: np.ndarray) -> Path:
    """Write per-point labels (N,): ``.npy`` (int64 labels in input order) or ``.ply`` (binary
    PLY: x y z as float32, red green blue, one random colour per supervoxel and black for
    unassigned points, and an int32 ``label`` property). Atomic: a temporary file, then a
    rename."""
    p = Path(path)
    suffix = p.suffix.lower()
    labels = np.asarray(labels, np.int64)
    if suffix not in OUT_SUFFIXES:
        raise InputError(f"{p}: expected a .ply or .npy output, got {p.suffix or 'no suffix'}")
    if suffix == ".npy":
        import io

        buf = io.BytesIO()
        np.save(buf, labels)
        return atomic_write_bytes(p, buf.getvalue())
    pts = np.asarray(points, np.float32).reshape(-1, 3)
    if len(pts) != len(labels):
        raise InputError(f"expected one label per point ({len(pts)}), got {len(labels)}")
    fields = [("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("r", "u1"), ("g", "u1"), ("b", "u1"), ("label", "<i4")]
    rec = np.empty(len(pts), dtype=fields)
    rec["x"], rec["y"], rec["z"] = pts[:, 0], pts[:, 1], pts[:, 2]
    col = label_colors(labels)
    rec["r"], rec["g"], rec["b"] = col[:, 0], col[:, 1], col[:, 2]
    rec["label"] = labels.astype(np.int32)
    header = (
        "ply\nformat binary_little_endian 1.0\ncomment cpo supervoxels: label -1 = unassigned\n"
        f"element vertex {len(pts)}\nproperty float x\nproperty float y\nproperty float z\n"
        "property uchar red\nproperty uchar green\nproperty uchar blue\nproperty int label\nend_header\n"
    )
    return atomic_write_bytes(p, header.encode("ascii") + rec.tobytes())
