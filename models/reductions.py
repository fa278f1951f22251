"""Exact reductions before solving, and the mapping of a solution back to pose ids.

Rules (each is optimality-preserving for the model it is applied to):
* points no pose sees are removed and reported (never silently dropped);
* points of zero weight are removed (max / k-coverage);
* points seen by exactly the same poses are merged, their weights summed (set cover with
  every point required keeps one of them);
* identical poses are merged, keeping the cheapest (not for k-coverage, where a second,
  identical camera is a second view); with one camera per position, only poses at the same
  position are interchangeable;
* dominated poses (their points a subset of another pose's at no lower cost) are removed,
  within a position or, without the one-per-position rule, anywhere among identical
  neighbours (not for k-coverage);
* set cover with every point required: a point is dropped when every pose seeing another
  point also sees it (row domination), where that is cheap to establish.

After reduced-cost fixing has left a few thousand poses (max coverage only):
* points the kept poses cannot tell apart are merged and points none of them sees are
  dropped (:meth:`Reduced.merge_points`);
* a pose is dropped when a pose alone at its position sees all its points
  (:meth:`Reduced.drop_dominated`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numba as nb
import numpy as np
import scipy.sparse as sp

from cpo.core.errors import InputError

from .problem import Model, pose_costs
from .spacing import near_positions


@dataclass(frozen=True)
class Reduced:
    """A: (J', P') CSC bool, point x pose; weights: (J',); costs: (P',); pose_ids: (P',)
    original pose of each column; positions: (P',) mount position of each column;
    point_ids: (J',) a representative original point of each row; uncoverable: original
    ids of points no pose sees; total_weight: weight of all the instance's points;
    report: what each rule removed; near: the mount positions closer than the model's
    minimum camera distance (:func:`cpo.models.spacing.near_positions`; None: no rule)."""

    A: sp.csc_matrix
    weights: np.ndarray
    costs: np.ndarray
    pose_ids: np.ndarray
    positions: np.ndarray
    point_ids: np.ndarray
    uncoverable: np.ndarray
    total_weight: float
    report: dict = field(default_factory=dict)
    near: sp.csr_matrix | None = None

    @property
    def n_poses(self) -> int:
        return self.A.shape[1]

    @property
    def n_points(self) -> int:
        return self.A.shape[0]

    def subset(self, columns, note: dict | None = None) -> Reduced:
        """This problem with only the given reduced columns (ascending), e.g. after
        reduced-cost fixing; ``note`` is added to the report."""
        cols = np.asarray(sorted(int(c) for c in columns), dtype=np.int64)
        report = dict(self.report) | (note or {}) | {"n_poses_out": len(cols)}
        return Reduced(
            self.A[:, cols].tocsc(),
            self.weights,
            self.costs[cols],
            self.pose_ids[cols],
            self.positions[cols],
            self.point_ids,
            self.uncoverable,
            self.total_weight,
            report,
            self.near,
        )

    def merge_points(self) -> Reduced:
        """This problem with the points its columns cannot tell apart merged (weights
        summed) and the points none of its columns sees dropped: exact for the coverage
        objectives (max and k-coverage), whose value counts a point's weight by the poses
        that see it; not for set cover, which must still cover a dropped point. After
        reduced-cost fixing keeps a few thousand of 67,000 poses, about half of
        bulldozer-128's points are seen by the same kept poses as another point."""
        seen = np.diff(self.A.tocsr().indptr) > 0
        A = self.A[seen, :].tocsc()
        groups = _row_groups(A)
        first = np.unique(groups, return_index=True)[1]
        dropped, merged = int((~seen).sum()), int(A.shape[0] - len(first))
        if not dropped and not merged:
            return self
        weights = np.bincount(groups, weights=self.weights[seen])[groups[first]]
        A = A[first, :].tocsc()
        A.sort_indices()
        report = dict(self.report) | {
            "after_fixing": {"points_unseen": dropped, "points_merged": merged, "n_points_out": int(A.shape[0])}
        }
        return Reduced(
            A,
            weights,
            self.costs,
            self.pose_ids,
            self.positions,
            self.point_ids[seen][first],
            self.uncoverable,
            self.total_weight,
            report,
            self.near,
        )

    def drop_dominated(self, spec: Model, keep=()) -> Reduced:
        """This problem without the poses another pose dominates across positions, for
        compact max coverage (no costs or budget): pose a goes when some pose b sees every
        point a sees (and more, or the same points at a lower index) and b is free whenever
        a is used, i.e. b is the only pose at its position (any pose without the
        one-per-position rule). Exact: in an optimal solution that uses a, put b in a's
        place, or, when b is used already, any pose at a free position (a adds nothing
        beside b); the dominating poses that remain form a partial order's maximal
        elements, so every dropped pose keeps one. ``keep``: columns never dropped (a
        start). Skipped (the problem returned as it is) when fewer than n positions would
        remain. Each pose is compared only with the poses that see its least-seen point."""
        if not spec.lp_fixable:
            return self
        if self.near is not None:  # b may be too close to another camera where a is not
            return self
        A = self.A
        P = A.shape[1]
        if spec.one_per_position:
            _, inv, counts = np.unique(self.positions, return_inverse=True, return_counts=True)
            single = np.flatnonzero(counts[inv.ravel()] == 1)
        else:
            single = np.arange(P)
        if len(single) == 0:
            return self
        S = A[:, single].tocsr()  # point -> the single poses that see it
        S.sort_indices()
        drop = _dominated_by_singles(
            A.indptr.astype(np.int64),
            A.indices.astype(np.int64),
            S.indptr.astype(np.int64),
            single[S.indices].astype(np.int64),
        )
        drop[np.asarray(list(keep), dtype=np.int64)] = False
        if not drop.any():
            return self
        kept = np.flatnonzero(~drop)
        n_pos = len(np.unique(self.positions[kept])) if spec.one_per_position else len(kept)
        if spec.exact_n and n_pos < spec.n:
            return self
        note = {"dominated_across_positions": int(drop.sum())}
        return self.subset(kept, {"after_fixing": dict(self.report.get("after_fixing", {})) | note})

    def to_original(self, columns) -> list[int]:
        """Original pose ids of reduced column indices."""
        return sorted(int(self.pose_ids[c]) for c in columns)

    def from_original(self, pose_ids) -> np.ndarray:
        """Reduced column indices of original pose ids (ids that were reduced away are skipped)."""
        lookup = {int(p): i for i, p in enumerate(self.pose_ids)}
        return np.array(sorted(lookup[int(p)] for p in pose_ids if int(p) in lookup), dtype=np.int64)


@nb.njit(cache=True)
def _intersections(indptr, indices, a, b):
    """|col a[k] ∩ col b[k]| for sorted CSC columns."""
    out = np.zeros(len(a), np.int64)
    for k in range(len(a)):
        i, iend = indptr[a[k]], indptr[a[k] + 1]
        j, jend = indptr[b[k]], indptr[b[k] + 1]
        c = 0
        while i < iend and j < jend:
            if indices[i] == indices[j]:
                c += 1
                i += 1
                j += 1
            elif indices[i] < indices[j]:
                i += 1
            else:
                j += 1
        out[k] = c
    return out


@nb.njit(cache=True)
def _dominated_by_singles(indptr, indices, s_indptr, s_cols):
    """(P,) bool: pose a is dominated by a pose b of the candidate set (its points a
    superset of a's, strictly larger or equal with b < a). indptr/indices: the sorted CSC
    of the (J, P) matrix; s_indptr/s_cols: for each point, the candidates that see it
    (ascending pose ids)."""
    P = len(indptr) - 1
    out = np.zeros(P, np.bool_)
    for a in range(P):
        lo, hi = indptr[a], indptr[a + 1]
        if lo == hi:
            continue
        best, best_deg = -1, 1 << 62
        for k in range(lo, hi):  # the point of a that the fewest candidates see
            j = indices[k]
            d = s_indptr[j + 1] - s_indptr[j]
            if d < best_deg:
                best, best_deg = j, d
        size_a = hi - lo
        for t in range(s_indptr[best], s_indptr[best + 1]):
            b = s_cols[t]
            if b == a:
                continue
            size_b = indptr[b + 1] - indptr[b]
            if size_b < size_a or (size_b == size_a and b > a):
                continue
            i, e = lo, indptr[b]
            eb = indptr[b + 1]
            while i < hi and e < eb:  # every point of a in b?
                if indices[i] == indices[e]:
                    i += 1
                    e += 1
                elif indices[i] > indices[e]:
                    e += 1
                else:
                    break
            if i == hi:
                out[a] = True
                break
    return out


def _group_pairs(groups: np.ndarray, max_pairs: int = 20_000_000) -> tuple[np.ndarray, np.ndarray]:
    """All ordered pairs (a, b), a != b, of columns in the same group."""
    order = np.argsort(groups, kind="stable")
    g = groups[order]
    starts = np.flatnonzero(np.concatenate([[True], g[1:] != g[:-1]]))
    sizes = np.diff(np.concatenate([starts, [len(g)]]))
    n_pairs = int((sizes * (sizes - 1)).sum())
    if n_pairs > max_pairs:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    a_list, b_list = [], []
    for s, n in zip(starts[sizes > 1], sizes[sizes > 1], strict=True):
        idx = order[s : s + n]
        aa, bb = np.meshgrid(idx, idx, indexing="ij")
        m = aa != bb
        a_list.append(aa[m])
        b_list.append(bb[m])
    if not a_list:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    return np.concatenate(a_list).astype(np.int64), np.concatenate(b_list).astype(np.int64)


def _column_hash(A: sp.csc_matrix) -> np.ndarray:
    """A 64-bit hash of each column's row set (equal columns, equal hashes)."""
    rng = np.random.default_rng(12345)
    keys = rng.integers(1, 2**62, size=A.shape[0], dtype=np.int64)
    cols = np.repeat(np.arange(A.shape[1]), np.diff(A.indptr))
    h = np.zeros(A.shape[1], dtype=np.int64)
    np.add.at(h, cols, keys[A.indices])
    return h ^ np.diff(A.indptr).astype(np.int64)


def _row_groups(A: sp.csc_matrix) -> np.ndarray:
    """Group id of each row: rows with the same column set get the same id."""
    R = A.tocsr()
    R.sort_indices()
    keys = np.random.default_rng(54321).integers(1, 2**62, size=A.shape[1], dtype=np.int64)
    rows = np.repeat(np.arange(R.shape[0]), np.diff(R.indptr))
    h = np.zeros(R.shape[0], dtype=np.int64)
    np.add.at(h, rows, keys[R.indices])
    h ^= np.diff(R.indptr).astype(np.int64)
    _, inverse = np.unique(h, return_inverse=True)
    # confirm hash groups by exact comparison (collisions are astronomically rare, but be exact)
    out = inverse.copy()
    order = np.argsort(inverse, kind="stable")
    next_id = inverse.max() + 1 if len(inverse) else 0
    inv_sorted = inverse[order]
    starts = np.flatnonzero(np.concatenate([[True], inv_sorted[1:] != inv_sorted[:-1]]))
    ends = np.concatenate([starts[1:], [len(order)]])
    for s, e in zip(starts, ends, strict=True):
        if e - s < 2:
            continue
        members = order[s:e]
        ref = R.indices[R.indptr[members[0]] : R.indptr[members[0] + 1]]
        for r in members[1:]:
            if not np.array_equal(R.indices[R.indptr[r] : R.indptr[r + 1]], ref):
                out[r] = next_id
                next_id += 1
    return out


def _merge_identical_points(A, w, point_ids, full_cover: bool, report: dict):
    """Points seen by the same poses become one (their weights summed; 1 for a full cover)."""
    groups = _row_groups(A)
    first = np.unique(groups, return_index=True)[1]
    if len(first) < A.shape[0]:
        merged_w = np.ones(len(first)) if full_cover else np.bincount(groups, weights=w)[groups[first]]
        report["merged_points"] = int(A.shape[0] - len(first))
        A = A[first, :].tocsc()
        w = merged_w
        point_ids = point_ids[first]
    A.sort_indices()
    return A, w, point_ids


def _kept_poses(A, costs, positions, spec: Model, report: dict) -> np.ndarray:
    """(P,) bool: the poses kept after dropping identical, dominated and empty ones (all
    when too few would remain for exactly n cameras)."""
    # identical poses: same position (or anywhere without the one-per-position rule)
    h = _column_hash(A)
    key = np.stack([positions if spec.one_per_position else np.zeros_like(positions), h], axis=1)
    _, grp = np.unique(key, axis=0, return_inverse=True)
    a, b = _group_pairs(grp.ravel())
    drop = np.zeros(A.shape[1], bool)
    sizes = np.diff(A.indptr)
    ptr, idx = A.indptr.astype(np.int64), A.indices.astype(np.int64)
    if len(a):
        inter = _intersections(ptr, idx, a, b)
        same = (inter == sizes[a]) & (sizes[a] == sizes[b])
        # drop a if an identical b is cheaper, or as cheap with a lower index
        better = same & ((costs[b] < costs[a]) | ((costs[b] == costs[a]) & (b < a)))
        drop[a[better]] = True
    report["identical_poses"] = int(drop.sum())
    # dominated poses within a position
    a, b = _group_pairs(positions)
    if len(a):
        alive = ~drop[a] & ~drop[b]
        a, b = a[alive], b[alive]
        inter = _intersections(ptr, idx, a, b)
        dominated = (inter == sizes[a]) & (sizes[a] < sizes[b]) & (costs[b] <= costs[a])
        before = drop.sum()
        drop[a[dominated]] = True
        report["dominated_poses"] = int(drop.sum() - before)
    empty = sizes == 0
    report["empty_poses"] = int((empty & ~drop).sum())
    keep = ~(drop | empty)
    n_keep = int(keep.sum())
    n_pos = len(np.unique(positions[keep])) if spec.one_per_position else n_keep
    if not spec.covers and spec.exact_n and min(n_keep, n_pos) < spec.n:
        report["column_reductions"] = "skipped: fewer than n poses would remain"
        return np.ones(A.shape[1], bool)  # too few poses would remain for exactly n cameras
    return keep


def _drop_implied_points(A, w, point_ids, report: dict):
    """Full set cover: drop point j when every pose covering another point i also covers j."""
    work = int((np.diff(A.indptr).astype(np.int64) ** 2).sum())
    if work > 50_000_000:
        report["dominated_points"] = "skipped: too large"
        return A, w, point_ids
    R = A.tocsr().astype(np.int32)
    inter = (R @ R.T).tocoo()
    deg = np.diff(R.indptr)
    i, j, v = inter.row, inter.col, inter.data
    # row j is implied by row i when every pose covering i also covers j
    implied = (i != j) & (v == deg[i]) & (deg[i] < deg[j])
    drop_rows = np.zeros(A.shape[0], bool)
    drop_rows[np.unique(j[implied])] = True
    report["dominated_points"] = int(drop_rows.sum())
    if drop_rows.any():
        keep_r = ~drop_rows
        return A[keep_r, :].tocsc(), w[keep_r], point_ids[keep_r]
    return A, w, point_ids


def reduce_problem(instance, spec: Model) -> Reduced:
    """Apply the reductions of the module docstring to ``instance`` for ``spec``."""
    t0 = time.perf_counter()
    A = sp.csc_matrix(instance.visibility, dtype=bool)
    A.sort_indices()
    w = instance.weights.astype(np.float64).copy()
    costs = pose_costs(instance, spec)
    positions = instance.position_of_pose.copy()
    near = near_positions(instance, spec.min_distance_m)
    pose_ids = np.arange(instance.n_poses, dtype=np.int64)
    total = float(w.sum())
    report: dict = {"n_poses_in": int(A.shape[1]), "n_points_in": int(A.shape[0])}
    seen = np.asarray(A.getnnz(axis=1)).ravel() > 0
    uncoverable = np.flatnonzero(~seen)
    report["uncoverable_points"] = len(uncoverable)
    keep_rows = seen.copy()
    k_cov = spec.counts_views
    full_cover = spec.covers and spec.p >= 1.0
    if spec.maximize:
        zero = keep_rows & (w <= 0)
        keep_rows &= w > 0
        report["zero_weight_points"] = int(zero.sum())
    point_ids = np.flatnonzero(keep_rows)
    A = A[point_ids, :].tocsc()
    w = w[point_ids]
    if not spec.reduce:
        report["time_s"] = round(time.perf_counter() - t0, 4)
        return Reduced(A, w, costs, pose_ids, positions, point_ids, uncoverable, total, report, near)

    A, w, point_ids = _merge_identical_points(A, w, point_ids, full_cover, report)
    if not k_cov:
        keep = _kept_poses(A, costs, positions, spec, report)
        A = A[:, keep].tocsc()
        costs, positions, pose_ids = costs[keep], positions[keep], pose_ids[keep]
    if full_cover and A.shape[0] > 1:
        A, w, point_ids = _drop_implied_points(A, w, point_ids, report)
    A.sort_indices()
    report["n_poses_out"] = int(A.shape[1])
    report["n_points_out"] = int(A.shape[0])
    report["time_s"] = round(time.perf_counter() - t0, 4)
    if A.shape[1] == 0 and not spec.covers:
        raise InputError("the instance has no pose that sees any point")
    return Reduced(A, w, costs, pose_ids, positions, point_ids, uncoverable, total, report, near)
