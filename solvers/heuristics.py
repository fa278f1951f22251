"""The heuristic methods for max coverage, registered with their options, their set-cover
uses (``rwls``, ``greedy-lazy``) and their k-coverage uses (``greedy``, ``greedy-lazy``,
``local-search``, ``ils``: gains and swaps by the quality's marginal values; a non-concave
quality is ranked by its concave majorant in the greedy step, see
:func:`cpo.models.quality.greedy_marginals`). Each returns the same settled Result as the exact methods,
honours the seed and the deadline, and carries an upper bound (:mod:`cpo.solvers.bounds`).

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
from dataclasses import dataclass

import numpy as np
from typing_extensions import override

from cpo.errors import InputError
from cpo.models.objective import objective_value
from cpo.models.problem import ModelKind, ModelSpec, pose_costs
from cpo.models.quality import greedy_marginals, quality_check

from .bounds import heuristic_bounds, set_cover_bounds
from .greedy import greedy_max_coverage, greedy_set_cover, greedy_thesis
from .local_search import ILS_PATIENCE, ILS_RESTARTS, iterated_swap_search, swap_local_search
from .metropolis import metropolis_sampling, simulated_annealing
from .options import Context
from .pso import lh_rpso
from .registry import MethodBase, method
from .result import Result, Status
from .rwls import rwls_max_coverage
from .rwls_set_cover import rwls_set_cover
from .settle import settle


@dataclass(frozen=True)
class AnnealingOptions:
    """iterations: swap proposals; t_start, t_end: temperatures (None: from the start's gains)."""

    iterations: int = 200_000
    t_start: float | None = None
    t_end: float | None = None


def _whole(method: str, **values) -> None:
    """Refuse work budgets that are not whole numbers >= 1."""
    for k, v in values.items():
        if isinstance(v, bool) or not isinstance(v, int) or v < 1:
            raise InputError(f"{method}: {k} must be a whole number >= 1 (a work budget), got {v!r}")


def _no_seconds(method: str, value, instead: str) -> None:
    if value is not None:
        raise InputError(
            f"{method}: time (seconds) is no longer an option: the search is bounded by work ({instead}), "
            "so that it gives the same result on any machine; the call's time limit (--time-limit) caps it"
        )


@dataclass(frozen=True)
class RwlsOptions:
    """iterations: steps of the fixed-n RWLS (the thesis's code: 250); tabu: length of the
    tabu list; target: set cover only, stop as soon as a cover of at most this many cameras
    is found; steps: set cover only, the work budget of RWLS's local-search steps (the
    time limit only caps it)."""

    iterations: int = 250
    tabu: int = 2
    target: int | None = None
    steps: int = 1_000_000

    def __post_init__(self):
        _whole("rwls", iterations=self.iterations, tabu=self.tabu, steps=self.steps)
        if self.target is not None and self.target < 1:
            raise InputError(f"rwls: target must be a positive number of cameras, got {self.target}")


@dataclass(frozen=True)
class PsoOptions:
    """particles and iterations of the swarm (the thesis's code: 50 x 500)."""

    particles: int = 50
    iterations: int = 500

    def __post_init__(self):
        _whole("lh-rpso", particles=self.particles, iterations=self.iterations)
        if self.particles < 2:
            raise InputError(
                f"lh-rpso: need >= 2 particles and >= 1 iteration, got {self.particles}, {self.iterations}"
            )


@dataclass(frozen=True)
class SwapOptions:
    """start: pose ids to start from (default: lazy greedy); fixed: pose ids that stay (the
    designer's locked cameras); restarts: the work budget of the iterated search (ils: kicks,
    each followed by a swap search); kick: poses replaced per restart (ils); patience:
    restarts without improvement before it stops (ils). The swap search itself runs to a
    local optimum. No budget is in seconds: the call's time limit only caps them."""

    start: tuple[int, ...] | None = None
    fixed: tuple[int, ...] = ()
    restarts: int = ILS_RESTARTS
    kick: int = 2
    patience: int = ILS_PATIENCE
    time: float | None = None  # refused: the budget is restarts (kept to say so clearly)

    def __post_init__(self):
        _no_seconds("ils", self.time, "restarts=N, patience=N")
        _whole("ils", restarts=self.restarts, kick=self.kick, patience=self.patience)


def _complete(A, w, sel: list[int], n: int, positions=None) -> list[int]:
    """Fill a selection with fewer than n distinct poses greedily."""
    sel = list(dict.fromkeys(sel))
    if len(sel) >= n:
        return sel[:n]
    return greedy_max_coverage(A, w, n, positions, initial=sel)


def _ranks(spec: ModelSpec):
    """(what greedy ranks by, what a search optimizes): None for max coverage; k-coverage:
    the (concave majorant's) marginals and the quality's own marginals."""
    true = None if spec.kind != ModelKind.K_COVERAGE else spec.marginal_values
    return greedy_marginals(spec), true


def run_max_coverage(instance, spec: ModelSpec, method: Heuristic, opts, ctx: Context) -> Result:
    """One heuristic run on a max-coverage model; settled with its cheap bound."""
    t = time.perf_counter()
    sel, stats = method.search(instance, spec, opts, ctx)
    t_solve = time.perf_counter() - t
    ctx.progress.update(incumbent=objective_value(instance, spec, sel), note=method.name)
    if spec.kind == ModelKind.K_COVERAGE and not spec.concave:
        stats["greedy_ranked_by"] = [float(v) for v in greedy_marginals(spec)]
    quality = quality_check(spec)
    rule_spec = dataclasses.replace(spec, one_per_position=method.one_per_position)
    t = time.perf_counter()
    bounds = heuristic_bounds(instance, rule_spec, ctx.deadline)
    cut = (["search"] if stats.get("time_limit_hit") else []) + (["bound"] if bounds.pop("time_limit_cut", 0) else [])
    params = {
        "n": spec.n,
        **({"view_values": list(spec.view_values)} if spec.kind == ModelKind.K_COVERAGE else {}),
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


def run_set_cover(instance, spec: ModelSpec, method: Heuristic, opts, ctx: Context) -> Result:
    """Unicost set cover of every coverable point (RWLS or lazy greedy), or of a share p of
    the point weight (lazy greedy). Uncoverable points are reported in
    extra["uncoverable_points"]; the bound is the LP relaxation, rounded up, when small."""

    if not np.all(pose_costs(instance, spec) == 1.0):
        raise InputError(f"{method.name} solves unicost set cover: use -p unicost=true (or an exact method for costs)")
    if spec.cover_fraction < 1.0 and method.name == "rwls":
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
    elif spec.cover_fraction >= 1.0:
        sel = greedy_set_cover(sub, np.ones(sub.shape[0]), np.ones(sub.shape[1]))
    else:
        need = spec.cover_fraction * float(instance.weights.sum())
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

    def run(self, instance, spec: ModelSpec, options, ctx: Context) -> Result:
        if spec.kind == ModelKind.SET_COVER:
            return run_set_cover(instance, spec, self, options, ctx)
        return run_max_coverage(instance, spec, self, options, ctx)

    def search(self, instance, spec: ModelSpec, options, ctx: Context) -> tuple[list[int], dict]:
        """(pose ids, work stats) of this heuristic on a max-coverage or k-coverage model."""
        raise NotImplementedError


_MC = (ModelKind.MAX_COVERAGE,)
_KC = (ModelKind.MAX_COVERAGE, ModelKind.K_COVERAGE)
_SC = (ModelKind.MAX_COVERAGE, ModelKind.SET_COVER)


@method
class Greedy(Heuristic):
    """the thesis's greedy: first maximum in k-major order, one pose per pick"""

    name, models, one_per_position = "greedy", _KC, False

    @override
    def search(self, instance, spec, options, ctx):
        return greedy_thesis(instance.visibility, instance.weights, spec.n, view_marginals=_ranks(spec)[0]), {}


@method
class GreedyPosition(Heuristic):
    """greedy removing the whole position per pick (Pub1)"""

    name, models = "greedy-position", _MC

    @override
    def search(self, instance, spec, options, ctx):
        pos = instance.position_of_pose  # Pub1's code scans position-major
        names = instance.poses.column_names
        orient = instance.poses.column("orientation").to_numpy() if "orientation" in names else np.zeros(len(pos))
        return greedy_thesis(instance.visibility, instance.weights, spec.n, pos, order=np.lexsort((orient, pos))), {}


@method
class GreedyLazy(Heuristic):
    """lazy greedy, one camera per position; set cover by ratio"""

    name, models = "greedy-lazy", (ModelKind.MAX_COVERAGE, ModelKind.SET_COVER, ModelKind.K_COVERAGE)

    @override
    def search(self, instance, spec, options, ctx):
        A, w, pos = instance.visibility, instance.weights, instance.position_of_pose
        return greedy_max_coverage(A, w, spec.n, pos, view_marginals=_ranks(spec)[0]), {}


@method
class Metropolis(Heuristic):
    """the thesis's Metropolis sampling (every pose tried once)"""

    name, models, stochastic, one_per_position = "metropolis", _MC, True, False

    @override
    def search(self, instance, spec, options, ctx):
        return metropolis_sampling(instance.visibility, instance.weights, spec.n, instance.position_of_pose, ctx.seed)


@method
class Annealing(Heuristic):
    """simulated annealing over swaps from greedy-position"""

    name, models, options, stochastic = "annealing", _MC, AnnealingOptions, True

    @override
    def search(self, instance, spec, options, ctx):
        A, w, n, pos = instance.visibility, instance.weights, spec.n, instance.position_of_pose
        start = greedy_thesis(A, w, n, pos)
        return simulated_annealing(A, w, n, start, options.iterations, options.t_start, options.t_end, ctx.seed)


@method
class Rwls(Heuristic):
    """the thesis's fixed-n RWLS; unicost set cover: Gao et al.'s RWLS"""

    name, models, options, stochastic, one_per_position = "rwls", _SC, RwlsOptions, True, False

    @override
    def search(self, instance, spec, options, ctx):
        A, w, n = instance.visibility, instance.weights, spec.n
        return rwls_max_coverage(A, w, greedy_thesis(A, w, n), options.iterations, ctx.seed, options.tabu)


@method
class LhRpso(Heuristic):
    """Latin-hypercube resampling PSO (w 0.8, c1 0.6, c2 1.2)"""

    name, models, options, stochastic, one_per_position = "lh-rpso", _MC, PsoOptions, True, False

    @override
    def search(self, instance, spec, options, ctx):
        A, w, n = instance.visibility, instance.weights, spec.n
        sel, stats = lh_rpso(A, w, n, options.particles, options.iterations, seed=ctx.seed, deadline=ctx.deadline)
        if len(sel) < n:
            stats["completed_greedily"] = n - len(sel)
            sel = _complete(A, w, sel, n)
        return sel, stats


def _swap_start(instance, spec, options) -> tuple[list[int], list[int]]:
    """(fixed poses, the start: the given poses, completed by lazy greedy)."""
    fixed = [int(p) for p in options.fixed]
    start = list(options.start) if options.start is not None else []
    initial = list(dict.fromkeys(fixed + start))
    A, w, pos = instance.visibility, instance.weights, instance.position_of_pose
    return fixed, greedy_max_coverage(A, w, spec.n, pos, view_marginals=_ranks(spec)[0], initial=initial)


@method
class LocalSearch(Heuristic):
    """best-improvement swap search from lazy greedy"""

    name, models, options = "local-search", _KC, SwapOptions

    @override
    def search(self, instance, spec, options, ctx):
        fixed, start = _swap_start(instance, spec, options)
        A, w, pos = instance.visibility, instance.weights, instance.position_of_pose
        return swap_local_search(A, w, start, pos, deadline=ctx.deadline, fixed=fixed, marginals=_ranks(spec)[1])


@method
class Ils(Heuristic):
    """iterated swap search with random kicks from lazy greedy"""

    name, models, options, stochastic = "ils", _KC, SwapOptions, True

    @override
    def search(self, instance, spec, options, ctx):
        fixed, start = _swap_start(instance, spec, options)
        return iterated_swap_search(
            instance.visibility,
            instance.weights,
            start,
            instance.position_of_pose,
            restarts=options.restarts,
            deadline=ctx.deadline,
            seed=ctx.seed,
            kick=options.kick,
            patience=options.patience,
            fixed=fixed,
            marginals=_ranks(spec)[1],
        )
