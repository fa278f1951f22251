"""Cheap upper bounds for heuristic results: the LP relaxation of the compact model when it
is small enough, else a Lagrangian (LP dual) bound by subgradient steps and, for k-coverage
with a concave f, the LP by cutting planes (:mod:`cpo.solvers.concave_lp`), and the greedy
certificate.

Greedy is within 1 - (1 - 1/n)^n of the optimum of any n poses (Nemhauser, Wolsey and
Fisher 1978; the position rule only lowers the optimum), so greedy / (1 - (1 - 1/n)^n)
bounds every selection of n poses. Bounds are cached per built instance (its cache key),
model and rule.
"""

from __future__ import annotations

import numpy as np

from cpo.core.quality import Quality, greedy_marginals
from cpo.core.timing import Deadline
from cpo.models.highs_model import to_highs
from cpo.models.matrix import build_matrix
from cpo.models.objective import objective_value
from cpo.models.problem import Model
from cpo.models.reductions import reduce_problem

from .concave_lp import applies as concave_applies
from .concave_lp import concave_prices
from .greedy import greedy_thesis

LP_BOUND_MAX_NNZ = 1_500_000
# Subgradient steps of the Lagrangian bound of a heuristic result: a work budget (never
# seconds), so that the same result carries the same bound on any machine.
LAGRANGIAN_ITERATIONS = 400
_cache: dict[tuple, dict] = {}


def greedy_certificate(instance, n: int, spec: Model | None = None, sel=None) -> float | None:
    """Upper bound on the best objective of any n poses, from the greedy's guarantee: max
    coverage, or k-coverage with a concave f (monotone submodular); None for a non-concave
    f, where greedy has no guarantee. sel: the greedy's picks when already made."""

    ratio = 1.0 - (1.0 - 1.0 / n) ** n
    if spec is not None and spec.counts_views:
        if not spec.concave:
            return None

        if sel is None:
            sel = greedy_thesis(instance.visibility, instance.weights, n, view_marginals=spec.marginal_values)
        return objective_value(instance, spec, sel) / ratio
    if sel is None:
        sel = greedy_thesis(instance.visibility, instance.weights, n)
    return instance.coverage(sel) / ratio


def lp_relaxation(instance, spec: Model, deadline: Deadline | None = None) -> float | None:
    """The optimum of the LP relaxation of ``spec`` on ``instance`` (after the exact
    reductions), or None when the instance has more than LP_BOUND_MAX_NNZ nonzeros, the
    deadline leaves no time, or the LP does not solve to optimality."""
    if instance.nnz > LP_BOUND_MAX_NNZ or (deadline is not None and deadline.expired()):
        return None
    import highspy

    mm = build_matrix(reduce_problem(instance, spec), spec)
    h = to_highs(mm)
    h.changeColsIntegrality(
        mm.n_vars, np.arange(mm.n_vars, dtype=np.int32), np.full(mm.n_vars, highspy.HighsVarType.kContinuous)
    )
    left = None if deadline is None else deadline.remaining()
    if left is not None:
        h.setOptionValue("time_limit", float(max(left, 0.01)))
    h.run()
    if h.getModelStatus() != highspy.HighsModelStatus.kOptimal:
        return None
    return float(h.getInfo().objective_function_value)


