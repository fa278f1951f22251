"""CBC through PuLP (the direct path) with the CBC binary PuLP bundles."""

from __future__ import annotations

import contextlib
import re
import tempfile
import threading
from pathlib import Path

import numpy as np

from cpo.models.matrix import MatrixModel

from .backend import Backend, Limits, backend
from .options import Context, ExactOptions, RawSolution
from .result import Status


def to_pulp(model: MatrixModel):
    """(pulp.LpProblem, variables) holding ``model``."""
    import pulp

    prob = pulp.LpProblem("cpo", pulp.LpMaximize if model.sense == "max" else pulp.LpMinimize)
    names = model.var_names()
    xs = []
    for name, lb, ub, integer in zip(names, model.lb, model.ub, model.integer, strict=True):
        cat = pulp.LpBinary if integer and lb == 0 and ub == 1 else (pulp.LpInteger if integer else pulp.LpContinuous)
        xs.append(
            pulp.LpVariable(
                name,
                lowBound=None if cat == pulp.LpBinary else float(lb),
                upBound=None if cat == pulp.LpBinary else float(ub),
                cat=cat,
            )
        )
    prob += pulp.LpAffineExpression([(xs[i], float(model.c[i])) for i in np.flatnonzero(model.c)])
    A = model.A.tocsr()
    for r, rname in enumerate(model.row_names()):
        idx = A.indices[A.indptr[r] : A.indptr[r + 1]]
        val = A.data[A.indptr[r] : A.indptr[r + 1]]
        expr = pulp.LpAffineExpression([(xs[i], float(v)) for i, v in zip(idx, val, strict=True)])
        lo, hi = model.row_lo[r], model.row_hi[r]
        if np.isfinite(lo) and np.isfinite(hi) and lo == hi:
            prob += pulp.LpConstraint(expr, pulp.LpConstraintEQ, rhs=float(lo), name=rname)
            continue
        if np.isfinite(lo):
            prob += pulp.LpConstraint(
                expr, pulp.LpConstraintGE, rhs=float(lo), name=rname + ("_lo" if np.isfinite(hi) else "")
            )
        if np.isfinite(hi):
            prob += pulp.LpConstraint(
                expr, pulp.LpConstraintLE, rhs=float(hi), name=rname + ("_hi" if np.isfinite(lo) else "")
            )
    return prob, xs


_RESULT = re.compile(r"^Result - (.*)$", re.M)
_FINAL_OBJ = re.compile(r"^Objective value:\s+([-+0-9.eE]+)", re.M)
_FINAL_LB = re.compile(r"^Lower bound:\s+([-+0-9.eE]+)", re.M)


def final_bound(log: str, objective: float | None, maximize: bool, gap: float) -> tuple[str, float | None]:
    """(CBC's final result line, its final bound in the model's sense) from a CBC log.

    Only CBC's closing summary is read (never the intermediate "best possible" lines):
    "Lower bound" when it stopped early; when it proved optimality its bound lies within
    its stopping gap, so objective * (1 + gap) (maximization) bounds the optimum. CBC
    minimizes the negated objective of a maximization, which the summary's sign shows."""
    res = _RESULT.findall(log)
    result = res[-1].strip() if res else ""
    if objective is None or not result:
        return result, None
    tail = log[log.rfind("Result - ") :]
    obj_m, lb_m = _FINAL_OBJ.findall(tail), _FINAL_LB.findall(tail)
    sign = 1.0
    if obj_m and maximize and abs(float(obj_m[-1]) + objective) < abs(float(obj_m[-1]) - objective):
        sign = -1.0  # the summary is in CBC's minimization of -objective
    if result.startswith("Optimal"):
        slack = gap * max(abs(objective), 1e-9)
        return result, objective + slack if maximize else objective - slack
    if lb_m:
        return result, sign * float(lb_m[-1])
    return result, None


