"""The one result type of every method, and the one place where results are settled.

:func:`settle` turns what a method found into a :class:`Result`: it re-evaluates the chosen
cameras from their own geometry with the instance's coverage rule, recomputes the objective
from that evaluation, checks the model's side rules, picks the best valid bound, and decides
the status: ``optimal`` only when that bound is within the requested gap. No method builds a
Result any other way.
"""

from __future__ import annotations

import json
import math
import os
import time
from dataclasses import dataclass, field, replace
from enum import StrEnum
from pathlib import Path
from typing import Any

import numpy as np

from cpo.atomic import atomic_write_text
from cpo.errors import InputError
from cpo.generators.rules import rule_of
from cpo.instances.camera import Camera
from cpo.models.objective import Objective
from cpo.models.problem import ModelKind, pose_costs
from cpo.provenance import result_provenance

TIMING_KEYS = ("seconds", "started_utc")


def untimed(v):
    """A value (a Result's dict, a grid line) with every timing left out, recursively: keys
    ending in ``_s``, "seconds" and the start time."""
    if isinstance(v, dict):
        return {k: untimed(x) for k, x in v.items() if not (k.endswith("_s") or k in TIMING_KEYS)}
    if isinstance(v, list):
        return [untimed(x) for x in v]
    return v


def differences(a, b, path: str = "") -> list[str]:
    """Where two JSON-like values differ, one line per leaf ("path: a != b"); [] when equal
    (e.g. two Results' :meth:`Result.untimed` dicts)."""
    if isinstance(a, dict) and isinstance(b, dict):
        return [d for k in sorted(a.keys() | b.keys()) for d in differences(a.get(k), b.get(k), f"{path}.{k}")]
    if isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        return [d for i, (x, y) in enumerate(zip(a, b, strict=True)) for d in differences(x, y, f"{path}[{i}]")]
    return [] if a == b else [f"{path}: {a!r} != {b!r}"]


class Status(StrEnum):
    """OPTIMAL: proved within the requested gap; FEASIBLE: a solution without that proof;
    INFEASIBLE: proved to have no solution; TIME_LIMIT: stopped by the time limit (the best
    solution found is kept); ERROR: the method failed (the message says why)."""

    OPTIMAL = "optimal"
    FEASIBLE = "feasible"
    INFEASIBLE = "infeasible"
    TIME_LIMIT = "time-limit"
    ERROR = "error"


class Termination(StrEnum):
    """How a run stopped. GAP_REACHED: at the requested gap (a bound proves it);
    COMPLETED: it ran to its end (an exact solver's proof, a heuristic's own work budget or
    local optimum); TIME_LIMIT: the call's time limit; WORK_LIMIT: a solver's iteration or
    solution limit; NODE_LIMIT: a solver's node limit; INTERRUPTED: stopped from outside;
    INFEASIBLE: proved that no solution exists; ERROR: the method failed."""

    GAP_REACHED = "gap-reached"
    COMPLETED = "completed"
    TIME_LIMIT = "time-limit"
    WORK_LIMIT = "work-limit"
    NODE_LIMIT = "node-limit"
    INTERRUPTED = "interrupted"
    INFEASIBLE = "infeasible"
    ERROR = "error"


class SolutionStatus(StrEnum):
    """How good the reported solution is: OPTIMAL (a bound within the gap proves it),
    FEASIBLE (verified, not proven optimal), NONE (no verified solution), INFEASIBLE."""

    OPTIMAL = "optimal"
    FEASIBLE = "feasible"
    NONE = "none"
    INFEASIBLE = "infeasible"


_TERMINATION_OF = {
    Status.OPTIMAL: Termination.COMPLETED,
    Status.FEASIBLE: Termination.COMPLETED,
    Status.INFEASIBLE: Termination.INFEASIBLE,
    Status.TIME_LIMIT: Termination.TIME_LIMIT,
    Status.ERROR: Termination.ERROR,
}
SCHEMA = 2  # the Result JSON's version: 2 adds termination and solution_status (1 had only status)


def solution_status_of(status: Status, has_solution: bool, verified: bool) -> SolutionStatus:
    """The solution status a Result's status, solution and verification imply."""
    if status == Status.OPTIMAL:
        return SolutionStatus.OPTIMAL
    if status == Status.INFEASIBLE:
        return SolutionStatus.INFEASIBLE
    return SolutionStatus.FEASIBLE if has_solution and verified else SolutionStatus.NONE


