"""Exact pruning for large max-coverage models: the LP relaxation by column generation, and
reduced-cost fixing against a known solution.

The LP relaxation of max coverage (max sum w_j c_j, c_j <= sum_{p sees j} x_p, sum x = n or
<= n, at most one x per mount, 0 <= x, c <= 1) is solved over a growing core of columns: the
master LP gives duals y (cover rows), mu (cardinality) and pi (mounts); a column p prices at
d_p = sum_{j in p} y_j - mu - pi_mount(p), and columns with d_p > 0 join the core until none
is left. Then (y, mu, pi) is optimal for the whole LP, whose value is D, and every solution
that uses pose p is worth at most D + min(d_p, 0) (LP duality; the LP takes sum x <= n,
whose value equals that of sum x = n since coverage never falls as x grows). So pose p can be left out of
the MIP when D + min(d_p, 0) cannot beat a known solution's value L: below L + 1 when every
objective value is an integer, below L + tol otherwise. The MIP over the remaining poses
then has the same optimum as the whole model whenever that optimum exceeds L, and L is
optimal otherwise: nothing is lost, and the proof is the MIP's proof.

The LP of bulldozer-128 (67,000 poses after reductions, 12 M nonzeros) takes about 3 s this
way against minutes as one LP.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from cpo.core.timing import Deadline
from cpo.models.highs_model import new_highs
from cpo.models.problem import Model
from cpo.models.reductions import Reduced


@dataclass(frozen=True)
class LPPrices:
    """value: the LP relaxation's optimum D (None when column generation did not finish);
    potential: (P,) upper bound on every solution that uses each reduced pose; rounds,
    core: column-generation rounds and the final core size; seconds."""

    value: float | None
    potential: np.ndarray | None
    rounds: int
    core: int
    seconds: float


def applies(spec: Model) -> bool:
    """Whether the pruning covers this model (compact max coverage without costs or budget)."""
    return spec.lp_fixable


class _Master:
    """The master LP over a growing set of columns, kept in one HiGHS model so that every
    round restarts from the last basis. Rows: the J cover rows c_j - sum x <= 0, the
    cardinality row, then one row per mount of the core (sum of its x <= 1)."""

    def __init__(self, A: sp.csc_matrix, w: np.ndarray, positions: np.ndarray, spec: Model):
        import highspy

        self.A, self.positions, self.spec = A, positions, spec
        self.J = A.shape[0]
        self.inf = highspy.kHighsInf
        self.h = new_highs()
        h, J = self.h, self.J
        h.changeObjectiveSense(highspy.ObjSense.kMaximize)
        # c variables first, with their cover rows
        h.addVars(J, np.zeros(J), np.ones(J))
        h.changeColsCost(J, np.arange(J, dtype=np.int32), np.asarray(w, dtype=np.float64))
        idx = np.arange(J, dtype=np.int32)
        h.addRows(J, np.full(J, -self.inf), np.zeros(J), J, idx, idx, np.ones(J))
        # sum x <= n: the same LP value as sum x = n (coverage never falls as x grows), and a
        # master with fewer than n columns stays feasible
        h.addRow(-self.inf, float(spec.n), 0, np.zeros(0, np.int32), np.zeros(0))
        self.card_row = J
        self.mount_row: dict[int, int] = {}
        self.n_rows = J + 1
        self.cols: list[int] = []

    def add(self, cols: np.ndarray) -> None:
        cols = np.asarray(cols, dtype=np.int64)
        if self.spec.one_per_position:
            new = [int(p) for p in np.unique(self.positions[cols]) if int(p) not in self.mount_row]
            if new:
                k = len(new)
                self.h.addRows(
                    k, np.full(k, -self.inf), np.ones(k), 0, np.zeros(k, np.int32), np.zeros(0, np.int32), np.zeros(0)
                )
                for i, p in enumerate(new):
                    self.mount_row[p] = self.n_rows + i
                self.n_rows += k
        sub = self.A[:, cols]
        starts, index, value = [], [], []
        for q in range(len(cols)):
            rows = sub.indices[sub.indptr[q] : sub.indptr[q + 1]]
            extra = [self.card_row]
            if self.spec.one_per_position:
                extra.append(self.mount_row[int(self.positions[cols[q]])])
            starts.append(len(index))
            index += rows.tolist() + extra
            value += [-1.0] * len(rows) + [1.0] * len(extra)
        k = len(cols)
        self.h.addCols(
            k,
            np.zeros(k),
            np.zeros(k),
            np.ones(k),
            len(index),
            np.asarray(starts, np.int32),
            np.asarray(index, np.int32),
            np.asarray(value, np.float64),
        )
        self.cols += cols.tolist()

    def solve(self, deadline: Deadline | None = None):
        """(value, y (J,), mu, {mount: pi}) of the master LP, or None (also when the
        deadline passes inside HiGHS)."""
        import highspy

        left = None if deadline is None else deadline.remaining()
        if left is not None:
            self.h.setOptionValue("time_limit", max(float(left), 1e-3))
        self.h.run()
        if self.h.getModelStatus() != highspy.HighsModelStatus.kOptimal:
            return None
        rd = np.asarray(self.h.getSolution().row_dual)
        pi = {p: float(rd[r]) for p, r in self.mount_row.items()}
        return float(self.h.getInfo().objective_function_value), rd[: self.J].copy(), float(rd[self.card_row]), pi


def lp_prices(
    red: Reduced,
    spec: Model,
    start: list[int] | None,
    deadline: Deadline | None = None,
    core_size: int = 1500,
    add: int = 400,
    max_rounds: int = 500,
) -> LPPrices:
    """The LP relaxation of ``spec`` on ``red`` by column generation, with every pose's
    potential (see the module docstring). ``start``: reduced columns of a known solution,
    kept in the core."""
    t0 = time.perf_counter()
    A = sp.csc_matrix(red.A, dtype=np.float64)
    AT = A.T.tocsr()
    w = red.weights
    positions = red.positions
    core = np.zeros(red.n_poses, bool)
    core[np.argsort(-(AT @ w), kind="stable")[:core_size]] = True
    if start:
        core[np.asarray(start, dtype=np.int64)] = True
    master = _Master(A, w, positions, spec)
    master.add(np.flatnonzero(core))
    rounds = 0
    while rounds < max_rounds:
        rounds += 1
        if deadline is not None and deadline.expired():
            break
        out = master.solve(deadline)
        if out is None:
            break
        value, y, mu, pi = out
        pis = np.zeros(red.n_poses)
        if pi:
            mounts = np.array(list(pi.keys()))
            vals = np.array(list(pi.values()))
            lookup = dict(zip(mounts.tolist(), vals.tolist(), strict=True))
            pis = np.array([lookup.get(int(p), 0.0) for p in positions])
        d = AT @ y - mu - pis
        tol = 1e-9 * max(1.0, abs(value))
        cand = np.flatnonzero(~core & (d > tol))
        if len(cand) == 0:
            potential = value + np.minimum(d, 0.0)
            return LPPrices(value, potential, rounds, int(core.sum()), round(time.perf_counter() - t0, 4))
        new = cand[np.argsort(-d[cand], kind="stable")[:add]]
        core[new] = True
        master.add(new)
    return LPPrices(None, None, rounds, int(core.sum()), round(time.perf_counter() - t0, 4))


def central_prices(red: Reduced, spec: Model, deadline: Deadline | None = None, iterations: int = 100) -> LPPrices:
    """Every pose's potential from the *central* duals of the whole LP (all columns of
    ``red``): HiGHS's interior point method without crossover ends inside the optimal face
    of the dual, where as many reduced costs as possible are strictly negative, while the
    simplex basis of :func:`lp_prices` is one vertex of it (the LP is highly degenerate) and
    leaves most of them at zero. On bulldozer-64 (n = 5, 6,219 poses after the first
    fixing against 1294, LP bound 1307.5) the simplex duals of that LP, solved again, fix
    352 more poses, the central ones 3,659 (2,560 left).

    The potentials do not rest on the interior point's accuracy: for any multipliers
    y, mu, pi >= 0 (clipped from the duals) the Lagrangian relaxation that keeps the boxes
    0 <= c, x <= 1 bounds every solution,

        B = sum_j max(w_j - y_j, 0) + sum_p max(d_p, 0) + mu n + sum_m pi_m,
        d_p = sum_{j in p} y_j - mu - pi_mount(p),

    and every solution that uses pose p by B - max(d_p, 0) + d_p = B + min(d_p, 0). ``value``
    is B. None (value and potential) when the interior point does not finish within its
    work budget (``iterations``; bulldozer-64 takes 19); ``deadline`` is only the caller's
    outer cap."""
    import highspy

    t0 = time.perf_counter()
    A = sp.csc_matrix(red.A, dtype=np.float64)
    w = np.asarray(red.weights, dtype=np.float64)
    master = _Master(A, w, red.positions, spec)
    master.add(np.arange(red.n_poses))
    h = master.h
    h.setOptionValue("solver", "ipm")
    h.setOptionValue("run_crossover", "off")
    h.setOptionValue("ipm_iteration_limit", int(iterations))
    if deadline is not None and deadline.limit is not None:
        h.setOptionValue("time_limit", max(float(deadline.remaining()), 1e-3))
    h.run()
    ok = h.getModelStatus() == highspy.HighsModelStatus.kOptimal
    if not ok:
        return LPPrices(None, None, 1, red.n_poses, round(time.perf_counter() - t0, 4))
    rd = np.maximum(np.asarray(h.getSolution().row_dual), 0.0)
    y, mu = rd[: master.J], float(rd[master.card_row])
    pis = np.zeros(red.n_poses)
    pi_sum = 0.0
    if master.mount_row:
        mounts = np.fromiter(master.mount_row.keys(), dtype=np.int64)
        pi = rd[np.fromiter(master.mount_row.values(), dtype=np.int64)]
        lookup = np.zeros(int(mounts.max()) + 1)
        lookup[mounts] = pi
        pis = lookup[np.asarray(red.positions, dtype=np.int64)]
        pi_sum = float(pi.sum())
    d = A.T @ y - mu - pis
    B = float(np.maximum(w - y, 0.0).sum() + np.maximum(d, 0.0).sum() + mu * float(spec.n) + pi_sum)
    return LPPrices(B, B + np.minimum(d, 0.0), 1, red.n_poses, round(time.perf_counter() - t0, 4))


def keep_columns(prices: LPPrices, lower: float, integral: bool, start=None) -> np.ndarray:
    """The reduced columns a solution better than ``lower`` may use (plus ``start``)."""
    cut = lower + 1.0 - 1e-6 if integral else lower + 1e-9 * max(1.0, abs(lower))
    keep = prices.potential >= cut
    if start is not None and len(start):
        keep[np.asarray(start, dtype=np.int64)] = True
    return np.flatnonzero(keep)
