"""The heuristics' common part: the :class:`Heuristic` base class (a method whose
:meth:`~Heuristic.search` finds the poses; :func:`run_max_coverage` settles them with the
cheap bound of :mod:`cpo.solvers.bounds`, :func:`run_set_cover` runs set cover), the
validators of work budgets, and the greedy methods. Every other heuristic lives in the file
of its algorithm, registered there: ``metropolis``, ``annealing`` (metropolis.py), ``rwls``
(rwls.py; set cover: rwls_set_cover.py), ``lh-rpso`` (pso.py), ``local-search``, ``ils``
(local_search.py). k-coverage: gains and swaps by the quality's marginal values; a
non-concave quality is ranked by its concave majorant in the greedy step
(:func:`cpo.core.quality.greedy_marginals`).

| method          | what (the thesis's rules where marked *)                                      |
|-----------------|--------------------------------------------------------------------------------|
| greedy          | * first maximum in k-major pose order, one pose removed per pick              |
| greedy-position | greedy removing the whole position per pick (Pub1's greedy; one camera each)   |
| greedy-lazy     | lazy greedy (Minoux), one camera per position; set cover: greedy by ratio      |
| metropolis      | * Metropolis sampling: every pose tried once as a swap, accept min(1, f'/f)    |
| annealing       | simulated annealing over swaps from greedy-position                           |
| rwls            | * RWLS for a fixed n from greedy (250 iterations); set cover: Gao et al.'s RWLS |
| lh-rpso         | * Latin-hypercube resampling PSO, w 0.8, c1 0.6, c2 1.2, 50 x 500             |
| local-search    | best-improvement swap search from greedy-lazy, one camera per position         |
| ils             | iterated swap search (random kicks) from greedy-lazy                           |

The thesis's heuristics do not keep one camera per position; their Results are checked
against that relaxed model (``params.one_per_position`` says which rule held).
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np
from typing_extensions import override

from cpo.core.errors import InputError
from cpo.core.quality import greedy_marginals, quality_check
from cpo.models.objective import objective_value
from cpo.models.problem import Model, ModelKind, pose_costs
from cpo.models.spacing import near_positions

from .bounds import heuristic_bounds, set_cover_bounds
from .details import HeuristicDetails
from .greedy import greedy_max_coverage, greedy_set_cover, greedy_thesis
from .options import Context
from .registry import MethodBase, method
from .result import Result, Status
from .rwls_set_cover import rwls_set_cover
from .settle import settle


def whole_budgets(method: str, **values) -> None:
    """Refuse work budgets that are not whole numbers >= 1."""
    for k, v in values.items():
        if isinstance(v, bool) or not isinstance(v, int) or v < 1:
            raise InputError(f"{method}: {k} must be a whole number >= 1 (a work budget), got {v!r}")


def refuse_seconds(method: str, value, instead: str) -> None:
    if value is not None:
        raise InputError(
            f"{method}: time (seconds) is no longer an option: the search is bounded by work ({instead}), "
            "so that it gives the same result on any machine; the call's time limit (--time-limit) caps it"
        )


def complete_greedily(A, w, sel: list[int], n: int, positions=None) -> list[int]:
    """Fill a selection with fewer than n distinct poses greedily."""
    sel = list(dict.fromkeys(sel))
    if len(sel) >= n:
        return sel[:n]
    return greedy_max_coverage(A, w, n, positions, initial=sel)


def search_ranks(spec: Model):
    """(what greedy ranks by, what a search optimizes): None for max coverage; k-coverage:
    the (concave majorant's) marginals and the quality's own marginals."""
    true = spec.view_marginals
    return greedy_marginals(spec), true


def run_max_coverage(instance, spec: Model, method: Heuristic, opts, ctx: Context) -> Result:
    """One heuristic run on a max-coverage model; settled with its cheap bound."""
    t = time.perf_counter()
    sel, stats = method.search(instance, spec, opts, ctx)
    t_solve = time.perf_counter() - t
    ctx.progress.update(incumbent=objective_value(instance, spec, sel), note=method.name)
    if spec.counts_views and not spec.concave:
        stats["greedy_ranked_by"] = [float(v) for v in greedy_marginals(spec)]
    quality = quality_check(spec)
    rule_spec = dataclasses.replace(spec, one_per_position=method.one_per_position)
    t = time.perf_counter()
    bounds = heuristic_bounds(instance, rule_spec, ctx.deadline)
    cut = (["search"] if stats.get("time_limit_hit") else []) + (["bound"] if bounds.pop("time_limit_cut", 0) else [])
    params = {
        "n": spec.n,
        **({"view_values": list(spec.view_values)} if spec.counts_views else {}),
        "one_per_position": method.one_per_position,
        "time_limit": ctx.deadline.user_limit,
        **dataclasses.asdict(opts),
    }
    return settle(
        instance,
        rule_spec,
        method=method.name,
        cameras=instance.cameras(sel),
        status=Status.FEASIBLE,
        bounds=bounds,
        claimed_objective=stats.get("value"),
        gap=ctx.gap,
        started=ctx.deadline.start,
        seed=ctx.seed,
        params=params,
        extra={"stats": _work_stats(stats), **quality},
        timings={"solve": round(t_solve, 4), "bound": round(time.perf_counter() - t, 4)},
        cut=cut,
    )


def _work_stats(stats: dict) -> dict:
    """A method's stats without what depends on the machine's speed (its own clock readings:
    the Result's timings_s hold the step's time)."""
    return {k: v for k, v in stats.items() if k not in ("history", "time_s")}


def run_set_cover(instance, spec: Model, method: Heuristic, opts, ctx: Context) -> Result:
    """Unicost set cover of every coverable point (RWLS or lazy greedy), or of a share p of
    the point weight (lazy greedy). Uncoverable points are reported in
    extra["uncoverable_points"]; the bound is the LP relaxation, rounded up, when small."""

    if not np.all(pose_costs(instance, spec) == 1.0):
        raise InputError(f"{method.name} solves unicost set cover: use -p unicost=true (or an exact method for costs)")
    if spec.min_distance_m:
        raise InputError(f"{method.name} covers without the mount rules: use an exact method for min_distance_m")
    if spec.p < 1.0 and method.name == "rwls":
        raise InputError(
            "rwls covers every coverable point; for a share p of the weight use greedy-lazy or an exact method"
        )
    t = time.perf_counter()
    A = instance.visibility.tocsr()
    coverable = np.flatnonzero(np.diff(A.indptr) > 0)
    sub = A[coverable].tocsc()
    stats: dict = {}
    if method.name == "rwls":
        sel, stats = rwls_set_cover(
            sub, max_steps=opts.steps, seed=ctx.seed, target=opts.target, progress=ctx.progress, deadline=ctx.deadline
        )
    elif spec.p >= 1.0:
        sel = greedy_set_cover(sub, np.ones(sub.shape[0]), np.ones(sub.shape[1]))
    else:
        need = spec.p * float(instance.weights.sum())
        sel = greedy_set_cover(A.tocsc(), instance.weights, np.ones(A.shape[1]), need)
    t_solve = time.perf_counter() - t
    spec = dataclasses.replace(spec, one_per_position=False)
    return settle(
        instance,
        spec,
        method=method.name,
        cameras=instance.cameras(sel),
        status=Status.FEASIBLE,
        bounds=set_cover_bounds(instance, spec, ctx.deadline),
        gap=ctx.gap,
        started=ctx.deadline.start,
        seed=ctx.seed,
        params={"time_limit": ctx.deadline.user_limit, "unicost": True, **dataclasses.asdict(opts)},
        extra={
            "stats": _work_stats(stats),
            "uncoverable_points": [int(j) for j in np.flatnonzero(np.diff(A.indptr) == 0)],
        },
        timings={"solve": round(t_solve, 4)},
        cut=["search"] if stats.get("time_limit_hit") else [],
    )


class Heuristic(MethodBase):
    """A heuristic: :meth:`search` finds the poses of a max-coverage or k-coverage model,
    settled with the cheap bound by :func:`run_max_coverage`; set cover runs
    :func:`run_set_cover`."""

    family = "heuristic"
    details = HeuristicDetails

    def run(self, instance, spec: Model, options, ctx: Context) -> Result:
        if spec.covers:
            return run_set_cover(instance, spec, self, options, ctx)
        return run_max_coverage(instance, spec, self, options, ctx)

    def search(self, instance, spec: Model, options, ctx: Context) -> tuple[list[int], dict]:
        """(pose ids, work stats) of this heuristic on a max-coverage or k-coverage model."""
        raise NotImplementedError


MC_KINDS = (ModelKind.MAX_COVERAGE,)
KC_KINDS = (ModelKind.MAX_COVERAGE, ModelKind.K_COVERAGE)
SC_KINDS = (ModelKind.MAX_COVERAGE, ModelKind.SET_COVER)


@method
class Greedy(Heuristic):
    """the thesis's greedy: first maximum in k-major order, one pose per pick"""

    name, models, one_per_position = "greedy", KC_KINDS, False

    @override
    def search(self, instance, spec, options, ctx):
        return greedy_thesis(instance.visibility, instance.weights, spec.n, view_marginals=search_ranks(spec)[0]), {}


@method
class GreedyPosition(Heuristic):
    """greedy removing the whole position per pick (Pub1)"""

    name, models = "greedy-position", MC_KINDS
    keeps_distance = True

    @override
    def search(self, instance, spec, options, ctx):
        pos = instance.position_of_pose  # Pub1's code scans position-major
        names = instance.poses.column_names
        orient = instance.poses.column("orientation").to_numpy() if "orientation" in names else np.zeros(len(pos))
        near = near_positions(instance, spec.min_distance_m)
        order = np.lexsort((orient, pos))
        return greedy_thesis(instance.visibility, instance.weights, spec.n, pos, order=order, near=near), {}


@method
class GreedyLazy(Heuristic):
    """lazy greedy, one camera per position; set cover by ratio"""

    name, models = "greedy-lazy", (ModelKind.MAX_COVERAGE, ModelKind.SET_COVER, ModelKind.K_COVERAGE)
    keeps_distance = True

    @override
    def search(self, instance, spec, options, ctx):
        A, w, pos = instance.visibility, instance.weights, instance.position_of_pose
        near = near_positions(instance, spec.min_distance_m)
        return greedy_max_coverage(A, w, spec.n, pos, view_marginals=search_ranks(spec)[0], near=near), {}
