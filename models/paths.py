"""Which modelling path builds a model: Pyomo (the modelling layer of record) or the direct
sparse-matrix path. Solving and exporting choose the same way."""

from __future__ import annotations

from cpo.core.errors import InputError

PATHS = ("auto", "pyomo", "matrix")
# "auto" is the matrix path: the same rows as Pyomo's, without Pyomo's import (0.75 s with
# scipy.stats, which its dependency scan loads, measured in `cpo solve car-M`) or its model
# build (car-M n = 5, 1,193 columns: 0.43-0.62 s in four runs; bulldozer-128's MIP after the
# fixing, 236,000 nonzeros: 35.9 s against 25.3 s for the whole command, an earlier measurement)


def choose_path(path: str, matrix_only: bool = False) -> str:
    """ "pyomo" or "matrix": ``path`` itself unless "auto", which is the matrix path (the
    model Pyomo builds, row for row, built directly: Pyomo only when asked for, -o
    path=pyomo). matrix_only: the consumer has no Pyomo interface (cvxpy)."""
    if path not in PATHS:
        raise InputError(f"path must be one of {', '.join(PATHS)}, got {path!r}")
    return "matrix" if matrix_only or path == "auto" else path