def termination_of(status: Status, gap: float | None, reported: Termination | str | None = None) -> Termination:
    """How a run stopped: what the method or its backend reported, checked against the
    status; else what the status implies (optimal at a gap > 0: gap reached)."""
    if reported is not None:
        t = Termination(reported)
        if status != Status.TIME_LIMIT or t in (
            Termination.TIME_LIMIT,
            Termination.WORK_LIMIT,
            Termination.NODE_LIMIT,
            Termination.INTERRUPTED,
        ):
            return t
    if status == Status.OPTIMAL and gap is not None and gap > 0:
        return Termination.GAP_REACHED
    return _TERMINATION_OF[status]


@dataclass(frozen=True)
class Result:
    """What a method produced, verified.

    status: a :class:`Status`; objective: the model's objective of ``cameras``, recomputed
    from their geometry (None without a solution); bound: the best proven bound on the
    optimum (``bound_source`` says whose: the solver's, the LP relaxation, the greedy
    certificate, the coverable weight); gap: |bound - objective| / |objective|; time_s: wall
    time of the whole call; cameras: every chosen camera with its geometry (instance poses
    and cameras the instance does not list alike); method, model: what ran; seed, params:
    the method's and the model's parameters; covered_weight, coverage_pct, n_covered,
    n_points: the coverage of the cameras under the instance's rule; verified /
    verification: the re-evaluation and the model's rules held (or what failed);
    provenance: the instance (profile, parameter digest, source sha256, counts), its rule,
    cpo's version and git revision; timings_s: per step; extra: method-specific details.
    """

    status: Status
    objective: float | None
    bound: float | None
    gap: float | None
    time_s: float
    cameras: tuple[Camera, ...]
    method: str
    model: str
    instance: str = ""
    seed: int | None = None
    params: dict = field(default_factory=dict)
    bound_source: str | None = None
    covered_weight: float = 0.0
    coverage_pct: float = 0.0
    n_covered: int = 0
    n_points: int = 0
    verified: bool = False
    verification: str = ""
    provenance: dict = field(default_factory=dict)
    timings_s: dict = field(default_factory=dict)
    extra: dict = field(default_factory=dict)
    termination: Termination | None = None
    solution_status: SolutionStatus | None = None

    def __post_init__(self):
        try:
            object.__setattr__(self, "status", Status(self.status))
        except ValueError:
            raise InputError(
                f"unknown status {self.status!r}; expected one of {', '.join(s.value for s in Status)}"
            ) from None
        object.__setattr__(self, "cameras", tuple(self.cameras))
        # a Result of schema 1 (no termination, no solution status): derived from its status
        term = termination_of(self.status, self.gap, self.termination)
        object.__setattr__(self, "termination", term)
        sol = self.solution_status or solution_status_of(self.status, self.has_solution, self.verified)
        object.__setattr__(self, "solution_status", SolutionStatus(sol))

    @property
    def selected(self) -> tuple[int, ...]:
        """The instance pose ids of the cameras that are instance poses, ascending."""
        return tuple(sorted(c.pose_id for c in self.cameras if c.pose_id is not None))

    @property
    def has_solution(self) -> bool:
        return self.objective is not None

    @property
    def all_poses(self) -> bool:
        """Whether every camera is one of the instance's poses."""
        return all(c.pose_id is not None for c in self.cameras)

    def with_(self, **changes) -> Result:
        return replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        d = {k: getattr(self, k) for k in self.__dataclass_fields__}
        d["status"] = self.status.value
        d["schema"] = SCHEMA
        d["cameras"] = [c.to_dict() for c in self.cameras]
        d["selected"] = list(self.selected)
        return json.loads(json.dumps(d, default=_json_default))

    def untimed(self) -> dict[str, Any]:
        """The Result as a dict without what a clock measured (``time_s``, ``timings_s`` and
        every key ending in ``_s`` at any depth): what must be identical when the same call
        runs again with the same seed, on a fast or a slow machine, unless a time limit cut it
        (then ``extra["time_limit_cut"]`` says so)."""
        return untimed(self.to_dict())

    def to_json(self, path: str | os.PathLike | None = None) -> str:
        """The Result as JSON text; with ``path``, also written there (atomically)."""
        text = json.dumps(self.to_dict(), indent=2) + "\n"
        if path is not None:
            atomic_write_text(path, text)
        return text

    @classmethod
    def from_dict(cls, d: dict) -> Result:
        try:
            kw = {k: d[k] for k in cls.__dataclass_fields__ if k in d}
            kw["cameras"] = tuple(Camera.from_dict(c) for c in d.get("cameras", []))
            return cls(**kw)
        except (KeyError, TypeError) as e:
            raise InputError(f"not a cpo Result ({e})") from None