_LOG_LINE = re.compile(r"best solution ([-+0-9.eE]+), best possible ([-+0-9.eE]+)")


@contextlib.contextmanager
def _tail_progress(log: str, ctx: Context, maximize: bool):
    """While CBC runs (a subprocess), read its log and report incumbent and bound."""
    if not ctx.progress.show:
        yield
        return
    stop = threading.Event()
    sign = -1.0 if maximize else 1.0  # CBC minimizes the negated objective of a maximization

    def tail():
        while not stop.wait(1.0):
            try:
                found = _LOG_LINE.findall(Path(log).read_text(errors="replace"))
            except OSError:
                continue
            if found:
                inc, bnd = (sign * float(v) for v in found[-1])
                ctx.progress.update(incumbent=inc, bound=bnd)

    t = threading.Thread(target=tail, daemon=True)
    t.start()
    try:
        yield
    finally:
        stop.set()
        t.join(timeout=2)


def native_options(lim: Limits, opts: ExactOptions) -> dict:
    """PuLP's CBC command options for one run: the time limit (the time left less the
    reserve, at least 1 s), gap, threads, the seeds, then the user's raw params as CBC
    arguments."""
    seed = lim.seed % 2**31
    return {
        "timeLimit": lim.time_s,
        "gapRel": lim.gap,
        "threads": lim.threads,
        "options": [f"randomSeed {seed}", f"randomCbcSeed {max(1, seed)}"]
        + [f"{k} {v}" for k, v in (opts.params or {}).items()],
    }


def solve(b: Backend, model: MatrixModel, ctx: Context, opts: ExactOptions, start: np.ndarray | None) -> RawSolution:
    import pulp

    prob, xs = to_pulp(model)
    if start is not None:
        for v, s in zip(xs, start, strict=True):
            v.setInitialValue(float(s))
    with tempfile.TemporaryDirectory(prefix="cpo-cbc-") as tmp:
        log = opts.log_file or str(Path(tmp) / "cbc.log")
        native = b.options(ctx, opts)
        cmd = pulp.PULP_CBC_CMD(msg=bool(opts.verbose), warmStart=start is not None, logPath=log, **native)
        with _tail_progress(log, ctx, model.sense == "max"):
            prob.solve(cmd)
        text = Path(log).read_text(errors="replace") if Path(log).is_file() else ""
    sol_status = prob.sol_status  # 1 optimal, 2 feasible (stopped), 0 none, -1 infeasible, -2 unbounded
    has_sol = sol_status in (1, 2)
    x = np.array([v.value() or 0.0 for v in xs[: model.n_x]]) if has_sol else None
    obj = float(pulp.value(prob.objective)) if has_sol else None
    result, bound = final_bound(text, obj, model.sense == "max", float(ctx.gap))
    stopped = result.startswith("Stopped") or "time limit" in result.lower()
    if sol_status == 1 and not stopped:
        st = Status.OPTIMAL
    elif sol_status == -1:
        st = Status.INFEASIBLE
    elif has_sol:
        st = Status.TIME_LIMIT if stopped else Status.FEASIBLE
    else:
        st = Status.TIME_LIMIT if stopped else Status.ERROR
    msg = result or pulp.LpStatus.get(prob.status, str(prob.status))
    return RawSolution(st, x, obj, bound, msg, {"sol_status": sol_status})


@backend
class CbcBackend(Backend):
    """CBC 2.10 bundled with PuLP, on the sparse matrix model."""

    solver, packages = "cbc", ("pulp",)
    summary = "CBC 2.10 bundled with PuLP (PuLP, or Pyomo's cbc plugin)"
    time_floor = 1.0  # CBC takes whole seconds

    def native_options(self, lim: Limits, opts: ExactOptions) -> dict:
        return native_options(lim, opts)

    def solve(self, model, ctx: Context, opts: ExactOptions, start) -> RawSolution:
        return solve(self, model, ctx, opts, start)
