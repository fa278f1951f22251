"""The direct matrix path: every model as sparse arrays (objective, bounds, integrality,
row ranges), built with numpy/scipy in well under a second even for millions of
nonzeros, and handed to HiGHS, SCIP, CBC or cvxpy without a modelling layer.

Variables come in blocks: x (one per reduced pose, binary) first, then the model's
auxiliary variables. Pyomo builds the same models in ``cpo.models.<model>``; tests check
both paths reach the same optimum.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from cpo.core.errors import InputError

from .linearized import check_size, product_pairs
from .problem import Model
from .reductions import Reduced
from .spacing import spacing_rows


@dataclass(frozen=True)
class MatrixModel:
    """sense: "max" or "min"; c: (nv,) objective; lb, ub: (nv,) bounds; integer: (nv,) bool;
    A: (nr, nv) CSR; row_lo, row_hi: (nr,) (+-inf where open); n_x: the first n_x
    variables are the pose choices x; blocks: name -> (start, stop) of each variable block;
    row_blocks: name -> (start, stop) of each constraint block."""

    sense: str
    c: np.ndarray
    lb: np.ndarray
    ub: np.ndarray
    integer: np.ndarray
    A: sp.csr_matrix
    row_lo: np.ndarray
    row_hi: np.ndarray
    n_x: int
    blocks: dict = field(default_factory=dict)
    row_blocks: dict = field(default_factory=dict)

    @property
    def n_vars(self) -> int:
        return len(self.c)

    @property
    def n_rows(self) -> int:
        return self.A.shape[0]

    @property
    def nnz(self) -> int:
        return int(self.A.nnz)

    def var_names(self) -> list[str]:
        names: list[str] = []
        for block, (a, b) in self.blocks.items():
            names += [f"{block}_{i}" for i in range(b - a)]
        return names

    def row_names(self) -> list[str]:
        names: list[str] = []
        for block, (a, b) in self.row_blocks.items():
            names += [f"{block}_{i}" for i in range(b - a)] if b - a > 1 else [block]
        return names

    def objective(self, values: np.ndarray) -> float:
        return float(self.c @ values)


def _position_rows(positions: np.ndarray) -> sp.csr_matrix:
    """One row per position holding two or more poses: sum of its x <= 1."""
    uniq, inv, counts = np.unique(positions, return_inverse=True, return_counts=True)
    multi = np.flatnonzero(counts > 1)
    if len(multi) == 0:
        return sp.csr_matrix((0, len(positions)))
    row_of = -np.ones(len(uniq), np.int64)
    row_of[multi] = np.arange(len(multi))
    r = row_of[inv]
    cols = np.flatnonzero(r >= 0)
    return sp.csr_matrix((np.ones(len(cols)), (r[cols], cols)), shape=(len(multi), len(positions)))


class _Builder:
    def __init__(self, sense: str):
        self.sense = sense
        self.var_blocks: list[tuple[str, int, np.ndarray, np.ndarray, np.ndarray, bool]] = []
        self.rows: list[tuple[str, list[tuple[str, sp.spmatrix]], np.ndarray, np.ndarray]] = []

    def var(self, name, n, c, lb, ub, integer):
        self.var_blocks.append(
            (
                name,
                n,
                np.broadcast_to(np.asarray(c, float), (n,)).copy(),
                np.broadcast_to(np.asarray(lb, float), (n,)).copy(),
                np.broadcast_to(np.asarray(ub, float), (n,)).copy(),
                integer,
            )
        )

    def row(self, name, terms: dict, lo, hi):
        nr = next(iter(terms.values())).shape[0]
        self.rows.append(
            (
                name,
                terms,
                np.broadcast_to(np.asarray(lo, float), (nr,)).copy(),
                np.broadcast_to(np.asarray(hi, float), (nr,)).copy(),
            )
        )

    def build(self) -> MatrixModel:
        offsets, blocks, start = {}, {}, 0
        for name, n, *_ in self.var_blocks:
            offsets[name] = start
            blocks[name] = (start, start + n)
            start += n
        nv = start
        c = np.concatenate([b[2] for b in self.var_blocks])
        lb = np.concatenate([b[3] for b in self.var_blocks])
        ub = np.concatenate([b[4] for b in self.var_blocks])
        integer = np.concatenate([np.full(b[1], b[5]) for b in self.var_blocks])
        mats, lo, hi, row_blocks, r0 = [], [], [], {}, 0
        for name, terms, rlo, rhi in self.rows:
            nr = len(rlo)
            parts = []
            for vname, (a, b) in blocks.items():
                m = terms.get(vname)
                parts.append(sp.csr_matrix(m) if m is not None else sp.csr_matrix((nr, b - a)))
            mats.append(sp.hstack(parts, format="csr"))
            lo.append(rlo)
            hi.append(rhi)
            row_blocks[name] = (r0, r0 + nr)
            r0 += nr
        A = sp.vstack(mats, format="csr") if mats else sp.csr_matrix((0, nv))
        A.eliminate_zeros()
        return MatrixModel(
            self.sense,
            c,
            lb,
            ub,
            integer,
            A,
            np.concatenate(lo),
            np.concatenate(hi),
            blocks["x"][1],
            blocks,
            row_blocks,
        )


def _common_rows(b: _Builder, red: Reduced, spec: Model) -> None:
    if spec.one_per_position:
        pr = _position_rows(red.positions)
        if pr.shape[0]:
            b.row("one_per_position", {"x": pr}, -np.inf, 1.0)
    sr = spacing_rows(red.near, red.positions)
    if sr.shape[0]:
        b.row("min_distance", {"x": sr}, -np.inf, 1.0)
    if spec.budget is not None:
        b.row("budget", {"x": sp.csr_matrix(red.costs.reshape(1, -1))}, -np.inf, spec.budget)


def _cardinality(b: _Builder, spec: Model, n_x: int) -> None:
    ones = sp.csr_matrix(np.ones((1, n_x)))
    b.row("cardinality", {"x": ones}, spec.n if spec.exact_n else -np.inf, spec.n)


def _max_coverage(b: _Builder, red: Reduced, spec: Model, G: sp.csr_matrix) -> None:
    P, J = red.n_poses, red.n_points
    b.var("x", P, 0.0, 0.0, 1.0, True)
    b.var("c", J, red.weights, 0.0, 1.0, False)
    b.row("cover", {"c": sp.identity(J, format="csr"), "x": -G}, -np.inf, 0.0)
    _cardinality(b, spec, P)


def _linearized(b: _Builder, red: Reduced, spec: Model, G: sp.csr_matrix) -> None:  # noqa: ARG001
    P, J = red.n_poses, red.n_points
    check_size(red, spec)
    jj, pp, g = product_pairs(red, spec)  # v[q] = c_jj[q] * x_pp[q]
    n_prod = len(jj)
    q = np.arange(n_prod)
    b.var("x", P, 0.0, 0.0, 1.0, True)
    b.var("c", J, red.weights, 0.0, 1.0, True)
    b.var("v", n_prod, 0.0, 0.0, 1.0, True)
    Iv = sp.identity(n_prod, format="csr")
    Xv = sp.csr_matrix((np.ones(n_prod), (q, pp)), shape=(n_prod, P))
    Cv = sp.csr_matrix((np.ones(n_prod), (q, jj)), shape=(n_prod, J))
    b.row("v_le_x", {"v": Iv, "x": -Xv}, -np.inf, 0.0)
    b.row("v_le_c", {"v": Iv, "c": -Cv}, -np.inf, 0.0)
    b.row("v_ge_c_plus_x", {"v": Iv, "c": -Cv, "x": -Xv}, -1.0, np.inf)
    Sv = sp.csr_matrix((g, (jj, q)), shape=(J, n_prod))
    Sv.eliminate_zeros()
    b.row("cover", {"v": Sv, "c": -sp.identity(J, format="csr")}, 0.0, np.inf)
    _cardinality(b, spec, P)


def _set_cover(b: _Builder, red: Reduced, spec: Model, G: sp.csr_matrix) -> None:
    P, J = red.n_poses, red.n_points
    b.var("x", P, red.costs, 0.0, 1.0, True)
    if spec.p >= 1.0:
        b.row("cover", {"x": G}, 1.0, np.inf)
    else:
        need = spec.p * red.total_weight
        b.var("c", J, 0.0, 0.0, 1.0, False)
        b.row("cover", {"c": sp.identity(J, format="csr"), "x": -G}, -np.inf, 0.0)
        b.row("fraction", {"c": sp.csr_matrix(red.weights.reshape(1, -1))}, need, np.inf)


def _k_coverage(b: _Builder, red: Reduced, spec: Model, G: sp.csr_matrix) -> None:
    P, J = red.n_poses, red.n_points
    marg = spec.marginal_values
    K = len(marg)
    b.var("x", P, 0.0, 0.0, 1.0, True)
    # y[k * J + j]: the (k+1)-th view of point j, worth w_j * marg[k]; for a concave f
    # an optimum fills y_j1, y_j2, ... in order by itself; otherwise the views are
    # binary and ordered (y_j(k+1) <= y_jk), so that sum_k marg[k] y_jk = f(views_j)
    b.var("y", K * J, np.concatenate([red.weights * m for m in marg]), 0.0, 1.0, not spec.concave)
    Y = sp.hstack([sp.identity(J, format="csr")] * K, format="csr")
    b.row("views", {"y": Y, "x": -G}, -np.inf, 0.0)
    if not spec.concave and K > 1:
        eye = sp.identity((K - 1) * J, format="csr")
        order = sp.hstack([-eye, sp.csr_matrix(((K - 1) * J, J))], format="csr") + sp.hstack(
            [sp.csr_matrix(((K - 1) * J, J)), eye], format="csr"
        )
        b.row("view_order", {"y": order}, -np.inf, 0.0)
    _cardinality(b, spec, P)


# the rows and variables of each formulation (a model names its own: Model.formulation)
FORMULATIONS = {"max_coverage": _max_coverage, "linearized": _linearized, "set_cover": _set_cover}
FORMULATIONS["k_coverage"] = _k_coverage


def build_matrix(red: Reduced, spec: Model) -> MatrixModel:
    """The MatrixModel of ``spec`` on the reduced problem ``red``."""
    rows = FORMULATIONS.get(spec.formulation)
    if rows is None:
        raise InputError(f"the {spec.kind} model has no sparse-matrix formulation")
    G = red.A.astype(np.float64).tocsr()  # (J, P)
    b = _Builder("max" if spec.maximize else "min")
    rows(b, red, spec, G)
    _common_rows(b, red, spec)
    return b.build()


def solution_vector(model: MatrixModel, red: Reduced, spec: Model, columns) -> np.ndarray:
    """A full variable vector for a selection of reduced columns (a warm start)."""
    x = np.zeros(model.n_x)
    x[np.asarray(list(columns), dtype=np.int64)] = 1.0
    views = red.A.astype(np.int64) @ x.astype(np.int64)
    out = np.zeros(model.n_vars)
    out[: model.n_x] = x
    if "c" in model.blocks:
        a, b = model.blocks["c"]
        out[a:b] = (views > 0).astype(float)
    if "v" in model.blocks:
        a, b = model.blocks["v"]
        jj, pp, _ = product_pairs(red, spec)
        out[a:b] = (views[jj] > 0) * x[pp]
    if "y" in model.blocks:
        a, b = model.blocks["y"]
        K = len(spec.marginal_values)
        J = red.n_points
        out[a:b] = np.concatenate([(views > k).astype(float) for k in range(K)])
        assert b - a == K * J
    return out
