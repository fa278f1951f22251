"""Swap local search for max coverage: starting from a selection (greedy by default),
repeatedly make the best exchange of one selected pose for one unselected pose, until no
exchange improves the covered weight.

A whole neighbourhood (every selected p against every candidate q) costs n + 1 sparse
matrix-vector products: with v the number of selected poses seeing each point,
  gain(q) = sum of w_j over q's points with v_j = 0  (A^T (w [v = 0])), and
  the points only p sees that q also sees are regained when swapping p for q
  (A^T (w [v = 1] [p sees j])).
"""

from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp


def swap_local_search(
    A: sp.csc_matrix,
    weights: np.ndarray,
    start: list[int],
    positions: np.ndarray | None = None,
    time_limit: float | None = None,
    max_rounds: int = 10_000,
    fixed=(),
) -> tuple[list[int], dict]:
    """Best-improvement 1-swap local search. Returns (selection, stats).

    A: (J, P) point x pose; weights: (J,); start: initial columns; positions: forbid two
    selected poses at one position (None: no such rule); fixed: columns never swapped out."""
    t0 = time.perf_counter()
    A = sp.csc_matrix(A, dtype=np.float64)
    AT = A.T.tocsr()
    w = np.asarray(weights, dtype=np.float64)
    sel = list(dict.fromkeys(int(s) for s in start))
    keep = {int(f) for f in fixed}
    views = np.asarray(A[:, sel].sum(axis=1)).ravel() if sel else np.zeros(A.shape[0])
    value = float(w[views > 0].sum())
    rounds = improvements = 0
    while rounds < max_rounds:
        rounds += 1
        if time_limit is not None and time.perf_counter() - t0 > time_limit:
            break
        gain = AT @ (w * (views == 0))  # (P,)
        only = w * (views == 1)
        best = (1e-9, None, None)
        used_pos = None if positions is None else positions[np.asarray(sel, dtype=np.int64)]
        for k, p in enumerate(sel):
            if p in keep:
                continue
            col = A.indices[A.indptr[p] : A.indptr[p + 1]]
            loss = float(only[col].sum())
            mask = np.zeros(A.shape[0])
            mask[col] = only[col]
            delta = gain + AT @ mask - loss
            delta[sel] = -np.inf
            if positions is not None:
                others = np.delete(used_pos, k)
                delta[np.isin(positions, others)] = -np.inf
            q = int(np.argmax(delta))
            if delta[q] > best[0]:
                best = (float(delta[q]), k, q)
        if best[1] is None:
            break
        _, k, q = best
        p = sel[k]
        views[A.indices[A.indptr[p] : A.indptr[p + 1]]] -= 1
        views[A.indices[A.indptr[q] : A.indptr[q + 1]]] += 1
        sel[k] = q
        value = float(w[views > 0].sum())
        improvements += 1
    return sorted(sel), {
        "rounds": rounds,
        "improvements": improvements,
        "value": value,
        "time_s": round(time.perf_counter() - t0, 4),
    }


def iterated_swap_search(
    A: sp.csc_matrix,
    weights: np.ndarray,
    start: list[int],
    positions: np.ndarray | None = None,
    time_limit: float = 5.0,
    seed: int = 0,
    kick: int = 2,
    patience: int = 40,
    fixed=(),
) -> tuple[list[int], dict]:
    """Iterated local search: swap search, then repeatedly replace ``kick`` random selected
    poses by random poses among the best single additions and search again; keep the best.
    Stops at the time limit or after ``patience`` restarts without improvement.
    Deterministic for a given seed (up to the time limit). fixed: columns that stay."""
    t0 = time.perf_counter()
    rng = np.random.default_rng(seed)
    A = sp.csc_matrix(A, dtype=np.float64)
    w = np.asarray(weights, dtype=np.float64)

    def value(sel):
        return float(w[np.asarray(A[:, sel].sum(axis=1)).ravel() > 0].sum())

    keep = {int(f) for f in fixed}
    best, _st = swap_local_search(A, w, start, positions, time_limit=time_limit, fixed=keep)
    best_v = value(best)
    gain0 = np.asarray(A.T @ w).ravel()
    pool = np.argsort(-gain0)[: max(50, 20 * len(best))]
    restarts = stale = 0
    while time.perf_counter() - t0 < time_limit and len(best) > 1 and stale < patience:
        restarts += 1
        stale += 1
        cur = list(best)
        free = [k for k, c in enumerate(cur) if c not in keep]
        if not free:
            break
        for k in rng.choice(free, size=min(kick, len(free)), replace=False):
            taken = set(cur)
            used = set() if positions is None else {int(positions[c]) for c in cur}
            cands = [int(q) for q in pool if q not in taken and (positions is None or int(positions[q]) not in used)]
            if cands:
                cur[k] = int(rng.choice(cands))
        remaining = time_limit - (time.perf_counter() - t0)
        if remaining <= 0:
            break
        cur, _ = swap_local_search(A, w, cur, positions, time_limit=remaining, fixed=keep)
        v = value(cur)
        if v > best_v + 1e-9:
            best, best_v = cur, v
            stale = 0
    return sorted(best), {"value": best_v, "restarts": restarts, "time_s": round(time.perf_counter() - t0, 4)}
