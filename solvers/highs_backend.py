"""HiGHS through highspy's matrix API (the direct path).

The solve reports progress and honours the deadline through HiGHS's interrupt callbacks
(simplex, interior point and branch and bound all call them), so a long phase stops soon
after the limit; a few percent of the limit are kept back for the phases that do not call
them and for verifying the result (:func:`reserve`). A MIP whose time left is shorter than
its presolve and setup, which do not call them (:func:`mip_setup`, from the model's
nonzeros), is not started: it would find nothing and overrun (the caller reports its warm
start). Ctrl-C interrupts it too. The log goes
to a file or nowhere, never into a pipe that could fill up.
"""

from __future__ import annotations

import math
import time

import numpy as np

from cpo.core.errors import InputError
from cpo.models.highs_model import new_highs, to_highs, use_threads
from cpo.models.matrix import MatrixModel

from .backend import Backend, Limits, backend, reserve
from .options import Context, ExactOptions, RawSolution
from .result import Status

# HiGHS's model status (by name) -> (Status, termination); others: feasible with a
# solution, else an error (a time limit when the deadline has passed)
STATUS = {
    "kOptimal": (Status.OPTIMAL, None),
    "kInfeasible": (Status.INFEASIBLE, "infeasible"),
    "kTimeLimit": (Status.TIME_LIMIT, "time-limit"),
    "kIterationLimit": (Status.TIME_LIMIT, "work-limit"),
    "kSolutionLimit": (Status.TIME_LIMIT, "work-limit"),
    "kInterrupt": (Status.TIME_LIMIT, "interrupted"),
}


# Seconds per nonzero that HiGHS's MIP spends in presolve and setup (clique table, domain
# propagation) before it first calls the interrupt callback, on the 2-core machine (time to
# the first MIP callback, cpo's fixed models, no limit): bulldozer-64 n = 5 550,335 nonzeros
# 5.2 s, jcb-128 n = 10 3,191,620 22.1 s, bulldozer-64 n = 10 3,934,403 20.2 s,
# tractor-scraper-128 n = 10 9,010,983 54.9 s. A limit that falls in this phase is checked
# only now and then: HiGHS ran 19.7 s past a 14 s limit on the last.
MIP_SETUP_S_PER_NNZ = 7e-6


def mip_setup(model: MatrixModel) -> float:
    """Seconds HiGHS's MIP is estimated to spend before it first looks at the clock or the
    interrupt callback (MIP_SETUP_S_PER_NNZ per nonzero; 0 for an LP)."""
    return MIP_SETUP_S_PER_NNZ * model.nnz if np.any(model.integer) else 0.0


def native_options(lim: Limits, opts: ExactOptions) -> dict:
    """HiGHS's options for one run: gap, seed, threads, the time limit (the time left less
    the reserve), logging, then the user's raw params (which win)."""
    out: dict = {"mip_rel_gap": lim.gap, "random_seed": lim.seed}
    if lim.threads:
        out["threads"] = lim.threads
    if lim.time_s is not None:
        out["time_limit"] = lim.time_s
    out["output_flag"] = bool(opts.verbose or opts.log_file)
    out["log_to_console"] = bool(opts.verbose)
    if opts.log_file:
        out["log_file"] = str(opts.log_file)
    return out | {str(k): v for k, v in (opts.params or {}).items()}


def configure(h, b: Backend, ctx: Context, opts: ExactOptions) -> None:
    """Gap, seed, threads, time limit and logging of a Highs: the backend ``b``'s native
    options for the limits of a run started now."""
    lim = b.limits(ctx)
    if lim.threads:
        use_threads(lim.threads)
    for k, v in b.native_options(lim, opts).items():
        h.setOptionValue(k, v)


def run_watched(h, ctx: Context) -> None:
    """h.run() with progress reports and a deadline check in HiGHS's interrupt callbacks."""
    deadline, progress = ctx.deadline, ctx.progress
    last = [0.0]
    left = deadline.remaining()
    keep = 0.0 if left is None else reserve(left)

    def on_interrupt(e):
        now = time.perf_counter()
        if now - last[0] >= 0.2:
            last[0] = now
            out = e.data_out
            if e.callback_type == mip:
                progress.update(incumbent=out.mip_primal_bound, bound=out.mip_dual_bound, note="HiGHS MIP")
            else:  # an LP (the root, or the model itself): the line keeps moving
                progress.update(note="HiGHS LP")
            if deadline.limit is not None and deadline.remaining() <= keep:
                e.interrupt()

    import highspy._core.cb as cb_types

    mip = cb_types.HighsCallbackType.kCallbackMipInterrupt
    for cb in (h.cbSimplexInterrupt, h.cbIpmInterrupt, h.cbMipInterrupt):
        cb.subscribe(on_interrupt)
    try:
        h.HandleKeyboardInterrupt = True  # Ctrl-C cancels the solve and raises KeyboardInterrupt
        h.solve()
    finally:
        h.clearCallbacks()


