"""Swap local search for max coverage and k-coverage: starting from a selection (greedy by
default), repeatedly make the best exchange of one selected pose for one unselected pose,
until no exchange improves the objective sum_j w_j f(v_j) (v_j: selected poses seeing point
j; max coverage: f = [v > 0]).

With the marginal values m(k) = f(k + 1) - f(k) (0 beyond the last), a whole neighbourhood
(every selected p against every candidate q) costs n + 1 sparse matrix-vector products:
  adding q gains A^T (w m(v)), and
  removing p first loses sum over p's points of w_j m(v_j - 1) and changes the gain of q on
  p's points by w_j (m(v_j - 1) - m(v_j))  (A^T of that, masked to p's points).
For max coverage that is the weight q sees uncovered, plus the points only p covered.
Any monotone f works (submodular or not): the deltas are exact.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from typing_extensions import override

from cpo.core.errors import InputError
from cpo.core.timing import Deadline
from cpo.models.objective import Objective
from cpo.models.spacing import near_of, near_positions

from .greedy import greedy_max_coverage
from .heuristics import KC_KINDS, Heuristic, refuse_seconds, search_ranks, whole_budgets
from .registry import method
from .settle import trivial_bound

# Work budgets of the iterated swap search (restarts, never seconds), chosen from
# measurements (README, "Work budgets"): a restart is one kick and one swap search.
ILS_RESTARTS = 200
ILS_PATIENCE = 40


def _marginal_table(marginals) -> np.ndarray:
    """m(k) for k = 0 .. K (m(K) = 0): max coverage when ``marginals`` is None."""
    m = np.asarray((1.0,) if marginals is None else marginals, dtype=np.float64)
    return np.concatenate([m, [0.0]])


def objective(A: sp.csc_matrix, w: np.ndarray, sel, marginals=None) -> float:
    """sum_j w_j f(v_j) of the columns ``sel`` (max coverage when ``marginals`` is None)."""
    return Objective.of_marginals(marginals).value(A, w, sel)


def _at_ceiling(value: float, ceiling: float | None) -> bool:
    return ceiling is not None and value >= ceiling - 1e-9 * max(1.0, abs(ceiling))


def swap_local_search(
    A: sp.csc_matrix,
    weights: np.ndarray,
    start: list[int],
    positions: np.ndarray | None = None,
    deadline: Deadline | None = None,
    max_rounds: int = 10_000,
    fixed=(),
    marginals=None,
    near=None,
    ceiling: float | None = None,
    on_best=None,
) -> tuple[list[int], dict]:
    """Best-improvement 1-swap local search. Returns (selection, stats).

    A: (J, P) point x pose; weights: (J,); start: initial columns; positions: forbid two
    selected poses at one position (None: no such rule); fixed: columns never swapped out;
    marginals: k-coverage m(0), m(1), ... = f(1) - f(0), f(2) - f(1), ... (None: max
    coverage); near: positions too close to both hold a camera (with ``positions``);
    ceiling: a value no selection exceeds (a valid upper bound): the search stops when it
    reaches it (stats["stopped"] "reached the bound"); on_best: called with each better
    value (progress lines). The search is bounded by work: at
    most ``max_rounds`` exchanges (it usually ends at a local optimum long before).
    ``deadline`` is the caller's outer cap only: when it stops the search,
    stats["time_limit_hit"] is True (and only then may the result depend on the machine's
    speed)."""
    t0 = time.perf_counter()
    A = sp.csc_matrix(A, dtype=np.float64)
    AT = A.T.tocsr()
    w = np.asarray(weights, dtype=np.float64)
    m = _marginal_table(marginals)
    top = len(m) - 1
    sel = list(dict.fromkeys(int(s) for s in start))
    keep = {int(f) for f in fixed}
    views = np.asarray(A[:, sel].sum(axis=1)).ravel().astype(np.int64) if sel else np.zeros(A.shape[0], np.int64)
    value = objective(A, w, sel, marginals)
    rounds = improvements = 0
    stopped = "local optimum"
    while True:
        if _at_ceiling(value, ceiling):
            stopped = "reached the bound"
            break
        if rounds >= max_rounds:
            stopped = "round budget"
            break
        if deadline is not None and deadline.expired():
            stopped = "time limit"
            break
        rounds += 1
        best, cut = _best_swap(A, AT, w, m[np.minimum(views, top)], m[np.clip(views - 1, 0, top)], sel, keep,
                               positions, near, deadline)  # fmt: skip
        if cut:
            stopped = "time limit"
        if best[1] is None or cut:  # none better, or the round was cut (nothing swapped)
            break
        _, k, q = best
        p = sel[k]
        views[A.indices[A.indptr[p] : A.indptr[p + 1]]] -= 1
        views[A.indices[A.indptr[q] : A.indptr[q + 1]]] += 1
        sel[k] = q
        value = objective(A, w, sel, marginals)
        improvements += 1
        if on_best is not None:
            on_best(value)
    return sorted(sel), {
        "rounds": rounds,
        "improvements": improvements,
        "value": value,
        "stopped": stopped,
        "time_limit_hit": stopped == "time limit",
        "time_s": round(time.perf_counter() - t0, 4),
    }


def _best_swap(A, AT, w, m_now, m_before, sel, keep, positions, near, deadline) -> tuple[tuple, bool]:
    """One round of the swap search: the best exchange (gain, slot k, new pose q) of a
    selected pose for another (gain None-slot when none improves by more than 1e-9), and
    whether the deadline cut the round. m_now, m_before: (J,) m(v_j) and m(v_j - 1)."""
    now = w * m_now  # w_j m(v_j)
    before = w * m_before  # w_j m(v_j - 1), used on points some p sees
    gain = AT @ now  # (P,)
    corr = before - now
    best = (1e-9, None, None)
    used_pos = None if positions is None else positions[np.asarray(sel, dtype=np.int64)]
    for k, p in enumerate(sel):
        if p in keep:
            continue
        if deadline is not None and deadline.expired():  # a round of a large instance takes seconds
            return best, True
        col = A.indices[A.indptr[p] : A.indptr[p + 1]]
        loss = float(before[col].sum())
        mask = np.zeros(A.shape[0])
        mask[col] = corr[col]
        delta = gain + AT @ mask - loss
        delta[sel] = -np.inf
        if positions is not None:
            others = np.delete(used_pos, k)
            delta[np.isin(positions, np.r_[others, near_of(near, others)])] = -np.inf
        q = int(np.argmax(delta))
        if delta[q] > best[0]:
            best = (float(delta[q]), k, q)
    return best, False


def _kick(cur: list[int], free: list[int], kick: int, pool, positions, near, rng) -> None:
    """Replace (in place) ``kick`` random free slots of ``cur`` by random poses of ``pool``
    (the best single additions) that are not selected and keep the position rules."""
    for k in rng.choice(free, size=min(kick, len(free)), replace=False):
        taken = set(cur)
        used = set()
        if positions is not None:
            at = [int(positions[c]) for c in cur]
            used = {*at, *(int(q) for q in near_of(near, at))}
        cands = [int(q) for q in pool if q not in taken and (positions is None or int(positions[q]) not in used)]
        if cands:
            cur[k] = int(rng.choice(cands))


def iterated_swap_search(
    A: sp.csc_matrix,
    weights: np.ndarray,
    start: list[int],
    positions: np.ndarray | None = None,
    restarts: int = ILS_RESTARTS,
    seed: int = 0,
    kick: int = 2,
    patience: int = ILS_PATIENCE,
    fixed=(),
    marginals=None,
    deadline: Deadline | None = None,
    near=None,
    ceiling: float | None = None,
    on_best=None,
) -> tuple[list[int], dict]:
    """Iterated local search: swap search, then repeatedly replace ``kick`` random selected
    poses by random poses among the best single additions and search again; keep the best.
    A work budget: at most ``restarts`` restarts, and it stops after ``patience`` restarts
    without improvement, so the result is the same for a given seed on any machine.
    ``deadline`` is only the caller's outer cap (stats["time_limit_hit"] says whether it
    stopped the search). fixed: columns that stay; marginals: k-coverage; ceiling: stop on
    reaching this upper bound; on_best: called with the best value after each restart (see
    :func:`swap_local_search`)."""
    t0 = time.perf_counter()
    rng = np.random.default_rng(seed)
    A = sp.csc_matrix(A, dtype=np.float64)
    w = np.asarray(weights, dtype=np.float64)

    def value(sel):
        return objective(A, w, sel, marginals)

    keep = {int(f) for f in fixed}
    kw = {"fixed": keep, "marginals": marginals, "deadline": deadline, "near": near, "ceiling": ceiling}
    kw["on_best"] = on_best
    best, st = swap_local_search(A, w, start, positions, **kw)
    hit = st["time_limit_hit"]
    best_v = value(best)
    gain0 = np.asarray(A.T @ w).ravel()
    pool = np.argsort(-gain0)[: max(50, 20 * len(best))]
    done = stale = 0
    stopped = "time limit" if hit else "one camera: nothing to kick"
    while len(best) > 1:
        if _at_ceiling(best_v, ceiling):
            stopped = "reached the bound"
            break
        if done >= restarts:
            stopped = "restart budget"
            break
        if stale >= patience:
            stopped = "patience"
            break
        if hit or (deadline is not None and deadline.expired()):
            hit, stopped = True, "time limit"
            break
        cur = list(best)
        free = [k for k, c in enumerate(cur) if c not in keep]
        if not free:
            stopped = "every camera fixed"
            break
        done += 1
        stale += 1
        _kick(cur, free, kick, pool, positions, near, rng)
        cur, st = swap_local_search(A, w, cur, positions, **kw)
        if st["time_limit_hit"]:
            hit, stopped = True, "time limit"
            break  # a search cut short is not compared: the result stays the last complete one
        v = value(cur)
        if v > best_v + 1e-9:
            best, best_v = cur, v
            stale = 0
        if on_best is not None:
            on_best(best_v)  # after each restart, better or not: the progress line moves
    return sorted(best), {
        "value": best_v,
        "restarts": done,
        "stopped": stopped,
        "time_limit_hit": hit,
        "time_s": round(time.perf_counter() - t0, 4),
    }


@dataclass(frozen=True)
class SwapOptions:
    """start: pose ids to start from (default: lazy greedy); fixed: pose ids that stay (the
    designer's locked cameras); restarts: the work budget of the iterated search (ils: kicks,
    each followed by a swap search); kick: poses replaced per restart (ils); patience:
    restarts without improvement before it stops (ils). The swap search itself runs to a
    local optimum. No budget is in seconds: the call's time limit only caps them."""

    start: tuple[int, ...] | None = None
    fixed: tuple[int, ...] = ()
    restarts: int = ILS_RESTARTS
    kick: int = 2
    patience: int = ILS_PATIENCE
    time: float | None = None  # refused: the budget is restarts (kept to say so clearly)

    def __post_init__(self):
        refuse_seconds("ils", self.time, "restarts=N, patience=N")
        whole_budgets("ils", restarts=self.restarts, kick=self.kick, patience=self.patience)


