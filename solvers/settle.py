"""The one place where results are settled.

:func:`settle` turns what a method found into a :class:`Result`: it re-evaluates the chosen
cameras from their own geometry with the instance's coverage rule, recomputes the objective
from that evaluation, checks the model's side rules, picks the best valid bound, and decides
the status: ``optimal`` only when that bound is within the requested gap. No method builds a
Result any other way.
"""

from __future__ import annotations

import math
import time

import numpy as np

from cpo.core.provenance import result_provenance
from cpo.generators.rules import rule_of
from cpo.models.objective import Objective
from cpo.models.problem import pose_costs
from cpo.models.spacing import metres_per_unit, too_close
from cpo.models.specs import model_of

from .result import Result, Status, Termination, termination_of


def relative_gap(objective: float | None, bound: float | None) -> float | None:
    if objective is None or bound is None or not math.isfinite(bound):
        return None
    return abs(bound - objective) / max(abs(objective), 1e-9)


def objective_of(instance, spec, cameras, views: np.ndarray) -> float:
    """The model's objective of ``cameras`` whose views per point are ``views`` (J,) (set
    cover: their costs; a camera that is not an instance pose costs 1)."""
    if spec.covers:
        costs = pose_costs(instance, spec)
        return float(sum(costs[c.pose_id] if c.pose_id is not None else 1.0 for c in cameras))
    return Objective(spec).of_views(instance.weights, views)


def trivial_bound(instance, spec) -> float | None:
    """A bound that needs no solver (:meth:`cpo.models.objective.Objective.trivial_bound`)."""
    seen_by = np.asarray(instance.by_point.getnnz(axis=1)).ravel()
    return Objective(spec).trivial_bound(instance.weights, seen_by)


def _integral(instance, spec) -> bool:
    """Whether every feasible objective value is an integer (then bounds can be rounded)."""
    if spec.covers:
        c = pose_costs(instance, spec)
        return bool(np.all(c == np.round(c)))
    if spec.counts_views:
        return False
    w = instance.weights
    return bool(np.all(w == np.round(w)))


def best_bound(
    instance, spec, objective: float | None, bounds: dict[str, float | None]
) -> tuple[float | None, str | None]:
    """The tightest of the named ``bounds`` that is valid for ``objective`` (a maximization
    bound below the objective, or a minimization bound above it, is no bound), with the
    trivial bound added; rounded to an integer where every objective value is one."""
    cands = dict(bounds)
    if spec.maximize:
        cands.setdefault("coverable weight", trivial_bound(instance, spec))
    tol = 1e-6 * max(1.0, abs(objective or 0.0))
    best, source = None, None
    for name, b in cands.items():
        if b is None or not math.isfinite(b):
            continue
        b = float(b)
        if objective is not None and ((b < objective - tol) if spec.maximize else (b > objective + tol)):
            continue
        if _integral(instance, spec):
            b = float(math.floor(b + 1e-6)) if spec.maximize else float(math.ceil(b - 1e-6))
        if best is None or (b < best if spec.maximize else b > best):
            best, source = b, name
    return best, source


def _check_model(instance, spec, cameras, views, covered: float, total: float, tol: float) -> list[str]:
    problems = []
    ids = [c.pose_id for c in cameras if c.pose_id is not None]
    if len(set(ids)) != len(ids):
        problems.append("a pose is selected twice")
    n = len(cameras)
    if spec.n is not None:  # a model of n cameras
        if spec.exact_n and n != spec.n:
            problems.append(f"{n} cameras selected, the model asks for exactly {spec.n}")
        if not spec.exact_n and n > spec.n:
            problems.append(f"{n} cameras selected, the model allows at most {spec.n}")
    if spec.one_per_position:
        pos = [c.position_id for c in cameras if c.position_id is not None]
        if len(set(pos)) != len(pos):
            problems.append("two cameras share a mount position")
    if spec.min_distance_m:
        at = np.array([c.position for c in cameras], dtype=np.float64).reshape(-1, 3) * metres_per_unit(instance)
        close = too_close(at, spec.min_distance_m)
        problems += [
            f"cameras {i} and {j} are {d:.3g} m apart, closer than {spec.min_distance_m:g} m" for i, j, d in close
        ]
    if spec.budget is not None:
        costs = pose_costs(instance, spec)
        spent = float(sum(costs[c.pose_id] if c.pose_id is not None else 1.0 for c in cameras))
        if spent > spec.budget * (1 + tol) + tol:
            problems.append(f"cost {spent:.6g} exceeds the budget {spec.budget:.6g}")
    if spec.covers:
        coverable = np.asarray(instance.by_point.getnnz(axis=1)).ravel() > 0
        if spec.p >= 1.0:
            missed = int((coverable & (views == 0)).sum())
            if missed:
                problems.append(f"{missed} coverable points are not covered")
        elif covered < spec.p * total * (1 - tol) - tol:
            problems.append(f"covered weight {covered:.6g} is below {spec.p:.4g} of {total:.6g}")
    return problems


