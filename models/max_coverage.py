"""Max coverage, compact form (Pyomo): choose n poses to maximize the weight of the points seen.

    max  sum_j w_j c_j
    s.t. c_j <= sum_{p sees j} x_p      for every point j
         sum_p x_p = n  (or <= n)
         sum_{p at position i} x_p <= 1  (one orientation per position, switchable)
         sum_p cost_p x_p <= budget      (optional)
         x binary, 0 <= c <= 1

c may be continuous: at an optimum with integral x, c_j = min(1, sum x) is integral.
"""

from __future__ import annotations

from .problem import Model
from .pyomo_common import base_model, covering_poses, side_constraints
from .reductions import Reduced


def build(red: Reduced, spec: Model):
    import pyomo.environ as pyo

    m = base_model(red, spec.kind)
    m.c = pyo.Var(m.J, bounds=(0, 1))
    cover = covering_poses(red)
    m.cover = pyo.Constraint(m.J, rule=lambda m, j: m.c[j] <= sum(m.x[int(p)] for p in cover[j]))
    side_constraints(m, red, spec, cardinality=True)
    m.objective = pyo.Objective(expr=sum(float(red.weights[j]) * m.c[j] for j in m.J), sense=pyo.maximize)
    return m