def load_result(path: str | os.PathLike) -> Result:
    """Read a Result written by :meth:`Result.to_json`."""
    path = Path(path)
    try:
        return Result.from_dict(json.loads(path.read_text()))
    except FileNotFoundError:
        raise InputError(f"{path}: no such result file") from None
    except json.JSONDecodeError as e:
        raise InputError(f"{path}: not a JSON result file ({e})") from None


def _json_default(o):
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, float) and not math.isfinite(o):
        return None
    if isinstance(o, Path):
        return str(o)
    return str(o)


def relative_gap(objective: float | None, bound: float | None) -> float | None:
    if objective is None or bound is None or not math.isfinite(bound):
        return None
    return abs(bound - objective) / max(abs(objective), 1e-9)


def objective_of(instance, spec, cameras, views: np.ndarray) -> float:
    """The model's objective of ``cameras`` whose views per point are ``views`` (J,) (set
    cover: their costs; a camera that is not an instance pose costs 1)."""
    if spec.kind == ModelKind.SET_COVER:
        costs = pose_costs(instance, spec)
        return float(sum(costs[c.pose_id] if c.pose_id is not None else 1.0 for c in cameras))
    return Objective(spec).of_views(instance.weights, views)


def trivial_bound(instance, spec) -> float | None:
    """A bound that needs no solver (:meth:`cpo.models.objective.Objective.trivial_bound`)."""
    seen_by = np.asarray(instance.by_point.getnnz(axis=1)).ravel()
    return Objective(spec).trivial_bound(instance.weights, seen_by)


def _integral(instance, spec) -> bool:
    """Whether every feasible objective value is an integer (then bounds can be rounded)."""
    if spec.kind == ModelKind.SET_COVER:
        c = pose_costs(instance, spec)
        return bool(np.all(c == np.round(c)))
    if spec.kind == ModelKind.K_COVERAGE:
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
    if spec.kind in (
        ModelKind.MAX_COVERAGE,
        ModelKind.MAX_COVERAGE_LINEARIZED,
        ModelKind.K_COVERAGE,
        ModelKind.MAX_COVERAGE_CONTINUOUS,
    ):
        if spec.exact_n and n != spec.n:
            problems.append(f"{n} cameras selected, the model asks for exactly {spec.n}")
        if not spec.exact_n and n > spec.n:
            problems.append(f"{n} cameras selected, the model allows at most {spec.n}")
    if spec.one_per_position:
        pos = [c.position_id for c in cameras if c.position_id is not None]
        if len(set(pos)) != len(pos):
            problems.append("two cameras share a mount position")
    if spec.budget is not None:
        costs = pose_costs(instance, spec)
        spent = float(sum(costs[c.pose_id] if c.pose_id is not None else 1.0 for c in cameras))
        if spent > spec.budget * (1 + tol) + tol:
            problems.append(f"cost {spent:.6g} exceeds the budget {spec.budget:.6g}")
    if spec.kind == ModelKind.SET_COVER:
        coverable = np.asarray(instance.by_point.getnnz(axis=1)).ravel() > 0
        if spec.cover_fraction >= 1.0:
            missed = int((coverable & (views == 0)).sum())
            if missed:
                problems.append(f"{missed} coverable points are not covered")
        elif covered < spec.cover_fraction * total * (1 - tol) - tol:
            problems.append(f"covered weight {covered:.6g} is below {spec.cover_fraction:.4g} of {total:.6g}")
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
    status, notes = _status(status, solved, verified, rgap, gap)
    ext = dict(extra or {}) | ({"time_limit_cut": list(dict.fromkeys(cut))} if cut else {})
    ext |= {"status_note": "; ".join(notes)} if notes else {}
    if cut and solved and status == Status.FEASIBLE:
        status = Status.TIME_LIMIT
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
