"""Visibility of control points from pyramid-shaped cameras, with the thesis's filters.

For every candidate pose: count the occluder points (vehicle voxels) inside its pyramid
(cov_self) and the control points inside it; keep the pose if the first count is at most
``self_limit`` and the second at least ``cov_min``; list the control points of the kept
poses. There is no ray casting in this model: control points are never occluded, the
vehicle only rejects a pose as a whole, exactly as in the thesis.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numba as nb
import numpy as np
import scipy.sparse as sp

from cpo.core.progress import progress

from .bvh import PointTree, build_tree, count_inside, list_inside
from .frustum import DEFAULT_TOL

# planes_for(first, stop) -> (planes (n, 5, 4), candidate ids (n,)) for positions [first, stop)
PlaneSource = Callable[[int, int], tuple[np.ndarray, np.ndarray]]


@dataclass(frozen=True)
class PoseVisibility:
    """candidates: (P,) int64 candidate index of each kept pose, ascending;
    matrix: (J, P) CSC bool, matrix[j, p] = control point j is seen by kept pose p;
    n_candidates: how many poses were tested; rejected_self / rejected_coverage: how many
    each filter removed."""

    candidates: np.ndarray
    matrix: sp.csc_matrix
    n_candidates: int
    rejected_self: int
    rejected_coverage: int


@nb.njit(parallel=True, cache=True)
def _filter(planes, occ, pts, tol, self_limit, n_self, n_pts):
    for i in nb.prange(planes.shape[0]):
        pl = planes[i]
        c = count_inside(pl, occ[0], occ[1], occ[2], occ[3], occ[4], occ[5], occ[6], occ[7], tol, self_limit)
        n_self[i] = c
        if c > self_limit:
            n_pts[i] = -1
            continue
        n_pts[i] = count_inside(pl, pts[0], pts[1], pts[2], pts[3], pts[4], pts[5], pts[6], pts[7], tol, 1 << 62)


@nb.njit(parallel=True, cache=True)
def _count_points(planes, pts, tol, n_pts):
    for i in nb.prange(planes.shape[0]):
        n_pts[i] = count_inside(planes[i], pts[0], pts[1], pts[2], pts[3], pts[4], pts[5], pts[6], pts[7], tol, 1 << 62)


@nb.njit(parallel=True, cache=True)
def _list(planes, pts, tol, indptr, indices):
    for i in nb.prange(planes.shape[0]):
        a = indptr[i]
        b = indptr[i + 1]
        n = list_inside(planes[i], pts[0], pts[1], pts[2], pts[3], pts[4], pts[5], pts[6], pts[7], tol, indices[a:b])
        if n != b - a:
            indices[a] = -1  # signals an inconsistency between the two passes
        indices[a:b].sort()


def pyramid_visibility(
    n_positions: int,
    planes_for: PlaneSource,
    occluders: np.ndarray | PointTree,
    points: np.ndarray,
    *,
    self_limit: int | None,
    cov_min: int,
    tol: float = DEFAULT_TOL,
    chunk: int = 256,
    description: str = "visibility",
) -> PoseVisibility:
    """Test every candidate pose and return the kept ones with their control points.

    n_positions: number of candidate positions; planes_for(first, stop) gives the
    pyramids of all orientations at positions [first, stop) and their candidate ids.
    occluders: (V, 3) vehicle points for cov_self (or a prebuilt tree); points: (J, 3);
    self_limit: occluders allowed inside a pyramid (None: no test).
    """
    if self_limit is None:  # no self-occlusion test (Pub1): nothing to count
        occluders, self_limit = np.zeros((0, 3)), 0
    occ_tree = occluders if isinstance(occluders, PointTree) else build_tree(occluders)
    pts = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3)
    pts_tree = build_tree(pts)
    kept_ids: list[np.ndarray] = []
    kept_planes: list[np.ndarray] = []
    kept_counts: list[np.ndarray] = []
    n_cand = rej_self = rej_cov = 0
    with progress(description, n_positions) as bar:
        for first in range(0, n_positions, chunk):
            stop = min(first + chunk, n_positions)
            planes, ids = planes_for(first, stop)
            planes = np.ascontiguousarray(planes, dtype=np.float64)
            n_self = np.empty(len(planes), np.int64)
            n_pts = np.empty(len(planes), np.int64)
            _filter(planes, occ_tree.arrays, pts_tree.arrays, float(tol), int(self_limit), n_self, n_pts)
            bad_self = n_self > self_limit
            keep = ~bad_self & (n_pts >= cov_min)
            n_cand += len(planes)
            rej_self += int(bad_self.sum())
            rej_cov += int((~bad_self & ~keep).sum())
            kept_ids.append(np.asarray(ids)[keep])
            kept_planes.append(planes[keep])
            kept_counts.append(n_pts[keep])
            bar.advance(stop - first)
    ids = np.concatenate(kept_ids) if kept_ids else np.zeros(0, np.int64)
    planes = np.concatenate(kept_planes) if kept_planes else np.zeros((0, 5, 4))
    counts = np.concatenate(kept_counts) if kept_counts else np.zeros(0, np.int64)
    order = np.argsort(ids, kind="stable")
    ids, planes, counts = ids[order], np.ascontiguousarray(planes[order]), counts[order]
    indptr = np.zeros(len(ids) + 1, np.int64)
    np.cumsum(counts, out=indptr[1:])
    indices = np.empty(int(indptr[-1]), np.int64)
    _list(planes, pts_tree.arrays, float(tol), indptr, indices)
    if len(indices) and indices.min() < 0:
        raise RuntimeError("internal error: the counting and listing passes of the visibility kernel disagree")
    matrix = sp.csc_matrix(
        (np.ones(len(indices), dtype=bool), indices.astype(np.int32), indptr), shape=(len(pts), len(ids))
    )
    return PoseVisibility(ids.astype(np.int64), matrix, n_cand, rej_self, rej_cov)


def pyramid_columns(
    planes: np.ndarray, occluders: PointTree, points: PointTree, *, tol: float, self_limit: int
) -> tuple[np.ndarray, sp.csc_matrix]:
    """Evaluate given pyramids without filtering: the number of occluder points inside each
    (counted up to ``self_limit`` + 1) and the control points each holds.

    planes: (C, 5, 4); occluders, points: trees from :func:`build_tree`. Returns
    (n_self (C,) int64, seen (J, C) CSC bool) with J = len(points)."""
    planes = np.ascontiguousarray(np.asarray(planes, dtype=np.float64).reshape(-1, 5, 4))
    n_self = np.empty(len(planes), np.int64)
    n_pts = np.empty(len(planes), np.int64)
    _filter(planes, occluders.arrays, points.arrays, float(tol), int(self_limit), n_self, n_pts)
    counts = n_pts.copy()
    redo = np.flatnonzero(n_pts < 0)  # rejected by cov_self, so not counted: count them too
    if len(redo):
        sub = np.empty(len(redo), np.int64)
        _count_points(np.ascontiguousarray(planes[redo]), points.arrays, float(tol), sub)
        counts[redo] = sub
    indptr = np.zeros(len(planes) + 1, np.int64)
    np.cumsum(counts, out=indptr[1:])
    indices = np.empty(int(indptr[-1]), np.int64)
    _list(planes, points.arrays, float(tol), indptr, indices)
    if len(indices) and indices.min() < 0:
        raise RuntimeError("internal error: the counting and listing passes of the visibility kernel disagree")
    seen = sp.csc_matrix(
        (np.ones(len(indices), dtype=bool), indices.astype(np.int32), indptr), shape=(len(points), len(planes))
    )
    return n_self, seen