def lagrangian_bound(
    A, weights, marginals, n: int, start, iterations: int = LAGRANGIAN_ITERATIONS, deadline: Deadline | None = None
) -> tuple[float, dict]:
    """An upper bound on sum_j w_j f(views_j) over any n columns of A (J, P), from the LP
    dual: for multipliers pi >= 0 (J,) on the rows "views_j <= sum_p a_jp x_p",

        UB(pi) = sum_j sum_k max(0, w_j m_k - pi_j) + (sum of the n largest of A^T pi)

    bounds the LP relaxation of the k-coverage (max coverage: m = (1,)) model, hence every
    selection; one camera per position and "at most n" only lower the optimum. A
    non-concave f is bounded through its least concave majorant (>= f). pi starts at the
    marginal value of one more view under ``start`` (the submodular "value plus the n best
    gains" bound) and is improved by projected subgradient steps (Polyak steps towards the
    start's value), at most ``iterations`` of them; ``deadline`` is only the caller's outer
    cap (stats["time_limit_hit"]: it stopped the steps; every step's value is a valid bound,
    so the bound stays valid, only weaker). Returns (bound, stats)."""
    import time

    import scipy.sparse as sp

    t0 = time.perf_counter()
    q = Quality(tuple(float(v) for v in (marginals if marginals is not None else (1.0,))))
    m = np.asarray(q.concave_majorant().marginals, dtype=np.float64)
    K = len(m)
    A = sp.csc_matrix(A, dtype=np.float64)
    AT = A.T.tocsr()
    w = np.asarray(weights, dtype=np.float64)
    n = min(int(n), A.shape[1])
    sel = list(start)
    views = np.asarray(A[:, sel].sum(axis=1)).ravel().astype(np.int64) if sel else np.zeros(A.shape[0], np.int64)
    low = float((w * q.concave_majorant().value(views)).sum())  # the start's value under the majorant
    C = w[:, None] * m[None, :]  # (J, K)
    pi = w * np.concatenate([m, [0.0]])[np.minimum(views, K)]

    def evaluate(pi):
        g = AT @ pi
        top = np.argpartition(-g, n - 1)[:n] if n < len(g) else np.arange(len(g))
        value = float(np.maximum(C - pi[:, None], 0.0).sum() + g[top].sum())
        sub = np.asarray(A[:, top].sum(axis=1)).ravel() - (pi[:, None] < C).sum(axis=1)
        return value, sub

    best, theta, stale, it, hit = np.inf, 1.0, 0, 0, False
    while it < iterations:
        if deadline is not None and deadline.expired() and np.isfinite(best):
            hit = True
            break
        it += 1
        value, sub = evaluate(pi)
        if value < best - 1e-9 * max(1.0, abs(best) if np.isfinite(best) else 1.0):
            best, stale = value, 0
        else:
            stale += 1
            if stale >= 10:
                theta, stale = theta / 2, 0
        norm = float(sub @ sub)
        if norm == 0 or best <= low + 1e-9 or theta < 1e-6:
            break
        pi = np.maximum(pi - theta * max(value - low, 1e-9) / norm * sub, 0.0)
    if not np.isfinite(best):
        best = evaluate(pi)[0]
    return best, {
        "iterations": it,
        "time_limit_hit": hit,
        "time_s": round(time.perf_counter() - t0, 4),
        "majorant": not q.submodular,
    }


def _key(instance, spec: Model):
    key = instance.meta.get("cache_key")
    if key is None:
        return None  # only built instances have a stable identity
    return (key, spec)  # a model is a frozen, hashable value


def heuristic_bounds(instance, spec: Model, deadline: Deadline | None = None) -> dict[str, float | None]:
    """{"LP relaxation": ..., "greedy certificate": ...} (and, where the LP is too large,
    "Lagrangian (LP dual)" after LAGRANGIAN_ITERATIONS subgradient steps, and for a concave f
    "LP (cutting planes)") for a max-coverage or k-coverage ``spec``. The key "time_limit_cut"
    is present (True) when the whole call's deadline stopped a bound's computation (such a
    bound is valid but not cached)."""
    key = _key(instance, spec)
    if key in _cache:
        return dict(_cache[key])

    A, w = instance.visibility, instance.weights
    start = greedy_thesis(A, w, spec.n, view_marginals=greedy_marginals(spec))  # one greedy for both bounds
    out = {
        "greedy certificate": greedy_certificate(instance, spec.n, spec, start),
        "LP relaxation": lp_relaxation(instance, spec, deadline),
    }
    cut = out["LP relaxation"] is None and deadline is not None and deadline.expired()
    if out["LP relaxation"] is None and spec.budget is None and spec.cost_column is None:
        marg = spec.view_marginals
        out["Lagrangian (LP dual)"], st = lagrangian_bound(A, w, marg, spec.n, start, deadline=deadline)
        cut = cut or st["time_limit_hit"]
    if out["LP relaxation"] is None and concave_applies(spec) and not cut:
        # the crane (600 poses, 4.7 M nonzeros): 44,795.6 in 212 rounds against the
        # subgradient steps' 44,845 (the swap search's design: 44,748)
        red = reduce_problem(instance, spec)
        prices = concave_prices(red, spec, list(red.from_original(start)), deadline=deadline)
        if prices.value is not None:
            out["LP (cutting planes)"] = prices.value
        cut = prices.stopped == "time limit"
    if cut:
        return out | {"time_limit_cut": True}
    if key is not None and any(out.get(k) is not None for k in ("LP relaxation", "Lagrangian (LP dual)")):
        _cache[key] = out
    return dict(out)


def set_cover_bounds(instance, spec: Model, deadline: Deadline | None = None) -> dict[str, float | None]:
    """{"LP relaxation": ...} for a set-cover ``spec`` (the settle step rounds it up)."""
    key = _key(instance, spec)
    if key in _cache:
        return dict(_cache[key])
    out = {"LP relaxation": lp_relaxation(instance, spec, deadline)}
    if key is not None and out["LP relaxation"] is not None:
        _cache[key] = out
    return dict(out)
