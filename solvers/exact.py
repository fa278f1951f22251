"""The exact MIP methods: reduce, warm start, build (Pyomo or the matrix path), solve within
the whole call's deadline, map back to pose ids, settle.

Methods: one per registered backend's solver name (:mod:`cpo.solvers.backend`): ``highs``,
``scip``, ``cbc`` (PuLP's bundled CBC), each through Pyomo or directly
(:func:`cpo.models.paths.choose_path`), and ``cvxpy-highs``, ``cvxpy-scip``; a backend
registered later (a user's file) makes its method when it is registered. A time limit
always returns the best solution found (at worst the warm start).
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np
import scipy.sparse as sp

from cpo.core.errors import InputError
from cpo.core.quality import greedy_marginals, quality_check
from cpo.models import pyomo_model
from cpo.models.matrix import FORMULATIONS, build_matrix, solution_vector
from cpo.models.objective import Objective
from cpo.models.paths import choose_path
from cpo.models.problem import Model
from cpo.models.reductions import Reduced, reduce_problem
from cpo.models.specs import MODELS

from . import cbc_backend, cvxpy_backend, highs_backend, pyomo_backend, scip_backend  # noqa: F401 (they register)
from .backend import Backend, backends_of, first_backend, get_backend, on_new_solver, paths
from .bounds import lagrangian_bound
from .concave_lp import applies as concave_applies
from .concave_lp import concave_prices
from .details import ExactDetails
from .greedy import greedy_max_coverage, greedy_set_cover
from .local_search import iterated_swap_search, swap_local_search
from .lp_fixing import applies, central_prices, keep_columns, lp_prices
from .options import WORK_BUDGETS, Context, ExactOptions, RawSolution
from .registry import MethodBase, method
from .result import Result, Status
from .settle import settle

BUILTIN_ORDER = ("highs", "scip", "cbc", "cvxpy-highs", "cvxpy-scip")  # the methods' order in listings


def mip_kinds() -> tuple[str, ...]:
    """The model kinds the exact methods solve: every registered kind
    (:func:`cpo.models.specs.register_model`) whose formulation has rows in
    :mod:`cpo.models.matrix` (read when asked, so a kind registered later is solved too)."""
    return tuple(k for k, (cls, select) in MODELS.items() if cls(**select).formulation in FORMULATIONS)


def _value(red: Reduced, spec: Model, cols) -> float:
    """The reduced objective of a selection of reduced columns (higher is better)."""
    return Objective(spec).score(red.A, red.weights, cols, red.costs)


def _feasible(red: Reduced, spec: Model, cols) -> bool:
    return Objective(spec).feasible(red.A, red.weights, cols, red.total_weight)


def _trivial(red: Reduced, spec: Model) -> float | None:
    """The reduced problem's trivial bound (every point seen by as many of the n cameras as
    poses see it), which equals the instance's: the reductions are exact."""
    seen_by = np.diff(sp.csr_matrix(red.A).indptr)
    return Objective(spec).trivial_bound(red.weights, seen_by)


