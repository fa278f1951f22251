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

from .backend import Backend, backend, reserve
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


def native_options(ctx: Context, opts: ExactOptions, nnz: int = 0) -> dict:
    """SCIP's parameters for one run: gap, seed, the time left (less the reserve and the
    time to free a model of ``nnz`` nonzeros), LP threads, then the user's raw params
    (which win)."""
    out: dict = {"limits/gap": float(ctx.gap), "randomization/randomseedshift": int(ctx.seed) % 2**31}
    remaining = ctx.deadline.remaining(floor=0.01)
    if remaining is not None:
        out["limits/time"] = float(max(remaining - reserve(remaining) - FREE_S_PER_NNZ * nnz, 0.01))
    if ctx.threads and ctx.threads > 1:
        out["lp/threads"] = int(ctx.threads)
    return out | {str(k): v for k, v in (opts.params or {}).items()}


def configure(m, ctx: Context, opts: ExactOptions, nnz: int = 0) -> None:
    """Quiet or file logging, gap, seed, time limit and threads of a pyscipopt Model
    (of ``nnz`` nonzeros)."""
    m.hideOutput(not opts.verbose)
    if opts.log_file:
        m.setLogfile(str(opts.log_file))
    for k, v in native_options(ctx, opts, nnz).items():
        m.setParam(k, v)


def solve(model: MatrixModel, ctx: Context, opts: ExactOptions, start: np.ndarray | None) -> RawSolution:
    import pyscipopt

    names = model.var_names()
    with tempfile.TemporaryDirectory(prefix="cpo-scip-") as tmp:
        path = Path(tmp) / "model.mps"
        write_model(model, str(path))
        m = pyscipopt.Model()
        m.hideOutput(True)
        m.readProblem(str(path))
    configure(m, ctx, opts, model.nnz)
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

    def options(self, ctx: Context, opts: ExactOptions) -> dict:
        return native_options(ctx, opts)

    def solve(self, model, ctx: Context, opts: ExactOptions, start) -> RawSolution:
        return solve(model, ctx, opts, start)
