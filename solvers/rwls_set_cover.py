"""Unicost set cover by row-weighting local search (RWLS; Gao, Weise and Li, EJOR 2015),
compiled with numba.

Start from a greedy cover without redundant columns. Whenever every row is covered, record
the cover and remove the column of best score; then, each step, remove the best non-tabu
selected column, add the best column (configuration checking first, oldest on ties)
covering a random uncovered row, and raise the weight of every uncovered row by one.
A column's score is the weight it would newly cover (positive, unselected) or newly leave
uncovered (negative, selected).
"""

from __future__ import annotations

import time
from typing import NamedTuple

import numba as nb
import numpy as np
import scipy.sparse as sp

# indices into State.ints
N_UNC, TABU, STEP, SIZE, BEST_SIZE = 0, 1, 2, 3, 4


class State(NamedTuple):
    """The search state, all arrays (numba takes a named tuple of arrays as one argument).

    cptr, cidx / rptr, ridx: CSC columns / CSR rows of the (J, P) matrix; w (J,): row
    weights; count (J,): selected columns covering each row; score (P,); in_s (P,):
    selected; conf (P,): configuration changed since the column left; stamp (P,): step of
    its last move; unc / unc_pos (J,): the uncovered rows as a list with positions; sel /
    sel_pos (P,): the selected columns as a list with positions; best (P,): the best cover;
    ints: N_UNC, TABU, STEP, SIZE, BEST_SIZE."""

    cptr: np.ndarray
    cidx: np.ndarray
    rptr: np.ndarray
    ridx: np.ndarray
    w: np.ndarray
    count: np.ndarray
    score: np.ndarray
    in_s: np.ndarray
    conf: np.ndarray
    stamp: np.ndarray
    unc: np.ndarray
    unc_pos: np.ndarray
    sel: np.ndarray
    sel_pos: np.ndarray
    best: np.ndarray
    ints: np.ndarray


def new_state(A: sp.csc_matrix) -> State:
    A = sp.csc_matrix(A)
    A.sort_indices()
    R = A.tocsr()
    J, P = A.shape
    return State(
        A.indptr.astype(np.int64),
        A.indices.astype(np.int64),
        R.indptr.astype(np.int64),
        R.indices.astype(np.int64),
        np.ones(J),
        np.zeros(J, np.int64),
        np.zeros(P),
        np.zeros(P, np.bool_),
        np.ones(P, np.bool_),
        np.zeros(P, np.int64),
        np.arange(J, dtype=np.int64),
        np.arange(J, dtype=np.int64),
        np.zeros(P, np.int64),
        -np.ones(P, np.int64),
        np.zeros(P, np.bool_),
        np.array([J, -1, 0, 0, P + 1], np.int64),
    )


@nb.njit(cache=True)
def _add(s, c):
    s.in_s[c] = True
    s.sel_pos[c] = s.ints[SIZE]
    s.sel[s.ints[SIZE]] = c
    s.ints[SIZE] += 1
    for t in range(s.cptr[c], s.cptr[c + 1]):
        r = s.cidx[t]
        s.count[r] += 1
        if s.count[r] == 1:
            for u in range(s.rptr[r], s.rptr[r + 1]):
                if s.ridx[u] != c:
                    s.score[s.ridx[u]] -= s.w[r]
            i = s.unc_pos[r]  # r leaves the uncovered list
            last = s.unc[s.ints[N_UNC] - 1]
            s.unc[i] = last
            s.unc_pos[last] = i
            s.unc_pos[r] = -1
            s.ints[N_UNC] -= 1
        elif s.count[r] == 2:
            for u in range(s.rptr[r], s.rptr[r + 1]):
                c2 = s.ridx[u]
                if c2 != c and s.in_s[c2]:
                    s.score[c2] += s.w[r]
                    break
        for u in range(s.rptr[r], s.rptr[r + 1]):
            s.conf[s.ridx[u]] = True
    sc = 0.0
    for t in range(s.cptr[c], s.cptr[c + 1]):
        if s.count[s.cidx[t]] == 1:
            sc -= s.w[s.cidx[t]]
    s.score[c] = sc


@nb.njit(cache=True)
def _remove(s, c):
    s.in_s[c] = False
    i = s.sel_pos[c]
    last = s.sel[s.ints[SIZE] - 1]
    s.sel[i] = last
    s.sel_pos[last] = i
    s.sel_pos[c] = -1
    s.ints[SIZE] -= 1
    for t in range(s.cptr[c], s.cptr[c + 1]):
        r = s.cidx[t]
        s.count[r] -= 1
        if s.count[r] == 0:
            for u in range(s.rptr[r], s.rptr[r + 1]):
                if s.ridx[u] != c:
                    s.score[s.ridx[u]] += s.w[r]
            s.unc[s.ints[N_UNC]] = r
            s.unc_pos[r] = s.ints[N_UNC]
            s.ints[N_UNC] += 1
        elif s.count[r] == 1:
            for u in range(s.rptr[r], s.rptr[r + 1]):
                c2 = s.ridx[u]
                if c2 != c and s.in_s[c2]:
                    s.score[c2] -= s.w[r]
                    break
        for u in range(s.rptr[r], s.rptr[r + 1]):
            s.conf[s.ridx[u]] = True
    sc = 0.0
    for t in range(s.cptr[c], s.cptr[c + 1]):
        if s.count[s.cidx[t]] == 0:
            sc += s.w[s.cidx[t]]
    s.score[c] = sc
    s.conf[c] = False