def warm_start(
    red: Reduced,
    spec: Model,
    restarts: int,
    given=None,
    fixed=(),
    deadline=None,
    seed: int = 0,
    progress=None,
) -> tuple[list[int] | None, dict]:
    """A feasible heuristic solution of the reduced problem (reduced column indices), or
    None, and what the search did: greedy, then (max coverage without a budget) iterated
    swap search with a budget of ``restarts`` restarts (work, not seconds: the same start
    on any machine); ``given`` (reduced columns) is completed greedily, improved and used
    when better; ``fixed`` columns are in every candidate. ``deadline``: the whole call's
    cap only (stats["time_limit_hit"] says whether it cut the search). progress: the solve's
    progress line (each better value is shown); the swap searches stop at the trivial bound."""
    pos = red.positions if spec.one_per_position else None
    ceiling = _trivial(red, spec) if spec.maximize else None

    def shown(value: float) -> None:
        if progress is not None:
            progress.update(incumbent=value, note="warm start: swap search")

    swap = spec.swappable
    true = spec.view_marginals  # what the swaps optimize (None: a point counts once)
    fixed = [int(c) for c in fixed]
    search = {"marginals": true, "deadline": deadline, "near": red.near, "ceiling": ceiling, "on_best": shown}
    best, stats = None, {"restarts": 0, "time_limit_hit": False}
    if not fixed:
        if spec.covers:
            need = None if spec.p >= 1.0 else spec.p * red.total_weight
            cols = greedy_set_cover(red.A, red.weights, red.costs, need, pos, near=red.near)
        else:
            marg = greedy_marginals(spec)
            cols = greedy_max_coverage(red.A, red.weights, spec.n, pos, red.costs, spec.budget, marg, near=red.near)
            if cols and _feasible(red, spec, cols):
                shown(_value(red, spec, cols))
            if swap and cols:
                cols, st = iterated_swap_search(red.A, red.weights, cols, pos, restarts=restarts, seed=seed, **search)
                stats = {"restarts": st["restarts"], "stopped": st["stopped"], "time_limit_hit": st["time_limit_hit"]}
        best = cols if _feasible(red, spec, cols) else None
    if given is not None and len(given):
        g = list(given)
        if not spec.covers and len(g) < spec.n:
            marg = greedy_marginals(spec)
            g = greedy_max_coverage(
                red.A, red.weights, spec.n, pos, red.costs, spec.budget, marg, initial=g, near=red.near
            )
        if swap and g:
            g, st = swap_local_search(red.A, red.weights, g, pos, fixed=fixed, **search)
            stats["time_limit_hit"] = stats["time_limit_hit"] or st["time_limit_hit"]
        if (
            set(fixed) <= set(g)
            and _feasible(red, spec, g)
            and (best is None or _value(red, spec, g) > _value(red, spec, best))
        ):
            best = g
    return best, stats


