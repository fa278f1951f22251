"""The ``minlp`` method: the continuous-orientation MINLP of :mod:`cpo.models.minlp` solved by
SCIP through Pyomo, the reference model and test oracle for small instances (toys cut from
an instance with ``Instance.cut``); at scale use ``refine``.

SCIP runs in a child process (:mod:`cpo.solvers.isolation`): PySCIPOpt's wheel can abort
the whole process inside SCIP's NLP heuristics, which then becomes an ``error`` Result. Its
Ipopt reads an options file with ``mumps_pivot_order 0``, the known workaround
(scipopt/scip#211). SCIP's log goes to the log file or nowhere, never to a pipe. The
solution is polished by exact coordinate ascent and re-evaluated with the instance's rule;
with ``margin`` 0 SCIP's dual bound bounds the continuous optimum. The MINLP has the mounts'
boxes and lines of sight but not the grid's pose filters (cov_min, the self-occlusion share
of the image: not algebraic), which ``refine`` obeys: its optimum may use a camera the grid
would have rejected.
"""

from __future__ import annotations

import dataclasses
import os
import tempfile
from dataclasses import dataclass

from cpo.core.errors import InputError
from cpo.generators.continuous import continuous_model
from cpo.models import minlp
from cpo.models.minlp import pairs_of
from cpo.models.problem import Model, ModelKind

from .continuous import ascend
from .details import MinlpDetails
from .isolation import run_isolated
from .options import Context
from .pyomo_backend import _file_logged_scip
from .registry import MethodBase, method
from .result import Result, Status
from .settle import settle


@dataclass(frozen=True)
class MinlpOptions:
    """margin: shrink every tangent of the view by this much (SCIP then cannot park points
    exactly on an edge; the bound is then no bound); cuts: the capacity and conflict cuts;
    max_pairs: refuse models with more line-of-sight pairs; log_file: SCIP's log."""

    margin: float = 0.0
    cuts: bool = True
    max_pairs: int = 5_000
    log_file: str | None = None

    def __post_init__(self):
        if not 0 <= self.margin < 0.1:
            raise InputError(f"minlp margin must be in [0, 0.1), got {self.margin}")


STATUS = {
    "optimal": Status.OPTIMAL,
    "gaplimit": Status.OPTIMAL,
    "timelimit": Status.TIME_LIMIT,
    "infeasible": Status.INFEASIBLE,
    "userinterrupt": Status.TIME_LIMIT,
}


def _solve_in_child(model, n: int, opts: MinlpOptions, time_limit: float | None, gap: float, seed: int) -> dict:
    """Build and solve the MINLP (runs in the child process); returns plain values."""
    import pyomo.environ as pyo
    from pyomo.contrib.solver.common.results import SolutionStatus

    m = minlp.build(model, n, margin=opts.margin, cuts=opts.cuts, max_pairs=opts.max_pairs)
    with tempfile.TemporaryDirectory(prefix="cpo-minlp-") as tmp:
        optfile = os.path.join(tmp, "ipopt.opt")
        with open(optfile, "w") as fh:
            fh.write("mumps_pivot_order 0\n")
        s = _file_logged_scip(opts.log_file, False)
        kw = {
            "load_solutions": False,
            "raise_exception_on_nonoptimal_result": False,
            "rel_gap": float(gap),
            "tee": False,
            "solver_options": {"randomization/randomseedshift": int(seed) % 2**31, "nlpi/ipopt/optfile": optfile},
        }
        if time_limit is not None:
            kw["time_limit"] = float(time_limit)
        try:
            res = s.solve(m, **kw)
        except KeyError:  # a SCIP built without Ipopt has no such parameter
            kw["solver_options"].pop("nlpi/ipopt/optfile")
            res = s.solve(m, **kw)
    has = res.solution_status in (SolutionStatus.feasible, SolutionStatus.optimal)
    if has:
        res.solution_loader.load_vars()
    bound = res.objective_bound
    return {
        "status": str(res.termination_condition).split(".")[-1],
        "cams": minlp.solution(m) if has else [],
        "objective": float(pyo.value(m.objective)) if has else None,
        "bound": float(bound) if bound is not None else None,
        "n_pairs": len(m.P),
        "n_conflicts": len(m.C) if hasattr(m, "C") else 0,
    }


def run_minlp(instance, spec: Model, opts: MinlpOptions, ctx: Context) -> Result:
    import math

    model = continuous_model(instance)
    n_pairs = len(pairs_of(model)[0])
    if n_pairs > opts.max_pairs:
        raise InputError(
            f"the MINLP of {instance.name!r} would have {n_pairs} line-of-sight pairs, more than {opts.max_pairs}: "
            "use the refine method at this size, or cut a toy (Instance.cut)"
        )
    left = ctx.deadline.remaining()
    out = run_isolated(
        _solve_in_child,
        model,
        spec.n,
        opts,
        None if left is None else max(left - 2.0, 1.0),
        ctx.gap,
        ctx.seed,
        timeout=None if left is None else left + 60,
    )
    cspec = dataclasses.replace(spec, continuous=True)
    if not out.ok:
        return settle(
            instance,
            cspec,
            method="minlp",
            cameras=(),
            status=Status.ERROR,
            solved=False,
            started=ctx.deadline.start,
            seed=ctx.seed,
            params=dataclasses.asdict(opts),
            extra={"solver_message": out.error},
        )
    v = out.value
    tc = v["status"]
    status = {
        "convergenceCriteriaSatisfied": Status.OPTIMAL,
        "maxTimeLimit": Status.TIME_LIMIT,
        "provenInfeasible": Status.INFEASIBLE,
    }.get(tc, Status.FEASIBLE if v["cams"] else Status.ERROR)
    cams = ascend(model, v["cams"]) if v["cams"] else []
    bound = v["bound"] if opts.margin == 0 and v["bound"] is not None and math.isfinite(v["bound"]) else None
    return settle(
        instance,
        cspec,
        method="minlp",
        cameras=[model.camera_of(m, y, p, source="minlp") for m, y, p in cams],
        status=status,
        solved=bool(cams),
        bounds={"SCIP (MINLP)": bound},
        gap=ctx.gap,
        started=ctx.deadline.start,
        seed=ctx.seed,
        params={"n": spec.n, **dataclasses.asdict(opts), "time_limit": ctx.deadline.user_limit},
        extra={
            "solver_message": tc,
            "minlp_objective": v["objective"],
            "minlp_bound": v["bound"],
            "n_pairs": v["n_pairs"],
            "n_conflicts": v["n_conflicts"],
            "polished": cams != v["cams"],
        },
    )


@method
class Minlp(MethodBase):
    """the continuous-orientation MINLP by SCIP through Pyomo (small instances; child process)"""

    name, family, models, options = (
        "minlp",
        "continuous",
        (ModelKind.MAX_COVERAGE_CONTINUOUS, ModelKind.MAX_COVERAGE),
        MinlpOptions,
    )

    details = MinlpDetails

    def run(self, instance, spec, options, ctx):
        return run_minlp(instance, spec, options, ctx)
