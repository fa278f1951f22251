"""A minimum distance between chosen cameras (``min_distance_m`` of a model): which mount
positions are too close to hold a camera each, and the rows that say so.

Two cameras closer than d may not both be chosen. With one camera per mount already, that
is one conflict per pair of mounts closer than d: x(poses at a) + x(poses at b) <= 1 in
every formulation, the same pairs blocked by every heuristic, and checked by ``settle``.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from cpo.core.errors import InputError


def metres_per_unit(instance) -> float:
    """The length of one of the instance's coordinate units in metres (the thesis profile's
    voxels: 0.25 m at 128³; metric profiles: 1)."""
    return float((instance.meta.get("frame") or {}).get("metres_per_unit", 1.0))


def near_positions(instance, d: float | None) -> sp.csr_matrix | None:
    """(N, N) symmetric bool CSR over the instance's position ids, without the diagonal:
    the mounts closer than ``d`` metres (None when there is no such rule)."""
    if not d:
        return None
    pos = instance.positions
    if pos is None or not {"position_id", "x", "y", "z"} <= set(pos.column_names):
        raise InputError(f"a minimum camera distance needs the mounts' positions; instance {instance.name!r} has none")
    from scipy.spatial import cKDTree

    ids = pos.column("position_id").to_numpy().astype(np.int64)
    xyz = np.stack([pos.column(c).to_numpy() for c in ("x", "y", "z")], axis=1).astype(np.float64)
    n = int(max(ids.max(initial=-1), instance.position_of_pose.max(initial=-1))) + 1
    r = np.nextafter(float(d) / metres_per_unit(instance), 0.0)  # d in the instance's units
    pairs = cKDTree(xyz).query_pairs(r=r, output_type="ndarray")
    a, b = ids[pairs[:, 0]], ids[pairs[:, 1]]
    m = sp.coo_matrix((np.ones(2 * len(a), bool), (np.r_[a, b], np.r_[b, a])), shape=(n, n))
    return m.tocsr()


def near_of(near: sp.csr_matrix | None, positions) -> np.ndarray:
    """The position ids closer than d to any of ``positions`` (empty without a rule)."""
    if near is None:
        return np.zeros(0, np.int64)
    positions = np.atleast_1d(np.asarray(positions, np.int64))
    if len(positions) == 0:
        return np.zeros(0, np.int64)
    return np.unique(near[positions].indices).astype(np.int64)


def spacing_rows(near: sp.csr_matrix | None, positions: np.ndarray) -> sp.csr_matrix:
    """(K, P) one row per pair of close mounts among the columns' ``positions`` (P,): the
    columns at either mount (sum of their x <= 1)."""
    P = len(positions)
    if near is None or P == 0:
        return sp.csr_matrix((0, P))
    uniq, inv = np.unique(positions, return_inverse=True)
    inv = inv.ravel()
    sub = near[uniq][:, uniq].tocoo()
    keep = sub.row < sub.col
    a, b = sub.row[keep], sub.col[keep]
    if len(a) == 0:
        return sp.csr_matrix((0, P))
    pair = sp.csr_matrix(
        (np.ones(2 * len(a)), (np.r_[np.arange(len(a)), np.arange(len(a))], np.r_[a, b])), shape=(len(a), len(uniq))
    )
    member = sp.csr_matrix((np.ones(P), (inv, np.arange(P))), shape=(len(uniq), P))
    return (pair @ member).tocsr()


def too_close(points: np.ndarray, d: float | None, tol: float = 1e-9) -> list[tuple[int, int, float]]:
    """(i, j, distance) of the cameras at ``points`` (C, 3) closer than ``d``."""
    if not d or len(points) < 2:
        return []
    diff = points[:, None, :] - points[None, :, :]
    dist = np.linalg.norm(diff, axis=2)
    i, j = np.nonzero(np.triu(dist < d - tol, 1))
    return [(int(a), int(b), float(dist[a, b])) for a, b in zip(i, j, strict=True)]