@nb.njit(cache=True)
def _greedy(s):
    """A greedy cover without redundant columns; False when some row has no column."""
    P = len(s.cptr) - 1
    for c in range(P):
        s.score[c] = s.cptr[c + 1] - s.cptr[c]
    while s.ints[N_UNC] > 0:
        best_c = -1
        best = 0.0
        for c in range(P):
            if not s.in_s[c] and s.score[c] > best:
                best = s.score[c]
                best_c = c
        if best_c < 0:
            return False
        _add(s, best_c)
    for c in range(P):
        if s.in_s[c] and s.score[c] == 0.0:
            _remove(s, c)
            s.conf[c] = True
    return True


@nb.njit(cache=True)
def _best_selected(s, tabu):
    cb = -1
    for i in range(s.ints[SIZE]):
        c = s.sel[i]
        if c != tabu and (
            cb < 0 or s.score[c] > s.score[cb] or (s.score[c] == s.score[cb] and s.stamp[c] < s.stamp[cb])
        ):
            cb = c
    return cb


@nb.njit(cache=True)
def _record(s):
    if s.ints[SIZE] < s.ints[BEST_SIZE]:
        s.ints[BEST_SIZE] = s.ints[SIZE]
        s.best[:] = s.in_s


@nb.njit(cache=True)
def _run(s, steps, target):
    """Continue the search for ``steps`` steps, or until a cover of ``target`` columns."""
    for _ in range(steps):
        s.ints[STEP] += 1
        step = s.ints[STEP]
        while s.ints[N_UNC] == 0:
            _record(s)
            if s.ints[BEST_SIZE] <= target:
                return
            _remove(s, _best_selected(s, -1))
        cb = _best_selected(s, s.ints[TABU])
        if cb >= 0:
            _remove(s, cb)
            s.stamp[cb] = step
        r = s.unc[np.random.randint(0, s.ints[N_UNC])]
        ca = -1
        for u in range(s.rptr[r], s.rptr[r + 1]):
            c = s.ridx[u]
            if s.conf[c] and (
                ca < 0 or s.score[c] > s.score[ca] or (s.score[c] == s.score[ca] and s.stamp[c] < s.stamp[ca])
            ):
                ca = c
        if ca < 0:
            for u in range(s.rptr[r], s.rptr[r + 1]):
                c = s.ridx[u]
                if ca < 0 or s.score[c] > s.score[ca] or (s.score[c] == s.score[ca] and s.stamp[c] < s.stamp[ca]):
                    ca = c
        _add(s, ca)
        s.stamp[ca] = step
        s.ints[TABU] = ca
        for i in range(s.ints[N_UNC]):
            rr = s.unc[i]
            s.w[rr] += 1.0
            for u in range(s.rptr[rr], s.rptr[rr + 1]):
                s.score[s.ridx[u]] += 1.0
    if s.ints[N_UNC] == 0:
        _record(s)


@nb.njit(cache=True)
def _seed(seed):
    np.random.seed(seed)


def rwls_set_cover(
    A: sp.csc_matrix,
    max_steps: int = 1_000_000,
    seed: int = 0,
    target: int | None = None,
    progress=None,
    deadline=None,
):
    """Unicost set cover of the (J, P) matrix by RWLS: ``max_steps`` local-search steps (a
    work budget: the same cover for a seed on any machine), stopping early once a cover of
    ``target`` columns is found. ``deadline`` (a :class:`cpo.core.timing.Deadline`) is only the
    caller's outer cap; stats["time_limit_hit"] says whether it stopped the steps. Returns
    (columns, stats); columns is empty when some row cannot be covered. progress: a
    :class:`cpo.core.progress.SolveProgress` told each new best size."""
    t0 = time.perf_counter()
    s = new_state(A)
    _seed(int(seed) % (2**31 - 1))
    if not _greedy(s):
        return [], {"size": None, "steps": 0, "time_limit_hit": False, "time_s": round(time.perf_counter() - t0, 4)}
    _record(s)
    greedy_size = int(s.ints[BEST_SIZE])
    history = [(0, greedy_size, round(time.perf_counter() - t0, 3))]  # (step, size, seconds)
    tgt = -1 if target is None else int(target)
    chunk, hit = 20_000, False  # steps between looks at the deadline (not a budget: results do not depend on it)
    while s.ints[STEP] < max_steps and s.ints[BEST_SIZE] > tgt:
        if deadline is not None and deadline.expired():
            hit = True
            break
        before = int(s.ints[BEST_SIZE])
        _run(s, int(min(chunk, max_steps - s.ints[STEP])), tgt)
        if s.ints[BEST_SIZE] < before:
            history.append((int(s.ints[STEP]), int(s.ints[BEST_SIZE]), round(time.perf_counter() - t0, 3)))
            if progress is not None:
                progress.update(incumbent=float(s.ints[BEST_SIZE]))
    cols = np.flatnonzero(s.best)
    return [int(c) for c in cols], {
        "size": len(cols),
        "greedy_size": greedy_size,
        "steps": int(s.ints[STEP]),
        "history": history,
        "time_limit_hit": hit,
        "time_s": round(time.perf_counter() - t0, 4),
    }
