"""Lazy greedy algorithms on a (reduced) point x pose matrix: max coverage, k-coverage and
set cover. They serve as warm starts for the MIP solvers and as baselines.

Lazy greedy (Minoux) keeps the candidates in a priority queue by their last known gain and
re-evaluates only the top one; since coverage gains only shrink as points get covered, the
first candidate whose fresh gain still tops the queue is the true greedy choice. Ties go to
the lowest column index.
"""

from __future__ import annotations

import heapq

import numpy as np
import scipy.sparse as sp

from cpo.models.spacing import near_of


def _block(used: set[int], near, position) -> None:
    """Mark ``position`` and the positions too close to it as taken."""
    used.add(int(position))
    used.update(int(q) for q in near_of(near, position))


def _cols(A: sp.csc_matrix, p: int) -> np.ndarray:
    return A.indices[A.indptr[p] : A.indptr[p + 1]]


def greedy_max_coverage(
    A: sp.csc_matrix,
    weights: np.ndarray,
    n: int,
    positions: np.ndarray | None = None,
    costs: np.ndarray | None = None,
    budget: float | None = None,
    view_marginals: np.ndarray | None = None,
    initial: list[int] | None = None,
    near=None,
) -> list[int]:
    """Pick up to n columns greedily by the weight of newly covered points (or, with
    ``view_marginals``, by the k-coverage gain sum_j w_j (f(v_j + 1) - f(v_j))).

    positions: at most one column per position; costs, budget: total cost stays within
    budget; initial: columns already chosen (kept, and completed up to n); near: the
    positions too close to each other to both hold a camera
    (:func:`cpo.models.spacing.near_positions`).
    """
    A = sp.csc_matrix(A)
    w = np.asarray(weights, dtype=np.float64)
    views = np.zeros(A.shape[0], np.int64)
    marg = None if view_marginals is None else np.concatenate([np.asarray(view_marginals, float), [0.0]])

    def gain(p: int) -> float:
        rows = _cols(A, p)
        if marg is None:
            return float(w[rows][views[rows] == 0].sum())
        return float((w[rows] * marg[np.minimum(views[rows], len(marg) - 1)]).sum())

    init = np.asarray(A.T @ w).ravel() * (1.0 if marg is None else marg[0])
    chosen: list[int] = list(dict.fromkeys(int(p) for p in (initial or [])))[:n]
    used_pos: set[int] = set()
    if positions is not None:
        for p in chosen:
            _block(used_pos, near, positions[p])
    spent = 0.0 if costs is None else float(np.asarray(costs)[chosen].sum())
    for p in chosen:
        views[_cols(A, p)] += 1
    taken = set(chosen)
    heap = [(-float(g), int(p)) for p, g in enumerate(init) if p not in taken]
    heapq.heapify(heap)
    while heap and len(chosen) < n:
        _, p = heapq.heappop(heap)
        if positions is not None and int(positions[p]) in used_pos:
            continue
        c = 0.0 if costs is None else float(costs[p])
        if budget is not None and spent + c > budget + 1e-9:
            continue
        fresh = gain(p)
        if heap and fresh < -heap[0][0] - 1e-12:
            heapq.heappush(heap, (-fresh, p))
            continue
        chosen.append(p)
        spent += c
        if positions is not None:
            _block(used_pos, near, positions[p])
        views[_cols(A, p)] += 1
    return chosen


def greedy_set_cover(
    A: sp.csc_matrix,
    weights: np.ndarray,
    costs: np.ndarray,
    need: float | None = None,
    positions: np.ndarray | None = None,
    near=None,
) -> list[int]:
    """Greedy cover by newly covered points (or weight) per unit cost, until every point is
    covered (``need`` None) or the covered weight reaches ``need``. May stop short when the
    rest cannot be covered (positions exhausted)."""
    A = sp.csc_matrix(A)
    w = np.ones(A.shape[0]) if need is None else np.asarray(weights, dtype=np.float64)
    costs = np.asarray(costs, dtype=np.float64)
    covered = np.zeros(A.shape[0], bool)
    target = float(w.sum()) if need is None else float(need)
    got = 0.0

    def ratio(p: int) -> float:
        rows = _cols(A, p)
        g = float(w[rows][~covered[rows]].sum())
        return g / costs[p] if costs[p] > 0 else (np.inf if g > 0 else 0.0)

    heap = [(-ratio(p), p) for p in range(A.shape[1])]
    heapq.heapify(heap)
    chosen: list[int] = []
    used_pos: set[int] = set()
    while heap and got < target - 1e-9:
        _, p = heapq.heappop(heap)
        if positions is not None and int(positions[p]) in used_pos:
            continue
        fresh = ratio(p)
        if fresh <= 0:
            continue
        if heap and fresh < -heap[0][0] - 1e-12:
            heapq.heappush(heap, (-fresh, p))
            continue
        rows = _cols(A, p)
        new = rows[~covered[rows]]
        got += float(w[new].sum())
        covered[new] = True
        chosen.append(p)
        if positions is not None:
            _block(used_pos, near, positions[p])
    # drop columns made redundant by later picks (cheapest improvement, keeps feasibility)
    counts = np.asarray(A[:, chosen].sum(axis=1)).ravel() if chosen else np.zeros(A.shape[0])
    for p in sorted(chosen, key=lambda q: -costs[q]):
        rows = _cols(A, p)
        if need is None and np.all(counts[rows] >= 2):
            counts[rows] -= 1
            chosen.remove(p)
    return sorted(chosen)


def greedy_thesis(
    A: sp.csc_matrix,
    weights: np.ndarray,
    n: int,
    positions: np.ndarray | None = None,
    order: np.ndarray | None = None,
    view_marginals: np.ndarray | None = None,
    near=None,
) -> list[int]:
    """The thesis's greedy (spec section 9): rank every pose by the weight of the
    still-uncovered points it sees, take the first maximum (lowest pose id, i.e. k-major
    order), remove only that pose, repeat n times. With ``positions`` (Pub1's greedy, and
    cpo's one-camera-per-position variant), the whole position is removed after a pick.
    order: (P,) the poses in the order in which "first" is judged (Pub1's code scans
    position-major: position, then orientation); default pose id order. view_marginals:
    rank by the k-coverage gain sum_j w_j (f(v_j + 1) - f(v_j)) instead (every gain
    recomputed at every step: the plain greedy of Bogaerts et al.)."""
    A = sp.csc_matrix(A, dtype=np.float64)
    AT = A.T.tocsr()
    w = np.asarray(weights, dtype=np.float64)
    marg = np.concatenate([[1.0] if view_marginals is None else np.asarray(view_marginals, float), [0.0]])
    views = np.zeros(A.shape[0], np.int64)
    available = np.ones(A.shape[1], bool)
    scan = np.arange(A.shape[1]) if order is None else np.asarray(order, np.int64)
    chosen: list[int] = []
    for _ in range(min(n, A.shape[1])):
        gains = AT @ (w * marg[np.minimum(views, len(marg) - 1)])
        gains[~available] = -1.0
        p = int(scan[np.argmax(gains[scan])])  # the first maximum in scan order
        if gains[p] < 0:
            break
        chosen.append(p)
        views[_cols(A, p)] += 1
        available[p] = False
        if positions is not None:
            available[np.isin(positions, [int(positions[p]), *near_of(near, positions[p])])] = False
    return chosen
