"""The thesis's row-weighting local search for a fixed number of cameras (max coverage),
compiled with numba: RWLS (Gao, Weise and Li, EJOR 2015) adapted to n cameras.

Point weights start at 1 and every point left uncovered after a step gains 1, so that hard
points pull the search towards them. Each step removes the selected pose losing the least
weighted coverage (not tabu; the oldest on ties) and adds the best candidate seeing a random
uncovered point, preferring candidates whose neighbourhood changed since they were removed
(configuration checking); the last two added poses are tabu. The thesis's code ran 250
iterations (its paper says 500). Unicost set cover by RWLS is in
:mod:`cpo.solvers.rwls_set_cover`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba as nb
import numpy as np
import scipy.sparse as sp
from typing_extensions import override

from cpo.core.errors import InputError

from .greedy import greedy_thesis
from .heuristics import SC_KINDS, Heuristic, whole_budgets
from .registry import method


@nb.njit(cache=True)
def _rwls_state(cptr, cidx, J, P, w, start, seed, tabu_len):
    """RWLS's state from ``start``: its arrays and its scalars (f, uncovered points, best f);
    numba's random generator seeded with ``seed``."""
    np.random.seed(seed)
    pw = np.ones(J)
    views = np.zeros(J, np.int64)
    last_change = np.zeros(J, np.int64)
    removed_at = -np.ones(P, np.int64)
    added_at = np.zeros(P, np.int64)
    in_sel = np.zeros(P, np.bool_)
    sel = start.copy()
    for p in sel:
        in_sel[p] = True
        for t in range(cptr[p], cptr[p + 1]):
            views[cidx[t]] += 1
    tabu = -np.ones(tabu_len, np.int64)
    f = 0.0
    n_unc = 0
    for j in range(J):
        if views[j] > 0:
            f += w[j]
        else:
            n_unc += 1
    scalars = np.array([f, float(n_unc), f])
    return pw, views, last_change, removed_at, added_at, in_sel, sel, tabu, sel.copy(), scalars


@nb.njit(cache=True)
def _rwls_steps(cptr, cidx, rptr, ridx, w, state, first, last):
    """Steps ``first`` .. ``last`` of RWLS on ``state`` (changed in place); whether the
    cameras see every point (then no step is left to take)."""
    pw, views, last_change, removed_at, added_at, in_sel, sel, tabu, best, scalars = state
    J = len(rptr) - 1
    n = len(sel)
    tabu_len = len(tabu)
    f, n_unc, best_f = scalars[0], int(scalars[1]), scalars[2]
    unc = np.empty(J, np.int64)

    for step in range(first, last + 1):
        if n_unc == 0:
            break
        # remove the selected pose losing the least weighted coverage (not tabu; oldest on ties)
        k_best = -1
        loss_best = 1e300
        for k in range(n):
            p = sel[k]
            is_tabu = False
            for t in range(tabu_len):
                if tabu[t] == p:
                    is_tabu = True
            if is_tabu:
                continue
            loss = 0.0
            for t in range(cptr[p], cptr[p + 1]):
                if views[cidx[t]] == 1:
                    loss += pw[cidx[t]]
            if loss < loss_best or (loss == loss_best and k_best >= 0 and added_at[p] < added_at[sel[k_best]]):
                loss_best = loss
                k_best = k
        if k_best < 0:
            k_best = 0
        p = sel[k_best]
        for t in range(cptr[p], cptr[p + 1]):
            j = cidx[t]
            views[j] -= 1
            if views[j] == 0:
                last_change[j] = step
        in_sel[p] = False
        removed_at[p] = step
        # add the best candidate seeing a random uncovered point (configuration checking)
        n_unc = 0
        for j in range(J):
            if views[j] == 0:
                unc[n_unc] = j
                n_unc += 1
        j0 = unc[np.random.randint(0, n_unc)]
        q_best = -1
        s_best = -1.0
        q_any = -1
        s_any = -1.0
        for t in range(rptr[j0], rptr[j0 + 1]):
            q = ridx[t]
            if in_sel[q]:
                continue
            is_tabu = False
            for u in range(tabu_len):
                if tabu[u] == q:
                    is_tabu = True
            if is_tabu:
                continue
            score = 0.0
            changed = removed_at[q] < 0
            for tt in range(cptr[q], cptr[q + 1]):
                i = cidx[tt]
                if views[i] == 0:
                    score += pw[i]
                if last_change[i] > removed_at[q]:
                    changed = True
            if score > s_any:
                s_any = score
                q_any = q
            if changed and (score > s_best or (score == s_best and q_best >= 0 and added_at[q] < added_at[q_best])):
                s_best = score
                q_best = q
        q = q_best if q_best >= 0 else q_any
        if q < 0:
            q = p  # nothing else sees the point: put the pose back
        for t in range(cptr[q], cptr[q + 1]):
            j = cidx[t]
            if views[j] == 0:
                last_change[j] = step
            views[j] += 1
        in_sel[q] = True
        sel[k_best] = q
        added_at[q] = step
        for t in range(tabu_len - 1):
            tabu[t] = tabu[t + 1]
        tabu[tabu_len - 1] = q
        f = 0.0
        n_unc = 0
        for j in range(J):
            if views[j] == 0:
                pw[j] += 1.0
                n_unc += 1
            else:
                f += w[j]
        if f > best_f + 1e-12:
            best_f = f
            best[:] = sel
    scalars[0], scalars[1], scalars[2] = f, float(n_unc), best_f
    return n_unc == 0


