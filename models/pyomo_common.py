"""Pieces shared by the Pyomo formulations: index sets, the pose variables and the side
constraints (one camera per position, budget, cardinality)."""

from __future__ import annotations

import numpy as np

from .problem import Model
from .reductions import Reduced
from .spacing import spacing_rows


def base_model(red: Reduced, name: str):
    """A ConcreteModel with sets P (reduced poses), J (reduced points) and binary x[p]."""
    import pyomo.environ as pyo

    m = pyo.ConcreteModel(name=name)
    m.P = pyo.RangeSet(0, red.n_poses - 1)
    m.J = pyo.RangeSet(0, red.n_points - 1)
    m.x = pyo.Var(m.P, domain=pyo.Binary)
    return m


def covering_poses(red: Reduced) -> list[np.ndarray]:
    """For each reduced point j, the reduced poses that see it."""
    R = red.A.tocsr()
    return [R.indices[R.indptr[j] : R.indptr[j + 1]] for j in range(R.shape[0])]


def side_constraints(m, red: Reduced, spec: Model, cardinality: bool) -> None:
    import pyomo.environ as pyo

    if cardinality:
        total = sum(m.x[p] for p in m.P)
        m.cardinality = pyo.Constraint(expr=(total == spec.n) if spec.exact_n else (total <= spec.n))
    if spec.one_per_position:
        uniq, inv, counts = np.unique(red.positions, return_inverse=True, return_counts=True)
        groups = [np.flatnonzero(inv == g) for g in np.flatnonzero(counts > 1)] if len(uniq) else []
        m.POS = pyo.RangeSet(0, len(groups) - 1) if groups else pyo.Set(initialize=[])
        m.one_per_position = pyo.Constraint(m.POS, rule=lambda m, g: sum(m.x[int(p)] for p in groups[g]) <= 1)
    pairs = spacing_rows(red.near, red.positions)
    if pairs.shape[0]:
        rows = [pairs.indices[pairs.indptr[k] : pairs.indptr[k + 1]] for k in range(pairs.shape[0])]
        m.CLOSE = pyo.RangeSet(0, len(rows) - 1)
        m.min_distance = pyo.Constraint(m.CLOSE, rule=lambda m, k: sum(m.x[int(p)] for p in rows[k]) <= 1)
    if spec.budget is not None:
        m.budget = pyo.Constraint(expr=sum(float(red.costs[p]) * m.x[p] for p in m.P) <= spec.budget)
