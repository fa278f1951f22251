"""The interface of a MIP backend: one class per solver interface (the solver's own API on
the sparse matrix model, or a Pyomo interface), registered with :func:`backend`.

A backend says which Python packages it needs (:meth:`Backend.unavailable` says why it
cannot run here), builds the solver's native options once per run from the call's context
and the method's options (:meth:`Backend.options`: gap, seed, threads, the time left, the
log, the user's raw ``params``), and maps the solver's own statuses to a
(:class:`~cpo.solvers.result.Status`, termination) pair in one table (``STATUS``), so that an
iteration limit or an interrupt is not reported as a time limit and a gap limit not as a
plain optimum. The exact methods (:mod:`cpo.solvers.exact`) look their backend up here.
"""

from __future__ import annotations

import importlib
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


class Backend:
    """solver: the method's name (highs, scip, cbc, cvxpy-highs, cvxpy-scip); path: "matrix"
    or "pyomo"; packages: the Python packages it imports."""

    solver: ClassVar[str]
    path: ClassVar[str] = "matrix"
    packages: ClassVar[tuple[str, ...]] = ()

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

    def options(self, ctx: Context, opts: ExactOptions) -> dict:
        """The solver's native options for one run, from the context and the method options."""
        raise NotImplementedError

    def solve(self, model, ctx: Context, opts: ExactOptions, start) -> RawSolution:
        """Solve ``model`` (a MatrixModel, or a Pyomo model on the pyomo path) from ``start``."""
        raise NotImplementedError


_BACKENDS: dict[tuple[str, str], Backend] = {}


def backend(cls: type[Backend]) -> type[Backend]:
    """Register a backend class (the class decorator of every backend)."""
    key = (cls.solver, cls.path)
    if key in _BACKENDS and type(_BACKENDS[key]) is not cls:
        raise SolverError(f"two backends for {cls.solver} on the {cls.path} path")
    _BACKENDS[key] = cls()
    return cls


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
