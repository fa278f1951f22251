"""Cheap upper bounds for heuristic results: the LP relaxation of the compact model when it
is small enough, and the greedy certificate.

Greedy is within 1 - (1 - 1/n)^n of the optimum of any n poses (Nemhauser, Wolsey and
Fisher 1978; the position rule only lowers the optimum), so greedy / (1 - (1 - 1/n)^n)
bounds every selection of n poses. Bounds are cached per built instance (its cache key),
model and rule.
"""

from __future__ import annotations

import numpy as np

from cpo.models.problem import ModelSpec
from cpo.timing import Deadline

LP_BOUND_MAX_NNZ = 1_500_000
_cache: dict[tuple, dict] = {}


def greedy_certificate(instance, n: int) -> float:
    """Upper bound on the best coverage of any n poses, from the greedy's guarantee."""
    from .greedy import greedy_thesis

    sel = greedy_thesis(instance.visibility, instance.weights, n)
    ratio = 1.0 - (1.0 - 1.0 / n) ** n
    return instance.coverage(sel) / ratio


def lp_relaxation(instance, spec: ModelSpec, deadline: Deadline | None = None) -> float | None:
    """The optimum of the LP relaxation of ``spec`` on ``instance`` (after the exact
    reductions), or None when the instance has more than LP_BOUND_MAX_NNZ nonzeros, the
    deadline leaves no time, or the LP does not solve to optimality."""
    if instance.nnz > LP_BOUND_MAX_NNZ or (deadline is not None and deadline.expired()):
        return None
    import highspy

    from cpo.models.highs_model import to_highs
    from cpo.models.matrix import build_matrix
    from cpo.models.reductions import reduce_problem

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


def _key(instance, spec: ModelSpec):
    key = instance.meta.get("cache_key")
    if key is None:
        return None  # only built instances have a stable identity
    return (key, spec.kind, spec.n, spec.one_per_position, spec.cover_fraction, spec.cost_column)


def heuristic_bounds(instance, spec: ModelSpec, deadline: Deadline | None = None) -> dict[str, float | None]:
    """{"LP relaxation": ..., "greedy certificate": ...} for a max-coverage ``spec``."""
    key = _key(instance, spec)
    if key in _cache:
        return dict(_cache[key])
    out = {
        "greedy certificate": greedy_certificate(instance, spec.n),
        "LP relaxation": lp_relaxation(instance, spec, deadline),
    }
    if key is not None and out["LP relaxation"] is not None:
        _cache[key] = out
    return dict(out)


def set_cover_bounds(instance, spec: ModelSpec, deadline: Deadline | None = None) -> dict[str, float | None]:
    """{"LP relaxation": ...} for a set-cover ``spec`` (the settle step rounds it up)."""
    key = _key(instance, spec)
    if key in _cache:
        return dict(_cache[key])
    out = {"LP relaxation": lp_relaxation(instance, spec, deadline)}
    if key is not None and out["LP relaxation"] is not None:
        _cache[key] = out
    return dict(out)