def solve_exact(instance, spec: Model, solver: str, opts: ExactOptions, ctx: Context) -> Result:
    """Solve ``spec`` on ``instance`` with the MIP solver ``solver`` (see the module docstring)."""
    t0 = ctx.deadline.start
    timings: dict[str, float] = {}
    t = time.perf_counter()
    red = reduce_problem(instance, spec)
    fixed = [int(p) for p in opts.fixed]
    if fixed and len(red.from_original(fixed)) < len(set(fixed)):
        # a fixed pose was reduced away (identical to, or dominated by, another): keep every pose
        red = reduce_problem(instance, dataclasses.replace(spec, reduce=False))
    fixed_cols = red.from_original(fixed) if fixed else np.zeros(0, np.int64)
    if len(fixed_cols) != len(set(fixed)):
        raise InputError(
            f"fixed poses {sorted(set(fixed) - set(red.to_original(fixed_cols)))} see no point the model "
            "counts, or are not poses of this instance"
        )
    timings["reduce"] = round(time.perf_counter() - t, 4)
    path = choose_path(opts.path, matrix_only="pyomo" not in paths(solver))
    get_backend(solver, path)  # refused here, before any work, when it cannot run
    t = time.perf_counter()
    fixing = _fixing_applies(red, spec, opts, fixed)
    # the LP-guided search after the LP improves the start more cheaply: fewer restarts first
    restarts = opts.warm_restarts_fixing if fixing else opts.warm_restarts
    given = red.from_original(list(fixed) + list(opts.start or ())) if (opts.start or fixed) else None
    if spec.maximize:  # the bound shown while the warm start searches
        ctx.progress.update(bound=_trivial(red, spec), note="warm start")
    start_cols, ws = warm_start(red, spec, restarts, given, fixed_cols, ctx.deadline, ctx.seed, ctx.progress)
    work = {"warm_start": ws}
    timings["warm_start"] = round(time.perf_counter() - t, 4)
    if start_cols is not None:
        ctx.progress.update(incumbent=_value(red, spec, start_cols) * (1 if spec.maximize else -1), note="warm start")
    lp_bound, extra_bounds = None, {}
    if (
        start_cols is not None
        and spec.counts_views
        and spec.budget is None
        and spec.cost_column is None
        and not fixing  # the fixing's cutting-plane LP bounds it more tightly
    ):
        proven = _lagrangian(instance, spec, red, start_cols, solver, opts, ctx, timings, work, extra_bounds)
        if proven is not None:
            return proven
    if start_cols is not None and fixing:
        t = time.perf_counter()
        red, start_cols, lp_bound, proven = _fix(red, spec, start_cols, ctx, opts, work)
        timings["lp_fixing"] = round(time.perf_counter() - t, 4)
        path = choose_path(opts.path, matrix_only="pyomo" not in paths(solver))
        if proven:
            raw = RawSolution(
                Status.OPTIMAL,
                _x_of(red, start_cols),
                _value(red, spec, start_cols),
                lp_bound,
                "the LP relaxation proves the warm start optimal",
            )
            size = {"n_vars": 0, "n_constraints": 0}
            return _settle_exact(
                instance, spec, red, raw, solver, "lp", opts, ctx, t0, timings, size, start_cols, lp_bound, None, work
            )
        opts = _after_fixing(solver, opts)
    if ctx.deadline.expired():  # no model is built that no solver will run
        raw = RawSolution(Status.TIME_LIMIT, None, None, None, "the time limit ran out before the solver started")
        size = {"n_vars": 0, "n_constraints": 0}
    else:
        t = time.perf_counter()
        model, x0, size = _model(red, spec, path, fixed_cols, start_cols)
        timings["build"] = round(time.perf_counter() - t, 4)
        t = time.perf_counter()
        start = x0 if (opts.warm_start and start_cols is not None) else None
        raw = get_backend(solver, path).solve(model, ctx, opts, start)
        timings["solve"] = round(time.perf_counter() - t, 4)
    ctx.progress.close()
    return _settle_exact(
        instance, spec, red, raw, solver, path, opts, ctx, t0, timings, size, start_cols, lp_bound, extra_bounds, work
    )


def fixed_problem(instance, spec: Model, ctx: Context, opts: ExactOptions | None = None):
    """The problem ``solve_exact`` hands its MIP solver on compact max coverage: the exact
    reductions, then LP reduced-cost fixing against the warm start (improved by the
    LP-guided search), as (Reduced, {"incumbent", "incumbent_poses", "lp_bound", "kept_poses",
    "of_poses", "proven"}); the incumbent's poses are kept, so the problem's optimum is the
    instance's. For ``cpo export --reduced``."""
    opts = opts or ExactOptions(fixing="on")
    if not spec.lp_fixable:
        raise InputError(f"--reduced exports max coverage with n cameras (LP fixing applies to it), not {spec.kind}")
    red = reduce_problem(instance, spec)
    start_cols, _ = warm_start(red, spec, opts.warm_restarts_fixing, None, (), ctx.deadline, ctx.seed, ctx.progress)
    if start_cols is None:
        raise InputError("no warm start: the instance has fewer usable mounts than n cameras")
    of = red.n_poses
    sub, cols, lp_bound, proven = _fix(red, spec, start_cols, ctx, opts, {})
    return sub, {
        "incumbent": _value(sub, spec, cols),
        "incumbent_poses": sub.to_original(cols),
        "lp_bound": lp_bound,
        "kept_poses": sub.n_poses,
        "of_poses": of,
        "proven": bool(proven),
    }


