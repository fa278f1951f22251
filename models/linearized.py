"""Max coverage in the thesis's linearized-product form (Pyomo; thesis eqs 3.5-3.12, spec
section 8): a binary v_jp = c_j * x_p for every (point, pose) pair, linearized by

    v_jp <= x_p,   v_jp <= c_j,   v_jp >= c_j + x_p - 1,
    sum_p g_jp v_jp >= c_j  (point j counts only if a selected pose sees it),

with c binary, sum x = n and one orientation per position. It is equivalent to the compact
form but J * P times larger with a weak LP bound; the product variables must be binary.
Meant for small instances and to show the equivalence. ``Model.products = "seen"``
keeps only the products with g_jp = 1 (nnz of them instead of J * P): the others have
coefficient 0 in every cover row, so the optimum is the same and the model far smaller.
"""

from __future__ import annotations

import numpy as np

from cpo.core.errors import InputError

from .problem import Model
from .pyomo_common import base_model, side_constraints
from .reductions import Reduced


def product_pairs(red: Reduced, spec: Model) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The product variables as (j, p, g): point and pose of each, (n_prod,) int64, sorted by
    j then p, and g_jp (n_prod,) float, its coefficient in point j's cover row."""
    J, P = red.n_points, red.n_poses
    if spec.products == "seen":
        G = red.A.tocsr()
        G.sort_indices()
        j = np.repeat(np.arange(J, dtype=np.int64), np.diff(G.indptr))
        return j, G.indices.astype(np.int64), np.ones(len(j))
    j = np.repeat(np.arange(J, dtype=np.int64), P)
    p = np.tile(np.arange(P, dtype=np.int64), J)
    return j, p, red.A.astype(np.float64).toarray().ravel()


def size(red: Reduced, spec: Model) -> tuple[int, int]:
    """(product variables, constraints) the linearized form would have."""
    n = int(red.A.nnz) if spec.products == "seen" else red.n_points * red.n_poses
    return n, 3 * n + red.n_points


def check_size(red: Reduced, spec: Model) -> None:
    """Refuse, with the size it would have, a linearized model above ``spec.max_products``."""
    n_prod, n_cons = size(red, spec)
    if n_prod > spec.max_products:
        which = "seen (point, pose) pairs" if spec.products == "seen" else f"J = {red.n_points} x P = {red.n_poses}"
        raise InputError(
            f"the linearized form would have {n_prod:,} product variables ({which}) and {n_cons:,} "
            f"constraints, above the limit of {spec.max_products:,}; use max-coverage (the compact, "
            "equivalent form), products='seen', or raise max_products"
        )


def build(red: Reduced, spec: Model):
    import pyomo.environ as pyo

    check_size(red, spec)
    jj, pp, g = product_pairs(red, spec)
    first = np.searchsorted(jj, np.arange(red.n_points + 1))  # products of point j: [first[j], first[j+1])
    m = base_model(red, spec.kind)
    m.Q = pyo.RangeSet(0, len(jj) - 1)
    m.c = pyo.Var(m.J, domain=pyo.Binary)
    m.v = pyo.Var(m.Q, domain=pyo.Binary)
    m.v_le_x = pyo.Constraint(m.Q, rule=lambda m, q: m.v[q] <= m.x[int(pp[q])])
    m.v_le_c = pyo.Constraint(m.Q, rule=lambda m, q: m.v[q] <= m.c[int(jj[q])])
    m.v_ge = pyo.Constraint(m.Q, rule=lambda m, q: m.v[q] >= m.c[int(jj[q])] + m.x[int(pp[q])] - 1)
    m.cover = pyo.Constraint(
        m.J, rule=lambda m, j: sum(m.v[q] for q in range(first[j], first[j + 1]) if g[q]) >= m.c[j]
    )
    side_constraints(m, red, spec, cardinality=True)
    m.objective = pyo.Objective(expr=sum(float(red.weights[j]) * m.c[j] for j in m.J), sense=pyo.maximize)
    return m
