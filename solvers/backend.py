"""The template of a MIP backend: one class per solver interface (the solver's own API on
the sparse matrix model, or a Pyomo interface), registered with :func:`backend`.

A backend declares its solver's name (the exact method it makes: registering the first
backend of a new name registers the method ``cpo.solve(..., method=NAME)``), the path it
serves ("matrix" or "pyomo"; a solver without a Pyomo backend is matrix-only), the Python
packages it needs (:meth:`Backend.unavailable` says why it cannot run here), its default
threads, the raw parameters it takes after LP fixing, and its check of a user's raw
parameters. The limits of one run (the solver's own time limit, the time kept back, gap,
seed, threads) are computed here once, by one rule for every backend (:class:`Limits`);
the backend turns them into the solver's native options (:meth:`Backend.native_options`)
and maps the solver's own statuses to a (:class:`~cpo.solvers.result.Status`,
termination) pair in one table (``STATUS``), so that an iteration limit or an interrupt is
not reported as a time limit and a gap limit not as a plain optimum.
"""

from __future__ import annotations

import dataclasses
import importlib
import os
from collections.abc import Callable
from typing import ClassVar

from cpo.core.errors import SolverError

from .options import Context, ExactOptions, RawSolution


def reserve(remaining: float) -> float:
    """Seconds of the time left kept back from a MIP solver's own limit: its phases that do
    not look at the clock (HiGHS's presolve and crossover; SCIP's cleanup, and freeing a
    large model) can overrun, and the result must still be verified within the whole
    command's limit (5 % of the time left, at most 30 s: on a 600 s office MIP HiGHS overran
    by 28 s, on a 120 s one by 3 s, with no reserve; SCIP by 2.4 s at 60 s on
    tractor-scraper-128 n = 10)."""
    return min(0.05 * remaining, 30.0)


@dataclasses.dataclass(frozen=True)
class Limits:
    """What one solver run may use, from the call's context: time_s, the solver's own time
    limit (the time left less :func:`reserve` and ``hold_s``, at least the backend's floor;
    None without a limit); reserve_s, the seconds kept back; gap, seed; threads, the asked
    number or None (the solver's default)."""

    time_s: float | None
    reserve_s: float
    gap: float
    seed: int
    threads: int | None

    @classmethod
    def of(cls, ctx: Context, floor: float = 0.01, hold_s: float = 0.0) -> Limits:
        """The limits of a run started now; hold_s: further seconds the solver spends after
        its own clock stops (SCIP freeing a large model)."""
        left = ctx.deadline.remaining(floor=floor)
        keep = 0.0 if left is None else reserve(left)
        time_s = None if left is None else float(max(left - keep - hold_s, floor))
        threads = int(ctx.threads) if ctx.threads else None
        return cls(time_s, keep, float(ctx.gap), int(ctx.seed), threads)


