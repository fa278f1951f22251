"""The LP relaxation of k-coverage with a concave f, solved in the space of the poses by a
stabilized cutting-plane method, and every pose's potential for reduced-cost fixing.

The LP (the k-coverage MIP of :mod:`cpo.models.k_coverage` with 0 <= x <= 1) is
max F(Ax) over X = {0 <= x <= 1, sum x <= n, at most one pose per mount}, where
F(z) = sum_j F_j(z_j) and F_j(z) = max {sum_k w_j m_k y_k : sum_k y_k <= z, 0 <= y <= 1}
(m_1 >= m_2 >= ... >= 0, the marginal values of f): a concave piecewise-linear function
with breaks at whole numbers of views. For multipliers u >= 0 (J,) on the view rows,
F_j(z) <= sum_k max(w_j m_k - u_j, 0) + u_j z, so

    L(u) = sum_j sum_k max(w_j m_k - u_j, 0) + max_{x in X} (A^T u) . x

bounds every selection (the best L is the LP's value, by duality). The maximum over X takes
the n largest positive values among each mount's best pose, and every selection that uses
pose p is worth at most

    L_p(u) = sum_j sum_k max(w_j m_k - u_j, 0) + (A^T u)_p + (the n - 1 largest positive
             values of the other mounts' best poses),

the pose's potential: a pose whose potential cannot beat a known solution is in no better
one and leaves the MIP (reduced-cost fixing, as :mod:`cpo.solvers.lp_fixing` does for max
coverage).

The multipliers come from a cutting-plane model of F. Each evaluated x_i gives a
supergradient u_i (u_ij = w_j m_(k+1) for a point seen k <= z_j < k + 1 times; 0 beyond the
last view) and the cut F(Ax) <= F(Ax_i) + (A^T u_i) . (x - x_i). The master LP
max {t : t <= every cut, x in X, |x - c| <= delta} over P + 1 columns (a box trust region
around the best point c found so far: grown after a step that gains, shrunk after one that
does not) gives the next point and, from its duals lambda on the cuts, the aggregated
multipliers u = sum_i lambda_i u_i, whose L(u) is evaluated exactly. The bound never rests on
the master's convergence: it is L at the best multipliers found, valid for any u >= 0.

The model is small where the MIP is large: the crane (600 poses, 43,838 points x 6 views,
4.7 M nonzeros, quality 0) reaches the LP's value 44,795.64 in 212 rounds (5.5 s on the
2-core machine) and keeps 79 of the 600 poses against the swap search's 44,747.97; HiGHS's
interior point on the whole LP took 137 s and its dual simplex 631 s.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from cpo.core.quality import Quality
from cpo.core.timing import Deadline
from cpo.models.highs_model import new_highs
from cpo.models.problem import Model
from cpo.models.reductions import Reduced

CUT_ROUNDS = 400  # the work budget: master LPs solved (the crane's quality 0: 212 to the LP's value)
LP_TOLERANCE = 1e-6  # stop when the bound is within this fraction of the best LP point's value
# memory: each round adds a dense cut of P + 1 nonzeros to the master and keeps J levels;
# the rounds are capped so that the cuts hold at most 20 M nonzeros and the levels 400 MB
CUT_NNZ_BUDGET = 20_000_000
LEVEL_BYTES_BUDGET = 400_000_000


@dataclass(frozen=True)
class ConcavePrices:
    """value: the bound L (the best over the multipliers tried; None only when no round
    ran); potential: (P,) an upper bound on every selection that uses each reduced pose;
    lp_value: the best value of the LP found at a (fractional) point (so the LP's optimum
    lies in [lp_value, value]); rounds: master LPs solved; stopped: "lp solved",
    "bound reached" (the bound fell to ``stop_at``), "rounds" (the work budget), "time
    limit" or "master failed"."""

    value: float | None
    potential: np.ndarray | None
    lp_value: float
    rounds: int
    stopped: str


