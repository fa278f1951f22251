"""The bi-objective methods: Pub1's lexicographic method, and the whole coverage / camera
count front. Meta-solvers over any exact method of the registry.

lexicographic: stage 1 finds the fewest cameras whose coverage reaches a share p of the
point weight (one orientation per position); stage 2 maximizes the coverage with that
number of cameras fixed, warm-started from stage 1's selection.
pareto: the best coverage for every n = 1 .. n_max, each with its proof of optimality or
its gap, each warm-started from the previous n's solution.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass

from cpo.core.errors import InputError
from cpo.models.problem import Model, ModelKind
from cpo.models.specs import MaxCoverage, SetCover

from .details import BiobjectiveDetails, ParetoDetails
from .options import Context, ExactOptions
from .registry import MethodBase, get, method
from .result import Result, Status
from .settle import spent


def _exact(method: str):
    m = get(method)
    if m.family != "exact":
        raise InputError(f"the bi-objective methods need an exact method, got {method} ({m.family})")
    return m


def lexicographic(
    instance,
    p: float = 0.95,
    method: str = "highs",
    ctx: Context | None = None,
    one_per_position: bool = True,
    opts: ExactOptions | None = None,
) -> Result:
    """Run both stages; the Result is stage 2's, with stage 1 under extra["stage1"]."""
    ctx = ctx or Context()
    m = _exact(method)
    opts = opts or ExactOptions()
    s1 = m.run(
        instance,
        SetCover(p=p, one_per_position=one_per_position),
        opts,
        ctx.limited(ctx.deadline.share(0.5)),
    )
    stage1 = {
        "status": s1.status.value,
        "cameras": len(s1.cameras),
        "bound": s1.bound,
        "gap": s1.gap,
        "coverage_pct": s1.coverage_pct,
        "selected": list(s1.selected),
        "time_s": s1.time_s,
        "verified": s1.verified,
    }
    if not s1.has_solution:
        return s1.with_(model="biobjective", extra=s1.extra | {"stage1": stage1})
    n_star = len(s1.cameras)
    s2 = m.run(
        instance,
        MaxCoverage(n=n_star, one_per_position=one_per_position),
        dataclasses.replace(opts, start=tuple(s1.selected)),
        ctx,
    )
    status = s2.status
    extra = s2.extra | {"stage1": stage1}
    if s1.status != Status.OPTIMAL and status == Status.OPTIMAL:
        status = Status.FEASIBLE  # the camera count itself is not proven minimal
    if s1.status == Status.TIME_LIMIT:  # stage 1 had half the time limit and was stopped by it
        status = Status.TIME_LIMIT
        extra["time_limit_cut"] = ["stage 1 (set cover)", *extra.get("time_limit_cut", [])]
    return s2.with_(
        model="biobjective",
        status=status,
        params=s2.params | {"p": p, "stage1_cameras": n_star},
        extra=extra,
        time_s=round(ctx.deadline.elapsed(), 4),
    )


@dataclass(frozen=True)
class Front:
    """The best coverage for n = 1 .. n_max: one Result per n."""

    results: tuple[Result, ...]

    def rows(self) -> list[dict]:
        """One row per n: n, status, objective, coverage %, bound, gap, time."""
        return [
            {
                "n": len(r.cameras) if r.has_solution else r.params.get("n"),
                "status": r.status.value,
                "objective": r.objective,
                "coverage_pct": r.coverage_pct,
                "bound": r.bound,
                "gap": r.gap,
                "time_s": r.time_s,
            }
            for r in self.results
        ]

    def to_dict(self) -> dict:
        return {"front": self.rows(), "results": [r.to_dict() for r in self.results]}


def pareto(
    instance,
    n_max: int = 10,
    method: str = "highs",
    ctx: Context | None = None,
    one_per_position: bool = True,
    opts: ExactOptions | None = None,
) -> Front:
    """Best coverage for n = 1 .. n_max (the time limit shared equally, unused time passed on)."""
    if n_max < 1:
        raise InputError(f"n_max must be >= 1, got {n_max}")
    ctx = ctx or Context()
    m = _exact(method)
    opts = opts or ExactOptions()
    out: list[Result] = []
    prev: tuple[int, ...] = ()
    skipped: Result | None = None
    for n in range(1, n_max + 1):
        spec = MaxCoverage(n=n, one_per_position=one_per_position)
        if ctx.deadline.expired():  # the limit is spent: the rest of the front is not started
            note = "not started: the time limit was spent on the smaller n"
            skipped = skipped or spent(instance, spec, method, ctx, spec.fields(), note, "front", time.perf_counter())
            out.append(skipped.with_(params=spec.fields()))
            continue
        share = ctx.deadline.share(1.0 / (n_max - n + 1))
        r = m.run(instance, spec, dataclasses.replace(opts, start=prev or None), ctx.limited(share))
        out.append(r)
        prev = tuple(r.selected)
    return Front(tuple(out))


@dataclass(frozen=True)
class InnerExactOptions(ExactOptions):
    """inner: the exact method of every stage (the bi-objective method's two, the front's one
    per n); every other field is its option."""

    inner: str = "highs"

    def exact(self) -> ExactOptions:
        """The inner method's own options."""
        return ExactOptions(**{f.name: getattr(self, f.name) for f in dataclasses.fields(ExactOptions)})


@method
class Lexicographic(MethodBase):
    """Pub1's lexicographic method: the fewest cameras reaching p, then the best coverage with as many"""

    name, family, models, options = "biobjective", "meta", (ModelKind.BIOBJECTIVE,), InnerExactOptions
    details = BiobjectiveDetails

    def run(self, instance, spec: Model, options: InnerExactOptions, ctx: Context) -> Result:
        r = lexicographic(instance, spec.p, options.inner, ctx, spec.one_per_position, options.exact())
        return r.with_(method=f"biobjective:{options.inner}")


@method
class ParetoFront(MethodBase):
    """the best coverage for every n = 1 .. the model's n, each proven or with its gap (the front in the details)"""

    name, family, models, options = "pareto", "meta", (ModelKind.MAX_COVERAGE,), InnerExactOptions
    details = ParetoDetails

    def run(self, instance, spec: Model, options: InnerExactOptions, ctx: Context) -> Result:
        front = pareto(instance, spec.n, options.inner, ctx, spec.one_per_position, options.exact())
        last = front.results[-1]  # the model's n: the Result; every n in the details
        return last.with_(
            method=f"pareto:{options.inner}",
            extra=last.extra | {"front": front.rows()},
            time_s=round(ctx.deadline.elapsed(), 4),
        )