def _lagrangian(instance, spec, red, start_cols, solver, opts, ctx, timings, work, extra_bounds):
    """k-coverage: the LP of a large model can outlast the limit, so a Lagrangian (LP dual)
    bound first, which may prove the warm start optimal without the MIP (its settled
    Result; else None and the bound is in ``extra_bounds``)."""
    t = time.perf_counter()
    lag, lst = lagrangian_bound(
        red.A, red.weights, spec.marginal_values, spec.n, start_cols, opts.lagrangian_iterations, ctx.deadline
    )
    work["lagrangian"] = {k: lst[k] for k in ("iterations", "time_limit_hit")}
    timings["lagrangian_bound"] = round(time.perf_counter() - t, 4)
    extra_bounds["Lagrangian (LP dual)"] = lag
    value = _value(red, spec, start_cols)
    ctx.progress.update(incumbent=value, bound=lag, note="Lagrangian bound")
    if lag - value > ctx.gap * max(abs(value), 1e-9):
        return None
    raw = RawSolution(
        Status.OPTIMAL, _x_of(red, start_cols), value, lag, "the Lagrangian bound proves the warm start optimal"
    )
    size = {"n_vars": 0, "n_constraints": 0}
    args = (instance, spec, red, raw, solver, "lagrangian", opts, ctx, ctx.deadline.start, timings, size, start_cols)
    return _settle_exact(*args, None, extra_bounds, work)


def _model(red: Reduced, spec: Model, path: str, fixed_cols, start_cols):
    """The model on the chosen path (Pyomo or matrix) with the fixed poses fixed, the warm
    start as the solver's start vector, and its size."""
    if path == "pyomo":
        model = pyomo_model(red, spec)
        for c in fixed_cols:
            model.x[int(c)].fix(1)
        x0 = np.zeros(red.n_poses)
        if start_cols is not None:
            x0[start_cols] = 1.0
        return model, x0, {"n_vars": model.nvariables(), "n_constraints": model.nconstraints()}
    model = build_matrix(red, spec)
    model.lb[fixed_cols] = 1.0
    x0 = solution_vector(model, red, spec, start_cols) if start_cols is not None else None
    return model, x0, {"n_vars": model.n_vars, "n_constraints": model.n_rows, "nnz": model.nnz}


# "auto": max coverage is fixed at every size (one process, 2-core machine under load, n = 5 /
# n = 10, without -> with: car-S 1.14 -> 0.30 s / 0.37 -> 0.09 s, car-M 1.14 -> 0.18 s /
# 0.70 -> 0.15 s, car-M-thesis 1.96 -> 0.31 s / 0.93 -> 0.28 s, bulldozer-32 10.7 -> 2.4 s /
# 4.0 -> 0.55 s, the dozer 51.8 -> 3.9 s / 31.9 -> 1.7 s); concave k-coverage above this many
# nonzeros only (its cutting-plane LP costs more than the MIP it spares on small instances:
# car-M n = 10, 2.4 s without, 13.6 s with)
FIXING_MIN_NNZ = 100_000


def _fixing_applies(red: Reduced, spec: Model, opts: ExactOptions, fixed) -> bool:

    if opts.fixing == "off" or fixed or not (applies(spec) or concave_applies(spec)):
        return False
    return opts.fixing == "on" or (applies(spec) and opts.fixing == "auto") or red.A.nnz > FIXING_MIN_NNZ


def _after_fixing(solver: str, opts: ExactOptions) -> ExactOptions:
    """The options after LP fixing: the backend's parameters for a fixed problem (HiGHS:
    its large-neighbourhood heuristics off), a user's own params winning."""
    after = first_backend(solver).after_fixing
    if not after:
        return opts
    return dataclasses.replace(opts, params=after | dict(opts.params or {}))


def _x_of(red: Reduced, cols) -> np.ndarray:
    x = np.zeros(red.n_poses)
    x[np.asarray(list(cols), dtype=np.int64)] = 1.0
    return x


def _integral(red: Reduced, spec: Model) -> bool:
    """Whether every objective value is a whole number (a better solution gains at least 1)."""
    values = red.weights
    if spec.counts_views:
        values = np.outer(red.weights, spec.view_marginals)
    return bool(np.all(values == np.round(values)))