def _matrix_agreement(instance, ev, cameras) -> list[str]:
    """Cameras that are instance poses must see exactly their column of the visibility matrix."""
    problems = []
    for c, cam in enumerate(cameras):
        if cam.pose_id is None or not 0 <= cam.pose_id < instance.n_poses:
            continue
        a = instance.visibility.indices[
            instance.visibility.indptr[cam.pose_id] : instance.visibility.indptr[cam.pose_id + 1]
        ]
        b = ev.seen.indices[ev.seen.indptr[c] : ev.seen.indptr[c + 1]]
        if not np.array_equal(np.sort(a), np.sort(b)):
            problems.append(
                f"pose {cam.pose_id}: its geometry sees {len(b)} points under the instance's rule, "
                f"the visibility matrix lists {len(a)}"
            )
    return problems


def _evaluate(instance, spec, cameras, claimed_objective, problems, total: float):
    """The cameras re-evaluated with the instance's rule: (objective, covered weight, points
    covered, every problem found: the rule's, the matrix's, the method's, the model's, and a
    claimed objective the cameras do not achieve)."""
    ev = rule_of(instance).evaluate(cameras)
    views = ev.views
    seen = views > 0
    covered, n_cov = float(instance.weights[seen].sum()), int(seen.sum())
    objective = objective_of(instance, spec, cameras, views)
    problems = list(ev.problems) + _matrix_agreement(instance, ev, cameras) + list(problems or [])
    problems += _check_model(instance, spec, cameras, views, covered, total, 1e-6)
    if claimed_objective is not None:
        excess = (claimed_objective - objective) if spec.maximize else (objective - claimed_objective)
        if excess > 1e-6 * max(1.0, abs(objective)):
            problems.append(
                f"the method reports {claimed_objective:.6g}, the cameras achieve {objective:.6g} under the "
                "instance's rule"
            )
    return objective, covered, n_cov, problems


def _status(status: Status, solved: bool, verified: bool, rgap: float | None, gap: float) -> tuple[Status, list[str]]:
    """The reported status: optimal exactly when a verified solution's bound is within the
    gap; a method's own "optimal" without that proof becomes feasible (with a note)."""
    notes: list[str] = []
    if solved:
        if verified and rgap is not None and rgap <= gap + 1e-12:
            status = Status.OPTIMAL
        elif status == Status.OPTIMAL:
            status = Status.FEASIBLE
            notes.append(
                "the method stopped as optimal but no bound within the requested gap proves it"
                if verified
                else "not verified, so not reported as optimal"
            )
    return status, notes


def _cover_infeasible(instance, spec, total: float) -> str:
    """Why a set cover has no solution: the most any selection can cover, and the largest
    share p that is feasible."""
    seen = np.asarray(instance.by_point.getnnz(axis=1)).ravel() > 0
    most = float(instance.weights[seen].sum())
    share = most / total if total > 0 else 0.0
    if spec.p * total <= most * (1 + 1e-9):
        return (
            f"the poses together cover {100 * share:.2f} % of the point weight (p = {spec.p:g} asks for less), but "
            "no selection with one camera per mount position reaches p: allow several (one_per_position=False)"
        )
    most_p = math.floor(share * 1e4) / 1e4
    return (
        f"no selection covers p = {spec.p:g} of the point weight: at most {int(seen.sum())} of {instance.n_points} "
        f"points ({100 * share:.2f} % of the weight) are seen by any pose; ask for p <= {most_p:g}"
    )


def _final_status(instance, spec, status, solved, verified, gaps, ext: dict, cut, total) -> tuple[Status, dict]:
    """The Result's status (``gaps``: the proven relative gap and the requested one) and its
    extra with the notes that explain the status and the phases a time limit cut."""
    status, notes = _status(status, solved, verified, *gaps)
    ext |= {"time_limit_cut": list(dict.fromkeys(cut))} if cut else {}
    if status == Status.INFEASIBLE and spec.covers:
        notes = [*notes, _cover_infeasible(instance, spec, total)]
    notes = [n for n in (ext.get("status_note"),) if n] + notes  # the method's own note first
    ext |= {"status_note": "; ".join(notes)} if notes else {}
    if cut and solved and status == Status.FEASIBLE:
        status = Status.TIME_LIMIT
    return status, ext