def applies(spec: Model) -> bool:
    """k-coverage with a concave f, n cameras, no costs or budget."""
    return spec.counts_views and spec.concave and spec.budget is None and spec.cost_column is None


class _Views:
    """F, its supergradients and the dual function L of one reduced problem."""

    def __init__(self, red: Reduced, spec: Model):
        self.A = sp.csr_matrix(red.A, dtype=np.float64)
        self.AT = self.A.T.tocsr()
        self.w = np.asarray(red.weights, dtype=np.float64)
        q = Quality(tuple(float(v) for v in spec.marginal_values)).concave_majorant()  # f itself when concave
        m = np.asarray(q.marginals, dtype=np.float64)
        self.m_ext = np.concatenate([m, [0.0]])  # the value of view k + 1 for k = 0..K
        self.K = len(m)
        self.C = self.w[:, None] * m[None, :]  # (J, K)
        self.n = int(spec.n)
        if spec.one_per_position:
            _, self.group = np.unique(np.asarray(red.positions), return_inverse=True)
            self.group = self.group.ravel()
        else:
            self.group = np.arange(red.n_poses)
        self.n_groups = int(self.group.max()) + 1 if red.n_poses else 0

    def value(self, x: np.ndarray) -> tuple[float, np.ndarray]:
        """(F(Ax), the level k_j of each point's supergradient u_j = w_j m_ext[k_j]) at x (P,)."""
        z = self.A @ x
        levels = np.clip(z[:, None] - np.arange(self.K)[None, :], 0.0, 1.0)
        k = np.minimum(np.floor(z + 1e-9), self.K).astype(np.int16)
        return float((self.C * levels).sum()), k

    def u_of(self, k: np.ndarray) -> np.ndarray:
        return self.w * self.m_ext[k]

    def dual(self, u: np.ndarray) -> tuple[float, np.ndarray]:
        """(L(u), every pose's potential (P,)) for multipliers u >= 0 (J,)."""
        h = float(np.maximum(self.C - u[:, None], 0.0).sum())
        g = self.AT @ u
        best = np.full(self.n_groups, -np.inf)
        np.maximum.at(best, self.group, g)
        b = np.maximum(best, 0.0)
        order = np.argsort(-b, kind="stable")
        top = b[order[: self.n]]
        s_n, s_n1 = float(top.sum()), float(top[: max(self.n - 1, 0)].sum())
        rank = np.empty(self.n_groups, dtype=np.int64)
        rank[order] = np.arange(self.n_groups)
        own = b[self.group]
        rest = np.where(rank[self.group] < self.n, s_n - own, s_n1)
        return h + s_n, h + g + rest


def _master(v, P: int, one_per_position: bool):
    """The cutting-plane master LP over (x, t), maximizing t: at most n cameras (and one
    per mount group); cuts on t are added as rows after it. Returns (highs, first cut row)."""
    import highspy

    h = new_highs()
    inf = highspy.kHighsInf
    h.changeObjectiveSense(highspy.ObjSense.kMaximize)
    h.addVars(P + 1, np.zeros(P + 1), np.concatenate([np.ones(P), [inf]]))
    h.changeColBounds(P, -inf, inf)
    h.changeColCost(P, 1.0)
    h.addRow(-inf, float(v.n), P, np.arange(P, dtype=np.int32), np.ones(P))
    n_rows = 1
    if one_per_position:
        R = sp.csr_matrix((np.ones(P), (v.group, np.arange(P))), shape=(v.n_groups, P))
        h.addRows(
            v.n_groups,
            np.full(v.n_groups, -inf),
            np.ones(v.n_groups),
            R.nnz,
            R.indptr[:-1].astype(np.int32),
            R.indices.astype(np.int32),
            R.data,
        )
        n_rows += v.n_groups
    return h, n_rows