def _fix(red: Reduced, spec: Model, start_cols, ctx: Context, opts: ExactOptions, work: dict):
    """LP reduced-cost fixing: returns (the reduced problem over the poses a better solution
    may use, the start in it, the LP bound, whether the start is proven optimal). Max
    coverage prices the poses by column generation (:mod:`cpo.solvers.lp_fixing`), concave
    k-coverage by cutting planes (:mod:`cpo.solvers.concave_lp`; the start is proven when
    the bound is within the requested gap). A local search over the LP's most promising
    poses first tries to improve the start, which tightens the fixing."""

    integral = _integral(red, spec)
    kcov = spec.counts_views

    def proof_tol(value: float) -> float:  # k-coverage's values are not whole numbers: the requested gap
        return max(ctx.gap * abs(value), 1e-9) if kcov else 1e-9

    value = _value(red, spec, list(start_cols))
    if kcov:
        ctx.progress.update(note="LP by cutting planes")
        prices = concave_prices(red, spec, list(start_cols), opts.lp_cut_rounds, ctx.deadline, value + proof_tol(value))
        record = {"rounds": prices.rounds, "stopped": prices.stopped, "lp_value": prices.lp_value}
    else:
        prices = lp_prices(red, spec, list(start_cols), ctx.deadline)  # its rounds: the fixing record's "rounds"
        record = {"rounds": prices.rounds, "core": prices.core}
    if prices.value is None:
        work["lp_fixing"] = {"rounds": prices.rounds, "time_limit_hit": ctx.deadline.expired()}
        return red, start_cols, None, False
    lp_bound = float(np.floor(prices.value + 1e-6)) if integral else prices.value
    best = list(start_cols)
    ctx.progress.update(incumbent=value, bound=lp_bound, note="LP relaxation")
    if value < lp_bound - proof_tol(value):
        if kcov:  # the poses a better solution may use: few, and each swap costs more than in max coverage
            promising = keep_columns(prices, value, integral, best)
        else:
            promising = np.flatnonzero(prices.potential >= np.sort(prices.potential)[-min(2000, red.n_poses)])
        sub = red.subset(np.union1d(promising, best))
        local = list(sub.from_original(red.to_original(best)))
        cand, st = _lp_guided_search(sub, spec, local, lp_bound, opts, ctx)
        work["lp_guided_search"] = st
        cand = list(red.from_original(sub.to_original(cand)))
        if _value(red, spec, cand) > value:
            best, value = cand, _value(red, spec, cand)
            ctx.progress.update(incumbent=value, note="LP-guided local search")
    proven = value >= lp_bound - proof_tol(value)
    keep = keep_columns(prices, value, integral, best) if not proven else np.asarray(best)
    note = {"lp_fixing": {"lp_bound": prices.value, "kept_poses": len(keep), "of": red.n_poses, "against": value}}
    note["lp_fixing"] |= record
    sub = red.subset(keep, note).merge_points()
    if proven:
        return sub, list(sub.from_original(red.to_original(best))), lp_bound, True
    sub = sub.drop_dominated(spec, keep=sub.from_original(red.to_original(best)))
    if not kcov and CENTRAL_MIN_NNZ < sub.A.nnz <= CENTRAL_MAX_NNZ and not ctx.deadline.expired():
        sub, proven = _central_fix(sub, spec, red.to_original(best), value, integral, ctx)
        if proven:
            return sub, list(sub.from_original(red.to_original(best))), value, True
    return sub, list(sub.from_original(red.to_original(best))), lp_bound, False