def solve(b: Backend, model: MatrixModel, ctx: Context, opts: ExactOptions, start: np.ndarray | None) -> RawSolution:
    """Solve with HiGHS (the options of backend ``b``). A start is handed over for maximization models only: HiGHS 1.16
    sometimes returns the start instead of its best solution (or a wrong objective) when a
    minimization MIP is started; if the returned solution disagrees with the reported
    objective anyway, the solve is repeated without the start."""
    if model.sense != "max":
        start = None
    raw = _run(b, model, ctx, opts, start)
    if start is not None and raw.x is not None and raw.stats.get("inconsistent") and not ctx.deadline.expired():
        raw = _run(b, model, ctx, opts, None)
        raw.message += " (repeated without the start: HiGHS returned an inconsistent solution)"
    return raw


def _run(b: Backend, model: MatrixModel, ctx: Context, opts: ExactOptions, start: np.ndarray | None) -> RawSolution:
    import highspy

    setup, left = mip_setup(model), ctx.deadline.remaining()
    if left is not None and setup > 0.0 and left - reserve(left) < setup:
        # stopped in its setup, HiGHS would find nothing and run past the limit
        return RawSolution(
            Status.TIME_LIMIT,
            None,
            None,
            None,
            f"HiGHS was not started: {left:.1f} s were left, and its MIP presolve and setup on "
            f"{model.nnz:,} nonzeros take about {setup:.0f} s, in which it does not look at the clock "
            f"(a time limit {math.ceil(setup - left + reserve(left)) + 1} s longer lets it start)",
            {},
            "time-limit",
        )
    h = to_highs(model)
    configure(h, b, ctx, opts)
    if start is not None:
        h.setSolution(int(model.n_vars), np.arange(model.n_vars, dtype=np.int32), np.asarray(start, dtype=np.float64))
    run_watched(h, ctx)
    MS = highspy.HighsModelStatus
    status = h.getModelStatus()
    info = h.getInfo()
    has_sol = info.primal_solution_status == highspy.SolutionStatus.kSolutionStatusFeasible
    if np.any(model.integer):
        ctx.progress.update(
            incumbent=info.objective_function_value if has_sol else None, bound=info.mip_dual_bound, force=True
        )
    full = np.asarray(h.getSolution().col_value) if has_sol else None
    obj = float(info.objective_function_value) if has_sol else None
    inconsistent = bool(has_sol and abs(float(model.c @ full) - obj) > 1e-6 * max(1.0, abs(obj)))
    is_mip = bool(np.any(model.integer))
    bound = float(info.mip_dual_bound) if is_mip else (obj if status == MS.kOptimal else None)
    if bound is not None and not np.isfinite(bound):
        bound = None
    st, term = STATUS.get(status.name, (None, None))
    if term in ("interrupted", "time-limit") and ctx.deadline.expired():
        term = "time-limit"  # cpo's own stop at the deadline
    if st is None:
        st, term = (Status.TIME_LIMIT, "time-limit") if ctx.deadline.expired() else (None, None)
    if st is None:
        st = Status.FEASIBLE if has_sol else Status.ERROR
    stats = {
        "mip_gap": float(info.mip_gap) if is_mip else 0.0,
        "nodes": int(info.mip_node_count),
        "inconsistent": inconsistent,
    }
    x = full[: model.n_x] if has_sol else None
    return RawSolution(st, x, obj, bound, h.modelStatusToString(status), stats, term)


# HiGHS's large-neighbourhood heuristics (RINS, RENS and the root reduced-cost sub-MIP)
# hunt for better solutions; after the fixing the start has already been improved over the
# LP's most promising poses and is usually optimal, and on bulldozer-128 (n = 5, 2,102
# poses kept; HiGHS alone on the MIP written out) they took 13.6 of 36.8 s and 160 of
# 420 MB. Branch and bound still finds every better solution, so the optimum and its proof
# are unchanged; a user's own params win.
AFTER_FIXING = {
    "mip_heuristic_run_rins": False,
    "mip_heuristic_run_rens": False,
    "mip_heuristic_run_root_reduced_cost": False,
}


@backend
class HighsBackend(Backend):
    """HiGHS on the sparse matrix model (highspy)."""

    solver, packages = "highs", ("highspy",)
    summary = "HiGHS branch and cut (highspy, or Pyomo's highs interface)"
    default_threads, after_fixing = None, AFTER_FIXING  # HiGHS: half the hardware threads

    @classmethod
    def check_params(cls, params: dict) -> None:
        import highspy

        h = new_highs()
        for key, value in params.items():
            if isinstance(value, float) and not math.isfinite(value):
                raise InputError(f"params.{key}: HiGHS options take finite numbers, got {value}")
            if h.setOptionValue(str(key), value) == highspy.HighsStatus.kError:
                raise InputError(
                    f"params.{key} = {value!r}: HiGHS has no such option or does not take that value "
                    "(its options: https://ergo-code.github.io/HiGHS/stable/options/definitions/)"
                )

    def native_options(self, lim: Limits, opts: ExactOptions) -> dict:
        return native_options(lim, opts)

    def solve(self, model, ctx: Context, opts: ExactOptions, start) -> RawSolution:
        return solve(self, model, ctx, opts, start)
