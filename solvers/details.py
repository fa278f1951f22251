"""What each method family says beyond a Result's common fields (``Result.extra``), typed:
one TypedDict per family (or method), declared by every method class (``details``) and checked
by the conformance suite — a key a method writes that its type does not declare fails there.
The JSON stays a plain object; these types say what may be in it and what it means.
"""

from __future__ import annotations

from typing import Any, TypedDict


class SettleDetails(TypedDict, total=False):
    """Added by settle to any Result: the phases a time limit cut before their work budget
    was spent, and why a method's own "optimal" was not kept."""

    time_limit_cut: list[str]
    status_note: str


class ExactDetails(SettleDetails, total=False):
    """An exact method: the path (pyomo, matrix; lagrangian or lp when a bound proved the
    warm start), the solver's message, objective and bound as it reported them, the model's
    size, the reductions' report, the points no pose sees, the work of the warm start and
    LP phases, the k-coverage quality's check, whether the warm start was reported instead
    (fallback), and the solver's own counters (HiGHS: mip_gap, nodes, inconsistent; SCIP:
    nodes, n_solutions; CBC: sol_status)."""

    path: str
    solver_message: str
    solver_objective: float | None
    solver_bound: float | None
    model_size: dict[str, int]
    reductions: dict[str, Any]
    uncoverable_points: list[int]
    work: dict[str, dict]
    quality: dict[str, Any]
    fallback: str
    mip_gap: float
    nodes: int
    inconsistent: bool
    n_solutions: int
    sol_status: int


class HeuristicDetails(SettleDetails, total=False):
    """A heuristic: its work stats (iterations, restarts, why it stopped; no clock
    readings), the k-coverage quality's check, the points no pose sees (set cover)."""

    stats: dict[str, Any]
    quality: dict[str, Any]
    uncoverable_points: list[int]


class MultiresDetails(SettleDetails, total=False):
    """multires: the best run's level trace, its K and m and best level, every run's
    record, and whether every camera is an instance pose."""

    levels: list[dict]
    best_level: str
    best_K: int
    best_m: float
    sweep: list[dict]
    realizable: bool


class BiobjectiveDetails(ExactDetails, total=False):
    """biobjective: stage 2's exact details and stage 1's summary."""

    stage1: dict[str, Any]


class ParetoDetails(ExactDetails, total=False):
    """pareto: the largest n's exact details and the whole front, one row per n (n, status,
    objective, coverage %, bound, gap, time)."""

    front: list[dict[str, Any]]


class BlackBoxDetails(SettleDetails, total=False):
    """fst-pso, bo, cma: the best score, the evaluations made, the run index and the trace."""

    best_score: float
    evaluations: int
    r: int
    trace: list[dict]
    solver_message: str


class RefineDetails(SettleDetails, total=False):
    """refine: the discrete pool's optimum, bound and status, the certified cells left, the
    bracket's history, the model's coverage, the grid's filters its cameras obey, and the
    per-mount bounds (the mounts where a better design may still be: each with the most any
    design using it can reach, from the last round's LP prices of its cells)."""

    bound_note: str
    cells_left: int
    continuous_design_objective: float
    discrete_bound: float | None
    discrete_optimum: float | None
    discrete_status: str
    filters: dict
    history: list[dict]
    model_coverage: float
    mount_bounds: list[dict]
    reported: str
    time_model_s: float


class MinlpDetails(SettleDetails, total=False):
    """minlp: SCIP's objective and bound of the MINLP, its size, whether the cameras were
    polished, SCIP's message."""

    minlp_bound: float | None
    minlp_objective: float | None
    n_conflicts: int
    n_pairs: int
    polished: bool
    solver_message: str