def _lp_guided_search(sub: Reduced, spec: Model, local: list, lp_bound: float, opts: ExactOptions, ctx: Context):
    """Iterated swap searches over the LP's most promising poses ``sub`` from the start
    ``local``: ``opts.lp_search_seeds`` independent ones (seeds ctx.seed, ctx.seed + 1, …;
    ``opts.lp_search_restarts`` restarts each), stopping at the LP bound; returns the best
    selection (columns of ``sub``) and the work record. On jcb-128 n = 10 (LP bound 1052.8,
    start 1051) seed 0 stays at 1051 and seeds 1 and 2 reach 1052, which the bound proves."""
    pos = sub.positions if spec.one_per_position else None
    best, best_v = list(local), _value(sub, spec, local)
    rec = {"seeds": 0, "restarts": 0, "stopped": "no seed", "time_limit_hit": False}
    for k in range(opts.lp_search_seeds):
        if best_v >= lp_bound - 1e-9 or ctx.deadline.expired():
            break
        cand, st = iterated_swap_search(
            sub.A,
            sub.weights,
            local,
            pos,
            restarts=opts.lp_search_restarts,
            seed=ctx.seed + k,
            deadline=ctx.deadline,
            near=sub.near,
            ceiling=lp_bound,
            marginals=spec.view_marginals,
        )
        rec = {
            "seeds": k + 1,
            "restarts": rec["restarts"] + st["restarts"],
            "stopped": st["stopped"],
            "time_limit_hit": rec["time_limit_hit"] or st["time_limit_hit"],
        }
        if _value(sub, spec, cand) > best_v:
            best, best_v = list(cand), _value(sub, spec, cand)
    return best, rec


CENTRAL_MIN_NNZ = 500_000  # bulldozer-64 n = 5 (1.6 M after the first fixing): 6,219 poses -> 2,560
# above this the interior point costs more than the MIP it spares: jcb-128 n = 10 (17,226
# poses after the first fixing) ran 88 s without finishing and left the MIP no time
CENTRAL_MAX_NNZ = 2_500_000
CENTRAL_IPM_ITERATIONS = 100  # the work budget (bulldozer-64: 19 iterations, 18.7 s here)


def _central_fix(sub: Reduced, spec: Model, best_poses, value: float, integral: bool, ctx: Context):
    """A second fixing with the LP's central duals (:func:`central_prices`), for a problem
    the first fixing left large (``best_poses``: the original pose ids of the solution worth
    ``value``, always kept): returns (the problem over the poses a solution better than
    ``value`` may still use, whether the Lagrangian bound proves ``value`` optimal)."""
    ctx.progress.update(note="LP fixing, central duals")
    prices = central_prices(sub, spec, ctx.deadline, CENTRAL_IPM_ITERATIONS)
    if prices.value is None:
        return sub, False
    keep = keep_columns(prices, value, integral, sub.from_original(best_poses))
    kept = len(keep)
    out = sub.subset(keep).merge_points() if kept < sub.n_poses else sub
    out = out.drop_dominated(spec, keep=out.from_original(best_poses))
    first = (sub.report.get("after_fixing") or {}).get("dominated_across_positions")
    after = dict(out.report.get("after_fixing") or {})
    if first is not None:
        after["dominated_across_positions"] = first
    else:
        after.pop("dominated_across_positions", None)
    note = {
        "of": sub.n_poses,
        "kept_poses": kept,
        "n_poses_out": out.n_poses,
        "bound": prices.value,
        "seconds": prices.seconds,
    }
    out = dataclasses.replace(out, report=dict(out.report) | {"after_fixing": after, "central_fixing": note})
    cut = value + 1.0 - 1e-6 if integral else value + 1e-9 * max(1.0, abs(value))
    return out, bool(prices.value < cut)