def _averaged(v, lam: np.ndarray, levels: list, n_points: int):
    """The dual bound (and potentials) of the cuts' supergradients weighted by ``lam``."""
    u = np.zeros(n_points)
    for i in np.flatnonzero(lam > 1e-12):
        u += lam[i] * v.u_of(levels[i])
    return v.dual(u)


def concave_prices(
    red: Reduced,
    spec: Model,
    start: list[int],
    rounds: int = CUT_ROUNDS,
    deadline: Deadline | None = None,
    stop_at: float | None = None,
) -> ConcavePrices:
    """The bound and every pose's potential for concave k-coverage on ``red`` (see the module
    docstring), from ``start`` (reduced columns of a known selection, the first trust-region
    centre). ``rounds``: the work budget (master LPs); ``stop_at``: stop once the bound is
    below this (it proves a known solution); ``deadline``: only the caller's outer cap. The
    rounds are also capped by the master's and the cuts' memory (CUT_NNZ_BUDGET,
    LEVEL_BYTES_BUDGET: the crane's 43,838 points allow 4,562 rounds, 20,000 poses 999)."""
    import highspy

    v = _Views(red, spec)
    P = red.n_poses
    rounds = min(int(rounds), CUT_NNZ_BUDGET // (P + 1), LEVEL_BYTES_BUDGET // (2 * max(red.n_points, 1)))
    h, first_cut = _master(v, P, spec.one_per_position)
    inf = highspy.kHighsInf
    every = np.arange(P + 1, dtype=np.int32)
    levels: list[np.ndarray] = []  # each cut's supergradient, as levels (int16, J)

    def add_cut(x, fx, k):
        g = v.AT @ v.u_of(k)
        h.addRow(-inf, float(fx - g @ x), P + 1, every, np.concatenate([-g, [1.0]]))
        levels.append(k)

    centre = np.zeros(P)
    centre[np.asarray(list(start), dtype=np.int64)] = 1.0
    f_centre, k = v.value(centre)
    add_cut(centre, f_centre, k)
    best, potential = v.dual(v.u_of(k))
    lp_value, delta, done, stopped = f_centre, 0.5, 0, "rounds"
    while done < rounds:
        if best - lp_value <= LP_TOLERANCE * max(1.0, abs(best)):
            stopped = "lp solved"
            break
        if stop_at is not None and best < stop_at:
            stopped = "bound reached"
            break
        if deadline is not None and deadline.expired():
            stopped = "time limit"
            break
        h.changeColsBounds(
            P, np.arange(P, dtype=np.int32), np.maximum(centre - delta, 0.0), np.minimum(centre + delta, 1.0)
        )
        if deadline is not None and deadline.limit is not None:
            h.setOptionValue("time_limit", max(float(deadline.remaining()), 1e-3))
        h.run()
        if h.getModelStatus() != highspy.HighsModelStatus.kOptimal:
            stopped = "master failed" if not (deadline is not None and deadline.expired()) else "time limit"
            break
        done += 1
        sol = h.getSolution()
        col = np.asarray(sol.col_value)
        x, predicted = np.clip(col[:P], 0.0, 1.0), float(col[P])
        lam = np.abs(np.asarray(sol.row_dual)[first_cut:])
        if lam.sum() > 0:  # the cuts' supergradients averaged by the master's duals
            value, pot = _averaged(v, lam / lam.sum(), levels, red.n_points)
            if value < best:
                best, potential = value, pot
        fx, k = v.value(x)
        value, pot = v.dual(v.u_of(k))
        if value < best:
            best, potential = value, pot
        add_cut(x, fx, k)
        lp_value = max(lp_value, fx)
        if fx > f_centre + 0.1 * (predicted - f_centre):
            centre, f_centre, delta = x, fx, min(1.0, 2.0 * delta)
        else:
            delta = max(0.01, 0.7 * delta)
    else:
        if best - lp_value <= LP_TOLERANCE * max(1.0, abs(best)):
            stopped = "lp solved"
    return ConcavePrices(best, potential, lp_value, done, stopped)