def _swap_start(instance, spec, options) -> tuple[list[int], list[int], object]:
    """(fixed poses, the start: the given poses completed by lazy greedy, the mounts too
    close to each other under the model's minimum distance)."""
    fixed = [int(p) for p in options.fixed]
    start = list(options.start) if options.start is not None else []
    for key, ids in (("fixed", fixed), ("start", start)):
        bad = sorted({int(p) for p in ids if not 0 <= int(p) < instance.n_poses})
        if bad:
            raise InputError(
                f"{key}: pose ids {', '.join(map(str, bad[:5]))}{' ...' if len(bad) > 5 else ''} are not poses of "
                f"this instance (0 to {instance.n_poses - 1})"
            )
    if spec.n is not None and len(set(fixed)) > spec.n:
        raise InputError(f"fixed: {len(set(fixed))} poses fixed, more than the model's n = {spec.n} cameras")
    initial = list(dict.fromkeys(fixed + start))
    A, w, pos = instance.visibility, instance.weights, instance.position_of_pose
    near = near_positions(instance, spec.min_distance_m)
    start = greedy_max_coverage(A, w, spec.n, pos, view_marginals=search_ranks(spec)[0], initial=initial, near=near)
    return fixed, start, near


@method
class LocalSearch(Heuristic):
    """best-improvement swap search from lazy greedy"""

    name, models, options = "local-search", KC_KINDS, SwapOptions
    keeps_distance = True

    @override
    def search(self, instance, spec, options, ctx):
        fixed, start, near = _swap_start(instance, spec, options)
        A, w, pos = instance.visibility, instance.weights, instance.position_of_pose
        marginals = search_ranks(spec)[1]
        return swap_local_search(
            A,
            w,
            start,
            pos,
            deadline=ctx.deadline,
            fixed=fixed,
            marginals=marginals,
            near=near,
            ceiling=trivial_bound(instance, spec),
        )


@method
class Ils(Heuristic):
    """iterated swap search with random kicks from lazy greedy"""

    name, models, options, stochastic = "ils", KC_KINDS, SwapOptions, True
    keeps_distance = True

    @override
    def search(self, instance, spec, options, ctx):
        fixed, start, near = _swap_start(instance, spec, options)
        return iterated_swap_search(
            instance.visibility,
            instance.weights,
            start,
            instance.position_of_pose,
            restarts=options.restarts,
            deadline=ctx.deadline,
            seed=ctx.seed,
            kick=options.kick,
            patience=options.patience,
            fixed=fixed,
            marginals=search_ranks(spec)[1],
            near=near,
            ceiling=trivial_bound(instance, spec),
        )
