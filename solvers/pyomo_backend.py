"""Solving the Pyomo models: HiGHS and SCIP through Pyomo's direct interfaces
(pyomo.contrib.solver: ``highs``, ``scip_direct``) and CBC through Pyomo's ``cbc``
plugin with the binary PuLP bundles.

Pyomo's direct interfaces capture the solver's output through a pipe read by a Python
thread; a solver that holds the interpreter lock while it fills that pipe (SCIP through
pyscipopt does) blocks forever once the log passes the pipe's 64 KiB. So no solver log
ever goes to that pipe here: HiGHS logs to the log file or not at all; SCIP runs quiet with
its log in the log file, and Pyomo's capture is replaced, for the solve, by file
descriptors 1 and 2 pointing at the log file (or /dev/null), which also takes what the LP
solver prints directly (``display/lpinfo``)."""

from __future__ import annotations

import contextlib
import math
import os
import sys
import threading

import numpy as np

from cpo.core.errors import SolverError
from cpo.models.highs_model import new_highs

from .backend import Backend, Limits, backend
from .cbc_backend import CbcBackend
from .highs_backend import HighsBackend
from .options import Context, ExactOptions, RawSolution
from .result import Status
from .scip_backend import ScipBackend


def _x_values(m) -> np.ndarray:
    import pyomo.environ as pyo

    return np.array([pyo.value(m.x[p], exception=False) or 0.0 for p in m.P])


def _set_start(m, start: np.ndarray) -> None:
    for p in m.P:
        m.x[p].set_value(float(start[p]))


def _only_x_discrete(m) -> bool:
    """Whether the pose choices x are the model's only discrete variables (then a start
    given for x alone is complete)."""
    import pyomo.environ as pyo

    return all(v.parent_component() is m.x for v in m.component_data_objects(pyo.Var) if not v.is_continuous())


@contextlib.contextmanager
def _fds_to(path: str | None):
    """File descriptors 1 and 2 redirected to ``path`` (appended; /dev/null if None)."""
    sys.stdout.flush()
    sys.stderr.flush()
    saved = os.dup(1), os.dup(2)
    target = os.open(path or os.devnull, os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o644)
    try:
        os.dup2(target, 1)
        os.dup2(target, 2)
        yield
    finally:
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for fd in (*saved, target):
            os.close(fd)


_SCIP_LOCK = threading.Lock()


def _file_logged_scip(log_file: str | None, verbose: bool):
    """Pyomo's scip_direct with SCIP's output kept off Pyomo's pipe: quiet, its log in
    ``log_file`` (if given) and fds 1 and 2 on that file during the solve; ``verbose``
    leaves SCIP's output on the terminal."""
    from pyomo.contrib.solver.solvers.scip import scip_direct

    class _Quiet:
        """Delegates to a pyscipopt Model, keeping its messages off stdout."""

        def __init__(self, model):
            self._model = model

        def hideOutput(self, quiet=True):  # noqa: ARG002 (pyscipopt's signature)
            self._model.hideOutput(not verbose)
            if log_file:
                self._model.setLogfile(str(log_file))

        def __getattr__(self, name):
            return getattr(self._model, name)

    class _FileLoggedScip(scip_direct.ScipDirect):
        def _create_solver_model(self, model, config):
            scip_model, loader, has_obj = super()._create_solver_model(model, config)
            return _Quiet(scip_model), loader, has_obj

        def solve(self, model, **kwds):
            if verbose:
                return super().solve(model, **kwds)
            with _SCIP_LOCK:
                original = scip_direct.capture_output
                scip_direct.capture_output = lambda *_a, **_k: _fds_to(log_file)
                try:
                    return super().solve(model, **kwds)
                finally:
                    scip_direct.capture_output = original

    return _FileLoggedScip()


def _contrib_options(lim: Limits, own: dict, opts: ExactOptions) -> dict:
    """The keywords of a Pyomo (contrib) solve() for one run: gap, the time limit, threads,
    and the solver's own options (``own``: seed, logging; then the user's raw params, which
    win)."""
    kw: dict = {
        "load_solutions": False,
        "raise_exception_on_nonoptimal_result": False,
        "rel_gap": lim.gap,
        "tee": False,
    }
    if lim.time_s is not None:
        kw["time_limit"] = lim.time_s
    if lim.threads:
        kw["threads"] = lim.threads
    kw["solver_options"] = own | dict(opts.params or {})
    return kw


def _solve_contrib(m, s, kw: dict, ctx: Context) -> RawSolution:
    """Solve the Pyomo model ``m`` with the contrib solver ``s`` and the keywords ``kw``."""
    import pyomo.environ as pyo
    from pyomo.contrib.solver.common.results import SolutionStatus, TerminationCondition

    res = s.solve(m, **kw)
    tc = res.termination_condition
    has_sol = res.solution_status in (SolutionStatus.feasible, SolutionStatus.optimal)
    x = obj = None
    if has_sol:
        res.solution_loader.load_vars()
        x = _x_values(m)
        obj = float(res.incumbent_objective) if res.incumbent_objective is not None else float(pyo.value(m.objective))
    bound = res.objective_bound
    bound = float(bound) if bound is not None and math.isfinite(bound) else None
    ctx.progress.update(incumbent=obj, bound=bound, force=True)
    if tc == TerminationCondition.convergenceCriteriaSatisfied:
        st = Status.OPTIMAL
    elif tc in (TerminationCondition.provenInfeasible, TerminationCondition.locallyInfeasible):
        st = Status.INFEASIBLE
    elif tc in (
        TerminationCondition.maxTimeLimit,
        TerminationCondition.iterationLimit,
        TerminationCondition.interrupted,
    ):
        st = Status.TIME_LIMIT
    else:
        st = Status.FEASIBLE if has_sol else Status.ERROR
    term = {
        TerminationCondition.maxTimeLimit: "time-limit",
        TerminationCondition.iterationLimit: "work-limit",
        TerminationCondition.interrupted: "time-limit" if ctx.deadline.expired() else "interrupted",
        TerminationCondition.provenInfeasible: "infeasible",
        TerminationCondition.locallyInfeasible: "infeasible",
    }.get(tc)
    return RawSolution(st, x, obj, bound, str(tc), {}, term)


