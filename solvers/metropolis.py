"""Metropolis sampling (the thesis's MS, spec section 9) and simulated annealing for max
coverage: both move by swapping one selected pose for an unselected one."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba as nb
import numpy as np
import scipy.sparse as sp
from typing_extensions import override

from cpo.core.errors import InputError
from cpo.models.spacing import near_positions

from .greedy import greedy_thesis
from .heuristics import MC_KINDS, Heuristic
from .registry import method


@nb.njit(cache=True)
def _swap_delta(indptr, indices, w, views, mark, p, q):
    """Change of covered weight when pose p is replaced by pose q (views: cameras per point)."""
    loss = 0.0
    for t in range(indptr[p], indptr[p + 1]):
        j = indices[t]
        mark[j] = 1
        if views[j] == 1:
            loss += w[j]
    gain = 0.0
    for t in range(indptr[q], indptr[q + 1]):
        j = indices[t]
        if views[j] - mark[j] == 0:
            gain += w[j]
    for t in range(indptr[p], indptr[p + 1]):
        mark[indices[t]] = 0
    return gain - loss


@nb.njit(cache=True)
def _apply(indptr, indices, views, p, delta):
    for t in range(indptr[p], indptr[p + 1]):
        views[indices[t]] += delta


@nb.njit(cache=True)
def _covered(w, views):
    s = 0.0
    for j in range(len(views)):
        if views[j] > 0:
            s += w[j]
    return s


@nb.njit(cache=True)
def _start_state(indptr, indices, w, start):
    """(views, mark, sel, in_sel, f) of the start selection: views (J,) per point, mark (J,)
    scratch, sel (n,) the selection, in_sel (P,) its indicator, f the covered weight."""
    views = np.zeros(len(w), np.int64)
    mark = np.zeros(len(w), np.int64)
    sel = start.copy()
    in_sel = np.zeros(len(indptr) - 1, np.bool_)
    for p in sel:
        in_sel[p] = True
        _apply(indptr, indices, views, p, 1)
    return views, mark, sel, in_sel, _covered(w, views)


@nb.njit(cache=True)
def _metropolis(indptr, indices, w, start, order, slots, u):
    views, mark, sel, in_sel, f = _start_state(indptr, indices, w, start)
    best = sel.copy()
    best_f = f
    accepted = 0
    for it in range(len(order)):
        q = order[it]
        if in_sel[q]:
            continue
        k = slots[it]
        p = sel[k]
        d = _swap_delta(indptr, indices, w, views, mark, p, q)
        f_new = f + d
        if d >= 0 or (f > 0 and u[it] < f_new / f):
            _apply(indptr, indices, views, p, -1)
            _apply(indptr, indices, views, q, 1)
            in_sel[p] = False
            in_sel[q] = True
            sel[k] = q
            f = f_new
            accepted += 1
            if f > best_f + 1e-12:
                best_f = f
                best = sel.copy()
    return best, best_f, accepted


def metropolis_sampling(A: sp.csc_matrix, weights: np.ndarray, n: int, positions: np.ndarray, seed: int = 0):
    """MS as in the thesis: n random poses at distinct positions; every other pose is tried
    once (random order) as a replacement for a random slot and accepted with probability
    min(1, f'/f), f = covered weight; the best accepted set is reported."""
    A = sp.csc_matrix(A)
    rng = np.random.default_rng(seed)
    P = A.shape[1]
    positions = np.asarray(positions)
    start_list: list[int] = []
    seen: set[int] = set()
    for p in rng.permutation(P):
        if int(positions[p]) not in seen:
            seen.add(int(positions[p]))
            start_list.append(int(p))
            if len(start_list) == n:
                break
    start = np.asarray(start_list, dtype=np.int64)
    order = rng.permutation(P).astype(np.int64)
    slots = rng.integers(0, len(start), size=P).astype(np.int64)
    u = rng.random(P)
    best, f, acc = _metropolis(
        A.indptr.astype(np.int64), A.indices.astype(np.int64), np.asarray(weights, np.float64), start, order, slots, u
    )
    return sorted(int(b) for b in best), {"accepted": int(acc), "value": float(f)}


@nb.njit(cache=True)
def _blocked(pos, count, nptr, nidx, p, q) -> bool:
    """Whether q may not replace p: another camera sits at q's position or at a position
    too close to it (``nptr``/``nidx``: the close positions' CSR)."""
    a = pos[q]
    if count[a] - (1 if pos[p] == a else 0) > 0:
        return True
    for i in range(nptr[a], nptr[a + 1]):
        r = nidx[i]
        if count[r] - (1 if pos[p] == r else 0) > 0:
            return True
    return False


@nb.njit(cache=True)
def _anneal_state(indptr, indices, w, start, pos, n_pos):
    views, mark, sel, in_sel, f = _start_state(indptr, indices, w, start)
    count = np.zeros(n_pos, np.int64)
    for s in sel:
        count[pos[s]] += 1
    return views, mark, sel, in_sel, count, f


@nb.njit(cache=True)
def _anneal(
    indptr, indices, w, views, mark, sel, in_sel, count, f, best, best_f, cand, slots, u, temp, ratio, pos, nptr, nidx
):
    """One chunk of proposals from the state (views, mark, sel, in_sel, count, f: changed in
    place; best: the best selection so far, replaced in place): (f, best_f, temperature)."""
    for it in range(len(cand)):
        q = cand[it]
        temp *= ratio
        if in_sel[q]:
            continue
        k = slots[it]
        p = sel[k]
        if _blocked(pos, count, nptr, nidx, p, q):
            continue
        d = _swap_delta(indptr, indices, w, views, mark, p, q)
        if d >= 0 or u[it] < math.exp(d / temp):
            _apply(indptr, indices, views, p, -1)
            _apply(indptr, indices, views, q, 1)
            in_sel[p] = False
            in_sel[q] = True
            count[pos[p]] -= 1
            count[pos[q]] += 1
            sel[k] = q
            f += d
            if f > best_f + 1e-12:
                best_f = f
                best[:] = sel
    return f, best_f, temp


def simulated_annealing(
    A: sp.csc_matrix,
    weights: np.ndarray,
    n: int,
    start: list[int],
    iterations: int = 200_000,
    t_start: float | None = None,
    t_end: float | None = None,
    seed: int = 0,
    positions: np.ndarray | None = None,
    near=None,
    deadline=None,
):
    """Simulated annealing from ``start`` with random swaps and a geometric temperature
    schedule from t_start (default: the mean point weight times 2) to t_end (1 % of it).
    positions: (P,) a swap never puts two cameras at one position (nor, with ``near``, at
    positions too close to each other; :func:`cpo.models.spacing.near_positions`). The
    proposals are drawn and tried in chunks of ANNEALING_CHUNK; ``deadline`` is looked at
    before each (then ``time_limit_hit`` in the stats, and ``iterations`` says how many ran)."""
    A = sp.csc_matrix(A)
    rng = np.random.default_rng(seed)
    w = np.asarray(weights, np.float64)
    scale = float(w[w > 0].mean()) if np.any(w > 0) else 1.0
    t0 = t_start if t_start is not None else 2.0 * scale
    t1 = t_end if t_end is not None else 0.01 * t0
    pos = np.arange(A.shape[1], dtype=np.int64) if positions is None else np.asarray(positions, np.int64)
    n_pos = int(pos.max(initial=-1)) + 1
    if near is None:
        nptr, nidx = np.zeros(n_pos + 1, np.int64), np.zeros(0, np.int64)
    else:
        nptr, nidx = near.indptr.astype(np.int64), near.indices.astype(np.int64)
        if len(nptr) < n_pos + 1:
            nptr = np.r_[nptr, np.full(n_pos + 1 - len(nptr), nptr[-1])]
    indptr, indices = A.indptr.astype(np.int64), A.indices.astype(np.int64)
    views, mark, sel, in_sel, count, f = _anneal_state(indptr, indices, w, np.asarray(start, np.int64), pos, n_pos)
    best, best_f = sel.copy(), f
    ratio, temp = (t1 / t0) ** (1.0 / max(iterations - 1, 1)), t0
    done, stats = 0, {}
    while done < iterations:
        if deadline is not None and deadline.expired():  # looked at between chunks: a work counter
            stats["time_limit_hit"] = True
            break
        m = min(ANNEALING_CHUNK, iterations - done)
        cand = rng.integers(0, A.shape[1], size=m).astype(np.int64)
        slots = rng.integers(0, n, size=m).astype(np.int64)
        u = rng.random(m)
        f, best_f, temp = _anneal(
            indptr, indices, w, views, mark, sel, in_sel, count, f, best, best_f, cand, slots, u, temp, ratio, pos,
            nptr, nidx,
        )  # fmt: skip
        done += m
    return sorted(int(b) for b in best), {"value": float(best_f), "iterations": done, **stats}


MAX_ANNEALING_ITERATIONS = 10**10  # 24 bytes of random draws each, drawn chunk by chunk
ANNEALING_CHUNK = 50_000  # proposals drawn and tried between two looks at the deadline


@dataclass(frozen=True)
class AnnealingOptions:
    """iterations: swap proposals; t_start, t_end: temperatures (None: from the start's gains)."""

    iterations: int = 200_000
    t_start: float | None = None
    t_end: float | None = None

    def __post_init__(self):
        if not 1 <= self.iterations <= MAX_ANNEALING_ITERATIONS:
            raise InputError(f"annealing: iterations must be 1..{MAX_ANNEALING_ITERATIONS:,}, got {self.iterations:,}")
        for key in ("t_start", "t_end"):
            v = getattr(self, key)
            if v is not None and not (math.isfinite(v) and v > 0):
                raise InputError(f"annealing: {key} must be a temperature > 0, got {v}")


@method
class Metropolis(Heuristic):
    """the thesis's Metropolis sampling (every pose tried once)"""

    name, models, stochastic, one_per_position = "metropolis", MC_KINDS, True, False

    @override
    def search(self, instance, spec, options, ctx):
        return metropolis_sampling(instance.visibility, instance.weights, spec.n, instance.position_of_pose, ctx.seed)


@method
class Annealing(Heuristic):
    """simulated annealing over swaps from greedy-position"""

    name, models, options, stochastic = "annealing", MC_KINDS, AnnealingOptions, True
    keeps_distance = True

    @override
    def search(self, instance, spec, options, ctx):
        A, w, n, pos = instance.visibility, instance.weights, spec.n, instance.position_of_pose
        near = near_positions(instance, spec.min_distance_m)
        start = greedy_thesis(A, w, n, pos, near=near)
        return simulated_annealing(
            A, w, n, start, options.iterations, options.t_start, options.t_end, ctx.seed, pos, near, ctx.deadline
        )
