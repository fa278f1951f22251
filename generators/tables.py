"""The tables every generator writes: poses, control points and candidate positions (pyarrow)."""

from __future__ import annotations

import numpy as np
import pyarrow as pa


def poses_table(cols: dict, matrix, extra: dict | None = None) -> pa.Table:
    """The poses table of an instance from the kept poses' columns (candidate_id,
    position_id, orientation: (P,); pos, view, up, right, normal: (P, 3)) and the (J, P)
    CSC visibility matrix; ``extra`` columns are appended."""
    p, v, u, r, nrm = cols["pos"], cols["view"], cols["up"], cols["right"], cols["normal"]
    data = {
        "pose_id": np.arange(len(cols["candidate_id"]), dtype=np.int32),
        "candidate_id": np.asarray(cols["candidate_id"], dtype=np.int64),
        "position_id": np.asarray(cols["position_id"], dtype=np.int32),
        "orientation": np.asarray(cols["orientation"], dtype=np.int16),
        "x": p[:, 0],
        "y": p[:, 1],
        "z": p[:, 2],
        "dx": v[:, 0],
        "dy": v[:, 1],
        "dz": v[:, 2],
        "ux": u[:, 0],
        "uy": u[:, 1],
        "uz": u[:, 2],
        "rx": r[:, 0],
        "ry": r[:, 1],
        "rz": r[:, 2],
        "nx": nrm[:, 0],
        "ny": nrm[:, 1],
        "nz": nrm[:, 2],
        "n_points": np.diff(matrix.indptr).astype(np.int32),
    }
    for k, val in (extra or {}).items():
        data[k] = val
    return pa.table(data)


def points_table(points: np.ndarray, weights: np.ndarray | None = None, extra: dict | None = None) -> pa.Table:
    w = np.ones(len(points)) if weights is None else np.asarray(weights, dtype=np.float64)
    data = {
        "point_id": np.arange(len(points), dtype=np.int32),
        "x": points[:, 0].astype(np.float64),
        "y": points[:, 1].astype(np.float64),
        "z": points[:, 2].astype(np.float64),
        "weight": w,
    }
    data.update(extra or {})
    return pa.table(data)


def positions_table(positions: np.ndarray, normals: np.ndarray, parts: np.ndarray | None = None) -> pa.Table:
    """The mount positions (N, 3) with unit normals (N, 3) and, for a model with parts, the
    part index (N,) each mount sits on (into the instance's meta["mount_parts"])."""
    cols = {
        "position_id": np.arange(len(positions), dtype=np.int32),
        "x": positions[:, 0],
        "y": positions[:, 1],
        "z": positions[:, 2],
        "nx": normals[:, 0],
        "ny": normals[:, 1],
        "nz": normals[:, 2],
    }
    if parts is not None:
        cols["part"] = np.asarray(parts, np.int32)
    return pa.table(cols)