class Backend:
    """The template every backend fills in (see the module docstring).

    solver: the exact method's name (highs, scip, cbc, cvxpy-highs, cvxpy-scip, or a new
    one); summary: the method's one line (the first backend of a name gives it); path:
    "matrix" or "pyomo"; packages: the Python packages it imports; default_threads: the
    threads the solver runs with when none are asked (None: half the machine's hardware
    threads, HiGHS's default); after_fixing: raw parameters applied after LP fixing (a
    user's own win); time_floor: the least time limit the solver is given (seconds)."""

    solver: ClassVar[str]
    summary: ClassVar[str] = ""
    path: ClassVar[str] = "matrix"
    packages: ClassVar[tuple[str, ...]] = ()
    default_threads: ClassVar[int | None] = 1
    after_fixing: ClassVar[dict] = {}
    time_floor: ClassVar[float] = 0.01

    @classmethod
    def unavailable(cls) -> str | None:
        """Why this backend cannot run here (a package that does not import), or None."""
        for pkg in cls.packages:
            try:
                importlib.import_module(pkg)
            except ImportError as e:
                return f"the Python package {pkg!r}, which cannot be imported here ({e})"
        return None

    @classmethod
    def check_params(cls, params: dict) -> None:
        """Refuse raw solver parameters (``params``) the solver would not take, before any
        work (an unknown name, a value of the wrong type or out of its range, NaN); the
        default takes them as they are."""

    @classmethod
    def threads_used(cls, threads: int | None) -> int:
        """The threads the solver runs with: the asked number, else its default. HiGHS and
        SCIP are deterministic for a fixed thread count, so a Result records it."""
        if threads:
            return int(threads)
        return cls.default_threads or max(1, (os.cpu_count() or 1) // 2)

    def limits(self, ctx: Context, hold_s: float = 0.0) -> Limits:
        """The limits of a run started now (one rule for every backend: :class:`Limits`);
        hold_s: seconds the solver spends after its own clock stops."""
        return Limits.of(ctx, self.time_floor, hold_s)

    def options(self, ctx: Context, opts: ExactOptions) -> dict:
        """The solver's native options for one run, from the context and the method options."""
        return self.native_options(self.limits(ctx), opts)

    def native_options(self, lim: Limits, opts: ExactOptions) -> dict:
        """The solver's native options for a run with limits ``lim`` (gap, seed, threads,
        time), its logging, then the user's raw params (which win)."""
        raise NotImplementedError

    def solve(self, model, ctx: Context, opts: ExactOptions, start) -> RawSolution:
        """Solve ``model`` (a MatrixModel, or a Pyomo model on the pyomo path) from ``start``."""
        raise NotImplementedError


_BACKENDS: dict[tuple[str, str], Backend] = {}


_LISTENERS: list[Callable[[type[Backend]], None]] = []


def backend(cls: type[Backend]) -> type[Backend]:
    """Register a backend class (the class decorator of every backend); the first backend of
    a new solver name is announced to the listeners (the exact methods make its method)."""
    key = (cls.solver, cls.path)
    old = type(_BACKENDS[key]) if key in _BACKENDS else cls
    # a user's backend file run again (reloaded, or its code run twice) replaces its backend;
    # cpo's own cannot be replaced
    again = old.__qualname__ == cls.__qualname__ and not old.__module__.startswith("cpo.")
    if old is not cls and not again:
        raise SolverError(f"two backends for {cls.solver} on the {cls.path} path")
    new = cls.solver not in solvers()
    _BACKENDS[key] = cls()
    if new:
        for listener in _LISTENERS:
            listener(cls)
    return cls


def on_new_solver(listener: Callable[[type[Backend]], None], first: tuple[str, ...] = ()) -> None:
    """Call ``listener`` with the first backend class of every solver name, those registered
    already (the names in ``first`` first, in that order) and those to come."""
    _LISTENERS.append(listener)
    known = solvers()
    for name in [s for s in first if s in known] + [s for s in known if s not in first]:
        listener(type(first_backend(name)))


def solvers() -> list[str]:
    """The solver names of the registered backends, in the order they were registered."""
    return list(dict.fromkeys(s for s, _ in _BACKENDS))


def paths(solver: str) -> tuple[str, ...]:
    """The paths ("matrix", "pyomo") that ``solver`` has a backend on."""
    return tuple(p for s, p in _BACKENDS if s == solver)


def first_backend(solver: str) -> Backend:
    """The first registered backend of ``solver`` (what its method's declarations come from)."""
    found = backends_of(solver)
    if not found:
        raise SolverError(f"no backend for {solver}; there are: {', '.join(solvers())}")
    return found[0]


def backends_of(solver: str) -> list[Backend]:
    """Every registered backend of ``solver``."""
    return [b for (s, _), b in _BACKENDS.items() if s == solver]


def get_backend(solver: str, path: str) -> Backend:
    """The backend of ``solver`` on ``path``, refused clearly when it cannot run here."""
    try:
        b = _BACKENDS[(solver, path)]
    except KeyError:
        have = ", ".join(f"{s} ({p})" for s, p in sorted(_BACKENDS))
        raise SolverError(f"no backend for {solver} on the {path} path; there are: {have}") from None
    why = b.unavailable()
    if why is not None:
        raise SolverError(
            f"the {solver} method needs {why}; install it (make setup installs every pinned package) "
            "or choose another method"
        )
    return b
