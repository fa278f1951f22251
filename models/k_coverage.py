"""k-coverage (Pyomo): value each point by how many selected cameras see it, with a
non-decreasing f (Bogaerts et al. 2019: e.g. f(1) = 1, f(2) = 1.5 rewards a second view
for stereo), as a MIP:

    max  sum_j w_j sum_k (f(k) - f(k-1)) y_jk
    s.t. sum_k y_jk <= sum_{p sees j} x_p   for every point j
         sum_p x_p = n (or <= n), one orientation per position, budget
         x binary, 0 <= y_jk <= 1

When the marginal values f(k) - f(k-1) do not increase (f concave), an optimum fills y_j1,
y_j2, ... in order, so sum_k (...) y_jk = f(number of views). Otherwise (e.g. "seen by >= 2
cameras", f = (0, 1)) the y are binary with y_jk <= y_j(k-1), which forces that order.
"""

from __future__ import annotations

from .problem import Model
from .pyomo_common import base_model, covering_poses, side_constraints
from .reductions import Reduced


def build(red: Reduced, spec: Model):
    import pyomo.environ as pyo

    marg = [float(v) for v in spec.marginal_values]
    m = base_model(red, spec.kind)
    m.K = pyo.RangeSet(0, len(marg) - 1)
    m.y = pyo.Var(m.J, m.K, bounds=(0, 1), within=pyo.UnitInterval if spec.concave else pyo.Binary)
    cover = covering_poses(red)
    m.views = pyo.Constraint(m.J, rule=lambda m, j: sum(m.y[j, k] for k in m.K) <= sum(m.x[int(p)] for p in cover[j]))
    if not spec.concave:
        m.view_order = pyo.Constraint(
            m.J, pyo.RangeSet(1, len(marg) - 1), rule=lambda m, j, k: m.y[j, k] <= m.y[j, k - 1]
        )
    side_constraints(m, red, spec, cardinality=True)
    m.objective = pyo.Objective(
        expr=sum(float(red.weights[j]) * marg[k] * m.y[j, k] for j in m.J for k in m.K), sense=pyo.maximize
    )
    return m