def _cbc_options(lim: Limits, opts: ExactOptions) -> dict:
    """CBC's options through Pyomo's cbc plugin: gap, seed, the time limit, threads, then the
    user's raw params (which win)."""
    out: dict = {"ratio": lim.gap, "randomSeed": lim.seed % 2**31}
    if lim.time_s is not None:
        out["sec"] = lim.time_s
        out["timeMode"] = "elapsed"
    if lim.threads:
        out["threads"] = lim.threads
    return out | {str(k): v for k, v in (opts.params or {}).items()}


def _solve_cbc(m, lim: Limits, opts: ExactOptions, start: np.ndarray | None) -> RawSolution:
    import pulp
    import pyomo.environ as pyo
    from pyomo.opt import SolverStatus, TerminationCondition

    s = pyo.SolverFactory("cbc", executable=pulp.PULP_CBC_CMD().path)
    if not s.available(exception_flag=False):
        raise SolverError("the CBC binary bundled with PuLP is not usable here")
    for k, v in _cbc_options(lim, opts).items():
        s.options[k] = v
    if start is not None:
        _set_start(m, start)
    res = s.solve(m, tee=bool(opts.verbose), load_solutions=False, warmstart=start is not None, logfile=opts.log_file)
    tc = res.solver.termination_condition
    has_sol = len(res.solution) > 0 and tc != TerminationCondition.infeasible
    x = obj = None
    if has_sol:
        m.solutions.load_from(res)
        x = _x_values(m)
        obj = float(pyo.value(m.objective))
    bound = None
    try:
        lb, ub = res.problem.lower_bound, res.problem.upper_bound
        bound = float(ub if m.objective.sense == pyo.maximize else lb)
        if not math.isfinite(bound):
            bound = None
    except (TypeError, ValueError, AttributeError):
        bound = None
    if tc == TerminationCondition.optimal and res.solver.status == SolverStatus.ok:
        st = Status.OPTIMAL
        if obj is not None:  # CBC proved optimality within its ratio gap
            slack = lim.gap * max(abs(obj), 1e-9)
            bound = obj + slack if m.objective.sense == pyo.maximize else obj - slack
    elif tc == TerminationCondition.infeasible:
        st = Status.INFEASIBLE
    elif tc in (TerminationCondition.maxTimeLimit, TerminationCondition.maxIterations):
        st = Status.TIME_LIMIT
    else:
        st = Status.FEASIBLE if has_sol else Status.ERROR
    term = {
        TerminationCondition.maxTimeLimit: "time-limit",
        TerminationCondition.maxIterations: "work-limit",
        TerminationCondition.infeasible: "infeasible",
    }.get(tc)
    return RawSolution(st, x, obj, bound, str(tc), {}, term)


class _PyomoBackend(Backend):
    """A MIP solver through its Pyomo interface (the modelling layer of record); each
    subclass also takes the declarations of the solver's matrix backend (summary, threads,
    parameters after fixing, its check of raw parameters)."""

    path = "pyomo"


@backend
class PyomoHighs(_PyomoBackend, HighsBackend):
    solver, packages = "highs", ("highspy", "pyomo")

    def native_options(self, lim: Limits, opts: ExactOptions) -> dict:
        own = {"random_seed": lim.seed, "output_flag": bool(opts.verbose or opts.log_file)}
        own["log_to_console"] = bool(opts.verbose)
        if opts.log_file:
            own["log_file"] = str(opts.log_file)
        return _contrib_options(lim, own, opts)

    def solve(self, model, ctx: Context, opts: ExactOptions, start) -> RawSolution:  # noqa: ARG002
        """(Pyomo's highs interface takes no start: HiGHS starts from the LP.)"""
        from pyomo.contrib.solver.common.factory import SolverFactory

        kw = self.options(ctx, opts)
        new_highs(ctx.threads)  # the first Highs of a process prints a banner: take it here, silently
        return _solve_contrib(model, SolverFactory("highs"), kw, ctx)


@backend
class PyomoScip(_PyomoBackend, ScipBackend):
    solver, packages = "scip", ("pyscipopt", "pyomo")

    def native_options(self, lim: Limits, opts: ExactOptions) -> dict:
        return _contrib_options(lim, {"randomization/randomseedshift": lim.seed % 2**31}, opts)

    def solve(self, model, ctx: Context, opts: ExactOptions, start) -> RawSolution:
        kw = self.options(ctx, opts)
        s = _file_logged_scip(opts.log_file, opts.verbose)
        if start is not None and _only_x_discrete(model):
            _set_start(model, start)
            kw["warmstart_discrete_vars"] = True
        return _solve_contrib(model, s, kw, ctx)


@backend
class PyomoCbc(_PyomoBackend, CbcBackend):
    solver, packages = "cbc", ("pulp", "pyomo")

    def native_options(self, lim: Limits, opts: ExactOptions) -> dict:
        return _cbc_options(lim, opts)

    def solve(self, model, ctx: Context, opts: ExactOptions, start) -> RawSolution:
        return _solve_cbc(model, self.limits(ctx), opts, start)