def _settle_exact(
    instance,
    spec,
    red,
    raw: RawSolution,
    solver,
    path,
    opts,
    ctx,
    t0,
    timings,
    size,
    start_cols,
    lp_bound=None,
    extra_bounds=None,
    work=None,
):
    work = dict(work or {})
    cut = [k for k, v in work.items() if v.get("time_limit_hit")]
    cols, note, fallback = _reported(raw, red, spec, start_cols)
    solved = raw.x is not None or fallback
    status = raw.status if not fallback else Status.TIME_LIMIT
    selected = red.to_original(cols)
    extra = {
        "path": path,
        "solver_message": note,
        "solver_objective": raw.objective,
        "solver_bound": raw.bound,
        "model_size": size,
        "reductions": red.report,
        "uncoverable_points": [int(u) for u in red.uncoverable],
        **raw.stats,
    }
    if spec.counts_views:
        extra |= quality_check(spec)
    if fallback:
        extra["fallback"] = "warm start"
        extra["status_note"] = note
    params = _params(spec, ctx, solver, path, opts)
    return settle(
        instance,
        spec,
        method=solver,
        cameras=instance.cameras(selected),
        status=status,
        solved=solved,
        # proven before any MIP ran: the bound is the LP's or the Lagrangian's, not a solver's
        bounds={"solver": None if path in ("lp", "lagrangian") else raw.bound, "LP relaxation": lp_bound}
        | (extra_bounds or {}),
        claimed_objective=None if fallback else raw.objective,
        gap=ctx.gap,
        started=t0,
        seed=ctx.seed,
        params=params,
        extra=extra | {"work": work},
        timings=timings,
        cut=cut,
        termination=None if fallback else raw.termination,
    )


def _reported(raw: RawSolution, red: Reduced, spec, start_cols):
    """(reduced columns to report, solver note, whether they are the warm start) : the
    solver's solution, or the warm start when the solver has none or a worse one."""
    cols, note = raw.columns, raw.message
    if raw.x is None and start_cols is not None and raw.status in (Status.TIME_LIMIT, Status.ERROR):
        return (
            np.asarray(start_cols, dtype=np.int64),
            note + "; the solver returned no solution: the warm start is reported",
            True,
        )
    if (
        raw.x is not None
        and start_cols is not None
        and _feasible(red, spec, start_cols)
        and _value(red, spec, start_cols) > _value(red, spec, cols) + 1e-9
    ):
        # a solver stopped at its gap (or one that ignores warm starts) may hold a worse
        # incumbent than the start it was given: never report less than what is known
        return (
            np.asarray(start_cols, dtype=np.int64),
            note + "; the warm start beats the solver's incumbent and is reported",
            False,
        )
    return cols, note, False


def _params(spec, ctx: Context, solver: str, path: str, opts: ExactOptions) -> dict:
    """What an exact Result records as its parameters (the model's, the limits, the budgets)."""
    return {
        **spec.fields(),
        "time_limit": ctx.deadline.user_limit,
        "gap": ctx.gap,
        "threads": ctx.threads,
        "threads_used": threads_used(solver, ctx.threads),
        "path": path,
        "solver_params": dict(opts.params or {}),
        "budgets": {k: getattr(opts, k) for k in WORK_BUDGETS},
    }


def threads_used(solver: str, threads: int | None) -> int:
    """The threads a solver runs with (its backend's :meth:`~Backend.threads_used`)."""
    return first_backend(solver).threads_used(threads)


class ExactMethod(MethodBase):
    """A MIP solver on the exact path (:func:`solve_exact`)."""

    family = "exact"
    keeps_distance = True
    models = mip_kinds
    options = ExactOptions
    details = ExactDetails

    def check_options(self, options: ExactOptions) -> None:
        """Raw solver parameters checked by the solver itself (HiGHS, SCIP), before any work."""
        if options.params:
            for b in backends_of(self.name):
                b.check_params(options.params)

    def run(self, instance, spec, options: ExactOptions, ctx: Context) -> Result:
        return solve_exact(instance, spec, self.name, options, ctx)


def _exact_method(b: type[Backend]) -> None:
    """Register the exact method of a new solver name (its first backend's declarations)."""
    cls = type(
        "".join(w.capitalize() for w in b.solver.replace("_", "-").split("-")) + "Method",
        (ExactMethod,),
        {
            "name": b.solver,
            "summary": b.summary or (b.__doc__ or b.solver).strip().splitlines()[0],
            "__module__": b.__module__,  # the method is as much cpo's own as its backend
            "__doc__": f"The exact method of the {b.solver} backend.",
        },
    )
    method(cls)


on_new_solver(_exact_method, first=BUILTIN_ORDER)
