"""Set cover (Pyomo): the cheapest set of poses that sees every coverable point, or a share
of the point weight (partial cover).

    min  sum_p cost_p x_p
    s.t. sum_{p sees j} x_p >= 1            for every coverable point j     (full cover)
      or c_j <= sum_{p sees j} x_p,  sum_j w_j c_j >= fraction * W        (partial cover)
         one orientation per position and a budget, when asked for

Points no pose sees are reported by the reductions, never silently dropped: a full cover
covers every coverable point; a partial cover counts the total weight W of all points, so
it is infeasible when the coverable weight is below the share asked for.
"""

from __future__ import annotations

from .problem import Model
from .pyomo_common import base_model, covering_poses, side_constraints
from .reductions import Reduced


def build(red: Reduced, spec: Model):
    import pyomo.environ as pyo

    m = base_model(red, spec.kind)
    cover = covering_poses(red)
    if spec.p >= 1.0:
        m.cover = pyo.Constraint(m.J, rule=lambda m, j: sum(m.x[int(p)] for p in cover[j]) >= 1)
    else:
        m.c = pyo.Var(m.J, bounds=(0, 1))
        m.cover = pyo.Constraint(m.J, rule=lambda m, j: m.c[j] <= sum(m.x[int(p)] for p in cover[j]))
        need = spec.p * red.total_weight
        m.fraction = pyo.Constraint(expr=sum(float(red.weights[j]) * m.c[j] for j in m.J) >= need)
    side_constraints(m, red, spec, cardinality=False)
    m.objective = pyo.Objective(expr=sum(float(red.costs[p]) * m.x[p] for p in m.P), sense=pyo.minimize)
    return m
