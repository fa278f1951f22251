"""The result types of every method: :class:`Result` (what a method produced, verified),
its :class:`Status` and the finer :class:`Termination` (how a run stopped) and
:class:`SolutionStatus` (how good its solution is). Results are made only by
:func:`cpo.solvers.settle.settle`.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field, replace
from enum import StrEnum
from pathlib import Path
from typing import Any

import numpy as np

from cpo.core import schema
from cpo.core.atomic import atomic_write_text
from cpo.core.camera import Camera
from cpo.core.errors import InputError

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


_LIMITS = frozenset({Termination.TIME_LIMIT, Termination.WORK_LIMIT, Termination.NODE_LIMIT, Termination.INTERRUPTED})
_TERMINATION_OF = {  # what a status implies when nothing more is known
    Status.OPTIMAL: Termination.COMPLETED,
    Status.FEASIBLE: Termination.COMPLETED,
    Status.INFEASIBLE: Termination.INFEASIBLE,
    Status.TIME_LIMIT: Termination.TIME_LIMIT,
    Status.ERROR: Termination.ERROR,
}
SCHEMA = schema.VERSIONS["Result"][1]  # 2 adds termination and solution_status (1 had only status)


def status_of(termination: Termination, solution: SolutionStatus) -> Status:
    """The one-word status, derived from the two that say everything: how the run stopped
    and how good its solution is. Optimal or infeasible as the solution status says (a
    bound within the gap, a proof of no solution); else an error when the run failed,
    time-limit when a limit (time, work, nodes) or an interrupt stopped it, feasible for a
    verified solution without its proof, and an error when there is no verified solution."""
    if solution == SolutionStatus.OPTIMAL:
        return Status.OPTIMAL
    if solution == SolutionStatus.INFEASIBLE:
        return Status.INFEASIBLE
    if termination == Termination.ERROR:
        return Status.ERROR
    if termination in _LIMITS:
        return Status.TIME_LIMIT
    return Status.FEASIBLE if solution == SolutionStatus.FEASIBLE else Status.ERROR


def solution_status_of(status: Status, has_solution: bool, verified: bool) -> SolutionStatus:
    """The solution status a Result's status, solution and verification imply."""
    if status == Status.OPTIMAL:
        return SolutionStatus.OPTIMAL
    if status == Status.INFEASIBLE:
        return SolutionStatus.INFEASIBLE
    return SolutionStatus.FEASIBLE if has_solution and verified else SolutionStatus.NONE


def termination_of(status: Status, gap: float | None, reported: Termination | str | None = None) -> Termination:
    """How a run stopped: what the method or its backend reported when it agrees with the
    status (:func:`status_of` gives the status back); else what the status implies
    (optimal at a gap > 0: gap reached)."""
    if reported is not None:
        term = Termination(reported)
        if status == Status.INFEASIBLE:  # a proof that no solution exists: nothing else ended it
            return Termination.INFEASIBLE
        if status == Status.OPTIMAL or status_of(term, solution_status_of(status, True, True)) == status:
            return term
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
        # a Result of schema 1 (no termination, no solution status): derived from its status;
        # a termination that contradicts the status (a changed status) gives way to it
        term = termination_of(self.status, self.gap, self.termination)
        object.__setattr__(self, "termination", term)
        # always what the status implies (a Result changed with with_(status=...) stays consistent)
        solution = solution_status_of(self.status, self.has_solution, self.verified)
        object.__setattr__(self, "solution_status", solution)
        # the status as the two derive it: a solution that failed verification is an error
        object.__setattr__(self, "status", status_of(term, solution))

    @property
    def selected(self) -> tuple[int, ...]:
        """The instance pose ids of the cameras that are instance poses, ascending."""
        return tuple(sorted(c.pose_id for c in self.cameras if c.pose_id is not None))

    @property
    def has_solution(self) -> bool:
        return self.objective is not None

    def with_(self, **changes) -> Result:
        return replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        d = {k: getattr(self, k) for k in self.__dataclass_fields__}
        d["status"] = self.status.value
        d["schema"] = SCHEMA
        d["cameras"] = [c.to_dict() for c in self.cameras]
        d["selected"] = list(self.selected)
        return schema.finite(json.loads(json.dumps(d, default=_json_default)))

    def untimed(self) -> dict[str, Any]:
        """The Result as a dict without what a clock measured (``time_s``, ``timings_s`` and
        every key ending in ``_s`` at any depth): what must be identical when the same call
        runs again with the same seed, on a fast or a slow machine, unless a time limit cut it
        (then ``extra["time_limit_cut"]`` says so)."""
        return untimed(self.to_dict())

    def to_json(self, path: str | os.PathLike | None = None) -> str:
        """The Result as JSON text; with ``path``, also written there (atomically)."""
        text = json.dumps(self.to_dict(), indent=2, allow_nan=False) + "\n"
        if path is not None:
            atomic_write_text(path, text)
        return text

    @classmethod
    def from_dict(cls, d: dict) -> Result:
        if not isinstance(d, dict):
            raise InputError(f"not a cpo Result: expected a JSON object, got {type(d).__name__}")
        d = dict(d)
        schema.check_version(d, "Result", "")
        cams = d.get("cameras", [])
        if not isinstance(cams, list):
            raise InputError(f"not a cpo Result: cameras must be a list, got {type(cams).__name__}")
        for key, kind in (("params", dict), ("extra", dict), ("provenance", dict), ("timings_s", dict)):
            if d.get(key) is not None and not isinstance(d[key], kind):
                raise InputError(f"not a cpo Result: {key} must be a JSON object, got {type(d[key]).__name__}")
        unknown = sorted(set(d) - set(cls.__dataclass_fields__) - {"selected"})
        if unknown:
            raise InputError(f"not a cpo Result: unknown keys {', '.join(unknown[:5])}")
        for key in ("objective", "bound", "gap", "time_s", "covered_weight", "coverage_pct"):
            v = d.get(key)
            if v is not None and (isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v)):
                raise InputError(f"not a cpo Result: {key} must be a finite number, got {v!r}")
        try:
            kw = {k: d[k] for k in cls.__dataclass_fields__ if k in d}
            kw["cameras"] = tuple(Camera.from_dict(c) for c in cams)
            return cls(**kw)
        except (KeyError, TypeError, ValueError, AttributeError) as e:
            raise InputError(f"not a cpo Result ({e})") from None


MAX_RESULT_BYTES = 256 * 2**20  # a Result of 100,000 cameras is about 40 MB


def load_result(path: str | os.PathLike) -> Result:
    """Read a Result written by :meth:`Result.to_json` (schema 1 or 2)."""
    path = Path(path)
    data = schema.read_document(path, "result file", max_bytes=MAX_RESULT_BYTES)
    try:
        return Result.from_dict(data)
    except InputError as e:
        raise InputError(f"{path}: {e}") from None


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