def rwls_max_coverage(
    A: sp.csc_matrix,
    weights: np.ndarray,
    start: list[int],
    iterations: int = 250,
    seed: int = 0,
    tabu: int = 2,
    deadline=None,
):
    """The thesis's RWLS for a fixed number of cameras (250 iterations in its code, 500 in
    the paper), starting from ``start``; ``deadline`` looked at every RWLS_CHUNK steps."""
    A = sp.csc_matrix(A)
    R = A.tocsr()
    cptr, cidx = A.indptr.astype(np.int64), A.indices.astype(np.int64)
    rptr, ridx = R.indptr.astype(np.int64), R.indices.astype(np.int64)
    w = np.asarray(weights, np.float64)
    J, P = A.shape
    state = _rwls_state(cptr, cidx, J, P, w, np.asarray(start, np.int64), int(seed) % (2**31 - 1), int(tabu))
    done, stats = 0, {}
    while done < iterations:
        if deadline is not None and deadline.expired():  # looked at between chunks of steps
            stats["time_limit_hit"] = True
            break
        last = min(done + RWLS_CHUNK, int(iterations))
        finished = _rwls_steps(cptr, cidx, rptr, ridx, w, state, done + 1, last)
        done = last
        if finished:
            break
    stats["iterations"] = done if stats else int(iterations)  # the budget, unless the limit cut it
    return sorted(int(b) for b in state[8]), {"value": float(state[9][2]), **stats}


RWLS_CHUNK = 100  # steps between two looks at the deadline (each step scans the points and a row)


@dataclass(frozen=True)
class RwlsOptions:
    """iterations: steps of the fixed-n RWLS (the thesis's code: 250); tabu: length of the
    tabu list; target: set cover only, stop as soon as a cover of at most this many cameras
    is found; steps: set cover only, the work budget of RWLS's local-search steps (the
    time limit only caps it)."""

    iterations: int = 250
    tabu: int = 2
    target: int | None = None
    steps: int = 1_000_000

    def __post_init__(self):
        whole_budgets("rwls", iterations=self.iterations, tabu=self.tabu, steps=self.steps)
        if self.target is not None and self.target < 1:
            raise InputError(f"rwls: target must be a positive number of cameras, got {self.target}")


@method
class Rwls(Heuristic):
    """the thesis's fixed-n RWLS; unicost set cover: Gao et al.'s RWLS"""

    name, models, options, stochastic, one_per_position = "rwls", SC_KINDS, RwlsOptions, True, False

    @override
    def search(self, instance, spec, options, ctx):
        A, w, n = instance.visibility, instance.weights, spec.n
        return rwls_max_coverage(A, w, greedy_thesis(A, w, n), options.iterations, ctx.seed, options.tabu, ctx.deadline)
