"""SCIP through pyscipopt (the direct path): the model goes over as an MPS file written by
HiGHS's C++ writer, which is much faster than adding millions of terms from Python.

SCIP's log never goes to a pipe: it is silent, or written to the log file, or (verbose)
printed to the terminal. Progress is reported from an event handler.
"""

from __future__ import annotations

import math
import tempfile
import time
from pathlib import Path

import numpy as np

from cpo.core.errors import InputError
from cpo.models.highs_model import write_model
from cpo.models.matrix import MatrixModel

from .backend import Backend, Limits, backend
from .options import Context, ExactOptions, RawSolution
from .result import Status

# SCIP's status -> (Status, termination); others: feasible with a solution, else an error.
# "userinterrupt" is cpo's own stop at the deadline (any other interrupt raises
# KeyboardInterrupt); a gap limit is optimal within the gap, and says so.
STATUS = {
    "optimal": (Status.OPTIMAL, None),
    "gaplimit": (Status.OPTIMAL, "gap-reached"),
    "infeasible": (Status.INFEASIBLE, "infeasible"),
    "timelimit": (Status.TIME_LIMIT, "time-limit"),
    "userinterrupt": (Status.TIME_LIMIT, "time-limit"),
    "nodelimit": (Status.TIME_LIMIT, "node-limit"),
    "totalnodelimit": (Status.TIME_LIMIT, "node-limit"),
    "stallnodelimit": (Status.TIME_LIMIT, "node-limit"),
    "sollimit": (Status.TIME_LIMIT, "work-limit"),
    "bestsollimit": (Status.TIME_LIMIT, "work-limit"),
}


def progress_handler(ctx: Context):
    """A pyscipopt event handler reporting incumbent and bound to ``ctx.progress``."""
    import pyscipopt

    class _Progress(pyscipopt.Eventhdlr):
        last = 0.0

        def eventinit(self):
            self.model.catchEvent(pyscipopt.SCIP_EVENTTYPE.BESTSOLFOUND, self)
            self.model.catchEvent(pyscipopt.SCIP_EVENTTYPE.NODESOLVED, self)

        def eventexit(self):
            self.model.dropEvent(pyscipopt.SCIP_EVENTTYPE.BESTSOLFOUND, self)
            self.model.dropEvent(pyscipopt.SCIP_EVENTTYPE.NODESOLVED, self)

        def eventexec(self, event):  # noqa: ARG002 (pyscipopt's signature)
            now = time.perf_counter()
            if now - self.last < 0.5:
                return {}
            self.last = now
            m = self.model
            inc = m.getPrimalbound() if m.getNSols() else None
            ctx.progress.update(incumbent=inc, bound=m.getDualbound())
            return {}

    return _Progress()


# Seconds per nonzero kept back for freeing SCIP's model after the solve, which does not
# count in SCIP's time: 4.2 s for tractor-scraper-128 n = 10 (9,010,983 nonzeros) on the
# 2-core machine, twice that here
FREE_S_PER_NNZ = 1e-6


def native_options(lim: Limits, opts: ExactOptions) -> dict:
    """SCIP's parameters for one run: gap, seed, the time limit (the time left less the
    reserve and the time to free the model), LP threads, then the user's raw params (which
    win)."""
    out: dict = {"limits/gap": lim.gap, "randomization/randomseedshift": lim.seed % 2**31}
    if lim.time_s is not None:
        out["limits/time"] = lim.time_s
    if lim.threads and lim.threads > 1:
        out["lp/threads"] = lim.threads
    return out | {str(k): v for k, v in (opts.params or {}).items()}


def configure(m, b: Backend, ctx: Context, opts: ExactOptions, nnz: int = 0) -> None:
    """Quiet or file logging, gap, seed, time limit and threads of a pyscipopt Model (of
    ``nnz`` nonzeros, whose freeing SCIP's clock does not count): the backend ``b``'s
    native options."""
    m.hideOutput(not opts.verbose)
    if opts.log_file:
        m.setLogfile(str(opts.log_file))
    for k, v in b.native_options(b.limits(ctx, hold_s=FREE_S_PER_NNZ * nnz), opts).items():
        m.setParam(k, v)


def solve(b: Backend, model: MatrixModel, ctx: Context, opts: ExactOptions, start: np.ndarray | None) -> RawSolution:
    import pyscipopt

    names = model.var_names()
    with tempfile.TemporaryDirectory(prefix="cpo-scip-") as tmp:
        path = Path(tmp) / "model.mps"
        write_model(model, str(path))
        m = pyscipopt.Model()
        m.hideOutput(True)
        m.readProblem(str(path))
    configure(m, b, ctx, opts, model.nnz)
    by_name = {v.name: v for v in m.getVars()}
    xs = [by_name[n] for n in names[: model.n_x]]
    if model.sense == "max" and m.getObjectiveSense() != "maximize":
        m.setMaximize()  # MPS carries OBJSENSE, but be explicit
    if start is not None:
        sol = m.createSol()
        for n, v in zip(names, start, strict=True):
            m.setSolVal(sol, by_name[n], float(v))
        m.addSol(sol, free=True)
    m.includeEventhdlr(progress_handler(ctx), "cpo-progress", "reports incumbent and bound")
    m.optimize()
    status = m.getStatus()
    if status == "userinterrupt" and not ctx.deadline.expired():
        raise KeyboardInterrupt
    n_sols = m.getNSols()
    x = obj = None
    if n_sols > 0:
        best = m.getBestSol()
        x = np.array([m.getSolVal(best, v) for v in xs])
        obj = float(m.getSolObjVal(best))
    bound = float(m.getDualbound())
    if not np.isfinite(bound):
        bound = None
    st, term = STATUS.get(status, (Status.FEASIBLE if n_sols else Status.ERROR, None))
    stats = {"nodes": int(m.getNNodes()), "n_solutions": int(n_sols)}
    return RawSolution(st, x, obj, bound, status, stats, term)


@backend
class ScipBackend(Backend):
    """SCIP on the sparse matrix model (pyscipopt, over an MPS file)."""

    solver, packages = "scip", ("pyscipopt",)
    summary = "SCIP (pyscipopt, or Pyomo's scip_direct)"

    @classmethod
    def check_params(cls, params: dict) -> None:
        import pyscipopt

        m = pyscipopt.Model()
        m.hideOutput()
        for key, value in params.items():
            if isinstance(value, float) and not math.isfinite(value):
                raise InputError(f"params.{key}: SCIP parameters take finite numbers, got {value}")
            try:
                m.setParam(str(key), value)
            except (KeyError, ValueError, TypeError, LookupError) as e:
                raise InputError(f"params.{key} = {value!r}: SCIP refuses it ({e})") from None

    def native_options(self, lim: Limits, opts: ExactOptions) -> dict:
        return native_options(lim, opts)

    def solve(self, model, ctx: Context, opts: ExactOptions, start) -> RawSolution:
        return solve(self, model, ctx, opts, start)
