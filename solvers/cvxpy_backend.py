"""cvxpy as a modelling layer over HiGHS or SCIP (the matrix model, expressed in cvxpy)."""

from __future__ import annotations

import numpy as np

from cpo.core.errors import InputError, SolverError
from cpo.models.highs_model import new_highs
from cpo.models.matrix import MatrixModel

from .backend import Backend, Limits, backend
from .options import Context, ExactOptions, RawSolution
from .result import Status

BACKENDS = ("HIGHS", "SCIP")
# what cvxpy spends per nonzero building the solver's own model after its compile (the
# solver's clock not yet running); measured on the dozer's 2.0 M nonzeros, 2-core machine:
# SCIP 13.5 s (cvxpy's SCIP interface adds rows in Python), HiGHS 0.7 s
HANDOVER_S_PER_NNZ = {"SCIP": 6.7e-6, "HIGHS": 3.5e-7}
COMPILE_S_PER_NNZ = {"SCIP": 8.4e-7, "HIGHS": 5.7e-7}  # cvxpy's own compile (1.7 s and 1.15 s there)


def _no_time(ctx: Context, needs_s: float) -> bool:
    left = ctx.deadline.remaining()
    return left is not None and (ctx.deadline.expired() or needs_s > left)


def _not_started(model: MatrixModel, backend: str, needs_s: float, ctx: Context) -> RawSolution:
    """No solve: what cvxpy does before the solver's clock starts would take longer than
    the time left (the estimate from the model's nonzeros)."""
    left = ctx.deadline.remaining() or 0.0
    return RawSolution(
        Status.TIME_LIMIT,
        None,
        None,
        None,
        f"cvxpy/{backend}: not started: compiling and handing {model.nnz:,} nonzeros to {backend} takes about "
        f"{needs_s:.1f} s before the solver's clock starts, {left:.1f} s were left",
    )


def final_bound(stats, backend: str, maximize: bool) -> float | None:
    """The solver's final dual bound from cvxpy's solver_stats (HiGHS's info object, or
    SCIP's model). cvxpy hands both solvers the minimization of the negated objective of a
    maximization, so that bound is negated back."""
    extra = getattr(stats, "extra_stats", None)
    try:
        if backend == "HIGHS" and hasattr(extra, "mip_dual_bound"):
            b = -float(extra.mip_dual_bound) if maximize else float(extra.mip_dual_bound)
        elif backend == "SCIP" and isinstance(extra, dict) and "model" in extra:
            m = extra["model"]
            b = float(m.getDualbound())
            if maximize and m.getObjectiveSense() == "minimize":
                b = -b
        else:
            return None
    except (AttributeError, TypeError, ValueError):
        return None
    return b if np.isfinite(b) else None


def native_options(lim: Limits, opts: ExactOptions, backend: str) -> dict:
    """cvxpy's solve() keywords for one run of HIGHS or SCIP: verbosity, gap, seed, the time
    limit (the time left less the reserve), threads, the log, then the user's raw params
    (which win)."""
    kw: dict = {"verbose": bool(opts.verbose)}
    if backend == "HIGHS":
        kw.update(mip_rel_gap=lim.gap, random_seed=lim.seed)
        if lim.time_s is not None:
            kw["time_limit"] = lim.time_s
        if lim.threads:
            kw["threads"] = lim.threads
        if opts.log_file:
            kw["log_file"] = str(opts.log_file)
        return kw | dict(opts.params or {})
    params = {"limits/gap": lim.gap, "randomization/randomseedshift": lim.seed % 2**31}
    if lim.time_s is not None:
        params["limits/time"] = lim.time_s
    kw["scip_params"] = params | dict(opts.params or {})
    return kw


