"""Which modelling path builds a model: Pyomo (the modelling layer of record) or the direct
sparse-matrix path. Solving and exporting choose the same way."""

from __future__ import annotations

from cpo.core.errors import InputError

from .problem import Model
from .reductions import Reduced

PATHS = ("auto", "pyomo", "matrix")
# the automatic choice builds Pyomo models up to this many nonzeros, the matrix path above
# (Pyomo needs tens of seconds to minutes for millions of nonzeros, the matrix path under two;
# on bulldozer-128's MIP after the fixing, 236,000 nonzeros, Pyomo's build and hand-over to
# HiGHS took 5.5 s more than the matrix path: 35.9 s against 25.3 s for the whole command)
PYOMO_MAX_NNZ = 100_000


def nnz_estimate(red: Reduced, spec: Model) -> int:
    """About how many nonzeros the model of ``spec`` on ``red`` has."""
    if spec.formulation == "linearized":
        return 7 * (red.A.nnz if spec.products == "seen" else red.n_points * red.n_poses)
    k = len(spec.view_values) if spec.counts_views else 1
    return int(red.A.nnz + k * red.n_points + 2 * red.n_poses)


def choose_path(path: str, red: Reduced, spec: Model, matrix_only: bool = False) -> str:
    """ "pyomo" or "matrix": ``path`` itself unless "auto", which takes Pyomo up to
    PYOMO_MAX_NNZ nonzeros (for a formulation that has a Pyomo module). matrix_only: the
    consumer has no Pyomo interface (cvxpy)."""
    if path not in PATHS:
        raise InputError(f"path must be one of {', '.join(PATHS)}, got {path!r}")
    if matrix_only:
        return "matrix"
    if path != "auto":
        return path
    from_pyomo = spec.formulation in pyomo_formulations()  # a registered kind may have matrix rows only
    return "pyomo" if from_pyomo and nnz_estimate(red, spec) <= PYOMO_MAX_NNZ else "matrix"


def pyomo_formulations() -> tuple[str, ...]:
    """The formulations that have a Pyomo module in cpo.models (the others: matrix rows only)."""
    return ("max_coverage", "linearized", "set_cover", "k_coverage")
