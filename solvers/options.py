"""What every method is given besides its own options (:class:`Context`), the options of
the exact MIP methods, and what a MIP backend hands back before the result is settled."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cpo.core.errors import InputError
from cpo.core.progress import SolveProgress
from cpo.core.timing import Deadline

from .result import Status, Termination

PATHS = ("auto", "pyomo", "matrix")


THREADS_PER_CORE = 4  # more solver threads than this per core only slow a run down


def check_threads(n: int, what: str, lowest: int = 1) -> None:
    """Refuse a thread count below ``lowest`` or above THREADS_PER_CORE x this machine's
    cores (100,000 threads ran out of memory before the time limit could stop them)."""
    most = THREADS_PER_CORE * (os.cpu_count() or 1)
    if isinstance(n, bool) or not isinstance(n, int) or not lowest <= n <= most:
        raise InputError(
            f"{what}: expected a thread count {lowest}..{most} ({THREADS_PER_CORE} per core of this machine's "
            f"{os.cpu_count() or 1}), got {n!r}"
        )


@dataclass(frozen=True)
class Context:
    """deadline: the end of the whole call's time limit; seed: random seed of stochastic
    methods and solvers; threads: solver threads (None: the solver's default); gap: the
    relative gap at which a result counts as optimal (exact methods stop there); progress:
    where a long run reports its incumbent and bound."""

    deadline: Deadline = field(default_factory=lambda: Deadline(None))
    seed: int = 0
    threads: int | None = None
    gap: float = 1e-4
    progress: SolveProgress = field(default_factory=SolveProgress.silent)

    def __post_init__(self):
        if not (0 <= self.gap < 1):
            raise InputError(f"relative gap must be in [0, 1), got {self.gap}")
        if self.threads is not None:
            check_threads(self.threads, "threads")

    def limited(self, limit: float | None) -> Context:
        """This context with a deadline that ends at ``limit`` seconds from now or earlier."""
        from dataclasses import replace

        return replace(self, deadline=self.deadline.sub(limit))


# the exact methods' work budgets (recorded in a Result's params.budgets)
WORK_BUDGETS = (
    "warm_restarts",
    "warm_restarts_fixing",
    "lp_search_restarts",
    "lp_search_seeds",
    "lagrangian_iterations",
    "lp_cut_rounds",
)


@dataclass(frozen=True)
class ExactOptions:
    """Options of the exact MIP methods (highs, scip, cbc, cvxpy-highs, cvxpy-scip).

    path: "pyomo" (Pyomo models, the modelling layer of record), "matrix" (the sparse
    model handed to the solver directly) or "auto" (the matrix path; Pyomo only when
    asked for); warm_start: hand a heuristic
    solution to the solver; start: pose ids of a known solution to start from; fixed: pose
    ids every solution must hold (the designer's locked cameras); log_file: where the
    solver writes its log; verbose: the solver's log on the terminal; params: raw solver
    parameters passed through (HiGHS options, SCIP parameters), e.g. {"display/freq": 1};
    fixing: LP reduced-cost fixing before the MIP (:mod:`cpo.solvers.lp_fixing`; exact):
    "auto" (compact max coverage at every size, k-coverage with a concave f above
    100,000 nonzeros), "on", "off" or "large" (above 100,000 nonzeros only: the
    multiresolution method's inner solves, whose coarse problems were tuned that way);
    the work budgets: warm_restarts (the swap search's
    restarts), warm_restarts_fixing (the same before the fixing), lp_search_restarts and
    lp_search_seeds (the LP-guided search), lagrangian_iterations (the k-coverage bound's
    subgradient steps), lp_cut_rounds (the concave k-coverage LP's cutting-plane rounds)."""

    path: str = "auto"
    warm_start: bool = True
    start: tuple[int, ...] | None = None
    fixed: tuple[int, ...] = ()
    log_file: str | None = None
    verbose: bool = False
    params: dict | None = None
    fixing: str = "auto"
    warm_restarts: int = 100
    warm_restarts_fixing: int = 8
    lp_search_restarts: int = 50
    lp_search_seeds: int = 4
    lagrangian_iterations: int = 400
    lp_cut_rounds: int = 400

    def __post_init__(self):
        for k in WORK_BUDGETS:
            v = getattr(self, k)
            if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                raise InputError(f"{k} must be a whole number >= 0 (a work budget), got {v!r}")
        if self.path not in PATHS:
            raise InputError(f"path must be one of {', '.join(PATHS)}, got {self.path!r}")
        if self.fixing not in ("auto", "on", "off", "large"):
            raise InputError(f"fixing must be auto, on, off or large, got {self.fixing!r}")
        if self.log_file is not None:
            folder = Path(self.log_file).expanduser().parent
            if not folder.is_dir() or not os.access(folder, os.W_OK):
                raise InputError(f"log_file {self.log_file}: its folder {folder} does not exist or is not writable")
            log = Path(self.log_file).expanduser()
            if log.exists() and not log.is_file():
                raise InputError(
                    f"log_file {self.log_file}: not a regular file (a folder or a device); give a file path"
                )
        for key, value in (self.params or {}).items():  # a raw thread count is capped like --threads
            if "threads" in str(key).rsplit("/", 1)[-1] and isinstance(value, int) and not isinstance(value, bool):
                check_threads(value, f"params.{key}", lowest=0)


@dataclass
class RawSolution:
    """A backend's answer in the reduced problem: status (a :class:`Status`; its text is
    taken and checked); x: (n_x,) 0/1 of the reduced poses, or None; objective / bound as
    the solver reports them (its final bound, never an intermediate log line);
    termination: how the solver stopped (a :class:`Termination`), when it says more than
    the status."""

    status: Status
    x: np.ndarray | None
    objective: float | None
    bound: float | None
    message: str = ""
    stats: dict = field(default_factory=dict)
    termination: Termination | None = None

    def __post_init__(self):
        self.status = Status(self.status)
        self.termination = None if self.termination is None else Termination(self.termination)

    @property
    def columns(self) -> np.ndarray:
        if self.x is None:
            return np.zeros(0, np.int64)
        return np.flatnonzero(np.asarray(self.x) > 0.5)