def solve(
    b: Backend, model: MatrixModel, ctx: Context, opts: ExactOptions, start: np.ndarray | None, backend: str = "HIGHS"
) -> RawSolution:
    import cvxpy as cp

    if backend not in BACKENDS:
        raise InputError(f"cvxpy backend must be one of {', '.join(BACKENDS)}, got {backend!r}")
    if backend not in cp.installed_solvers():
        raise SolverError(f"cvxpy here has no {backend} solver (installed: {', '.join(cp.installed_solvers())})")
    before = (COMPILE_S_PER_NNZ[backend] + HANDOVER_S_PER_NNZ[backend]) * model.nnz
    if _no_time(ctx, before):  # cvxpy's compile and hand-over would outlast the limit
        return _not_started(model, backend, before, ctx)
    ints = np.flatnonzero(model.integer)
    conts = np.flatnonzero(~model.integer)
    A = model.A.tocsc()
    parts, expr = [], 0
    xi = cp.Variable(len(ints), integer=True) if len(ints) else None
    xc = cp.Variable(len(conts)) if len(conts) else None
    cons = []
    for var, idx in ((xi, ints), (xc, conts)):
        if var is None:
            continue
        parts.append((var, idx))
        expr = expr + A[:, idx] @ var
        cons += [var >= model.lb[idx], var <= model.ub[idx]]
    lo_rows = np.flatnonzero(np.isfinite(model.row_lo))
    hi_rows = np.flatnonzero(np.isfinite(model.row_hi))
    if len(lo_rows):
        cons.append(expr[lo_rows] >= model.row_lo[lo_rows])
    if len(hi_rows):
        cons.append(expr[hi_rows] <= model.row_hi[hi_rows])
    obj_expr = sum(model.c[idx] @ var for var, idx in parts)
    prob = cp.Problem(cp.Maximize(obj_expr) if model.sense == "max" else cp.Minimize(obj_expr), cons)
    prob.get_problem_data(backend)  # cvxpy's compile (kept for solve()), before the clock is read
    handover = HANDOVER_S_PER_NNZ[backend] * model.nnz
    if _no_time(ctx, handover):
        return _not_started(model, backend, handover, ctx)
    kw = b.native_options(b.limits(ctx, hold_s=handover), opts)
    if start is not None and backend == "HIGHS":
        for var, idx in parts:
            var.value = start[idx]
        kw["warm_start"] = True
    if backend == "HIGHS":
        new_highs(ctx.threads)  # the first Highs of a process prints a banner: take it here, silently
    try:
        prob.solve(solver=backend, **kw)
    except cp.error.SolverError as e:
        return RawSolution(Status.ERROR, None, None, None, f"cvxpy/{backend}: {e}")
    status = prob.status
    x = None
    if prob.value is not None and np.isfinite(prob.value) and status not in ("infeasible", "unbounded"):
        full = np.zeros(model.n_vars)
        for var, idx in parts:
            full[idx] = np.asarray(var.value).ravel()
        x = full[: model.n_x]
    obj = float(prob.value) if x is not None else None
    if status == cp.OPTIMAL:
        st = Status.OPTIMAL
    elif status in (cp.INFEASIBLE, cp.INFEASIBLE_INACCURATE):
        st = Status.INFEASIBLE
    elif x is not None:
        # cvxpy does not say why a MIP stopped early: a solution that is not proven optimal
        st = Status.TIME_LIMIT if ctx.deadline.limit is not None and ctx.deadline.expired() else Status.FEASIBLE
    else:
        st = Status.TIME_LIMIT if ctx.deadline.expired() else Status.ERROR
    bound = final_bound(prob.solver_stats, backend, model.sense == "max") if x is not None else None
    return RawSolution(st, x, obj, bound, f"cvxpy/{backend}: {status}")


class _CvxpyBackend(Backend):
    """cvxpy over one of its MIP solvers, on the sparse matrix model."""

    packages = ("cvxpy",)
    native: str = "HIGHS"

    def native_options(self, lim: Limits, opts: ExactOptions) -> dict:
        return native_options(lim, opts, self.native)

    def solve(self, model, ctx: Context, opts: ExactOptions, start) -> RawSolution:
        return solve(self, model, ctx, opts, start, backend=self.native)


@backend
class CvxpyHighsBackend(_CvxpyBackend):
    solver, native, summary = "cvxpy-highs", "HIGHS", "cvxpy over HiGHS"
    default_threads = None  # HiGHS: half the hardware threads


@backend
class CvxpyScipBackend(_CvxpyBackend):
    solver, native, summary = "cvxpy-scip", "SCIP", "cvxpy over SCIP"