def settle(
    instance,
    spec,
    *,
    method: str,
    cameras,
    status: Status | str,
    solved: bool = True,
    bounds: dict[str, float | None] | None = None,
    claimed_objective: float | None = None,
    gap: float = 1e-4,
    started: float,
    seed: int | None = None,
    params: dict | None = None,
    extra: dict | None = None,
    timings: dict | None = None,
    problems: list[str] | None = None,
    cut: list[str] | tuple[str, ...] = (),
    termination: Termination | str | None = None,
) -> Result:
    """The verified Result of ``cameras`` found by ``method`` on ``instance`` for ``spec``.

    status: what the method says (``optimal`` is kept only if the best bound is within
    ``gap``); solved: whether it has a solution at all; bounds: named bounds it proved
    ({"solver": ..., "LP relaxation": ...}); claimed_objective: its own value, which must not
    beat what the cameras achieve; started: perf_counter time the call began; problems: what
    it found wrong with the cameras itself; cut: its phases the call's time limit stopped
    before their work budget was spent (then a result not proven optimal is ``time-limit``
    and ``extra["time_limit_cut"]`` names them); termination: how it (or its solver) says
    it stopped (default: what the status implies)."""
    cameras = tuple(cameras)
    t = time.perf_counter()
    status = Status(status)
    total = float(instance.weights.sum())
    if not solved and status == Status.OPTIMAL:
        status = Status.ERROR
    objective, covered, n_cov, problems = (
        _evaluate(instance, spec, cameras, claimed_objective, problems, total)
        if solved
        else (None, 0.0, 0, ["no solution to verify"])
    )
    bound, source = best_bound(instance, spec, objective, bounds or {})
    rgap = relative_gap(objective, bound)
    verified = solved and not problems
    status, ext = _final_status(instance, spec, status, solved, verified, (rgap, gap), dict(extra or {}), cut, total)
    msg = (
        "ok: cameras re-evaluated with the instance's rule; objective, cardinality, positions, budget, cover"
        if verified
        else "; ".join(problems)
    )
    tim = dict(timings or {})
    tim["verify"] = round(time.perf_counter() - t, 4)
    return Result(
        status=status,
        objective=objective,
        bound=bound,
        gap=rgap,
        time_s=round(time.perf_counter() - started, 4),
        cameras=cameras,
        method=method,
        model=spec.kind,
        instance=instance.name,
        seed=seed,
        params=dict(params or {}),
        bound_source=source,
        covered_weight=covered,
        coverage_pct=100.0 * covered / total if total > 0 else 0.0,
        n_covered=n_cov,
        n_points=instance.n_points,
        verified=verified,
        verification=msg,
        provenance=result_provenance(instance),
        timings_s=tim,
        extra=ext,
        termination=termination_of(status, rgap, termination),
    )


def reverified(instance, result: Result) -> Result:
    """``result`` settled again from its cameras (:func:`settle`): the objective, the
    coverage and the verification recomputed from their geometry under the instance's rule
    and the Result's own model, whatever the file says; its objective is the claim they
    must achieve, its bound is kept where it is valid, its status only where they support
    it. ``extra["saved"]`` holds what the file said when that differs; its clock readings
    stay the run's own."""
    if not result.cameras and result.objective is None:  # saved without a solution: nothing to re-evaluate
        return result
    gap = result.params.get("gap")
    again = settle(
        instance,
        model_of(result.model, result.params),
        method=result.method,
        cameras=result.cameras,
        status=result.status if result.status != Status.ERROR else Status.FEASIBLE,
        bounds={result.bound_source or "saved": result.bound},
        claimed_objective=result.objective,
        gap=gap if isinstance(gap, int | float) and not isinstance(gap, bool) else 1e-4,
        started=0.0,
        seed=result.seed,
        params=result.params,
        extra=result.extra,
        termination=result.termination,
    )
    saved = {"objective": result.objective, "coverage_pct": result.coverage_pct, "verified": result.verified}
    same = {"objective": again.objective, "coverage_pct": again.coverage_pct, "verified": again.verified}
    extra = again.extra | ({"saved": saved} if saved != same else {})
    return again.with_(time_s=result.time_s, timings_s=result.timings_s, extra=extra)


def spent(
    instance,
    spec,
    method: str,
    ctx,
    params: dict | None = None,
    note: str = "the time limit ran out before the first step (start-up and loading took it)",
    cut: str = "start",
    started: float | None = None,
) -> Result:
    """The Result of a run the time limit left no time for (its start-up and loading took
    it, or a front's smaller n did): no solution, ``time-limit``, ``note`` says why and
    ``cut`` names the step not started; ``started``: when its time counts from (default:
    the call's start)."""
    return settle(
        instance,
        spec,
        method=method,
        cameras=(),
        status=Status.TIME_LIMIT,
        solved=False,
        gap=ctx.gap,
        started=ctx.deadline.start if started is None else started,
        seed=ctx.seed,
        params=params if params is not None else {**spec.fields(), "time_limit": ctx.deadline.user_limit},
        extra={"status_note": note},
        cut=[cut],
        termination=Termination.TIME_LIMIT,
    )
