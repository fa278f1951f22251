"""A model as a highspy.Highs object: for solving, and for writing MPS / LP files with
HiGHS's writer (much faster than a modelling layer for millions of nonzeros)."""

from __future__ import annotations

import contextlib
import os
import sys

import numpy as np

from .matrix import MatrixModel

_banner_shown = False


@contextlib.contextmanager
def _quiet_stdout():
    """Silence the C library's stdout (HiGHS prints a banner when the first Highs is made)."""
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 1)
            yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)


_scheduler_threads: int | None = None  # what HiGHS's process-wide thread scheduler was started with


def use_threads(threads: int | None) -> None:
    """Make the next HiGHS run in this process use ``threads`` (None or 0: HiGHS's default).

    HiGHS starts one thread scheduler per process, with the thread count of the first run,
    and refuses a later run that asks for another count ("the scheduler has already been
    initialized"): a grid worker that ran a heuristic (whose LP bound uses the default)
    and then an exact method with threads=1 got no solution. So the scheduler is reset
    whenever the count changes."""
    global _scheduler_threads
    want = int(threads or 0)
    if _scheduler_threads is not None and _scheduler_threads != want:
        import highspy

        highspy.Highs.resetGlobalScheduler(True)
    _scheduler_threads = want


def new_highs(threads: int | None = None):
    """A silent highspy.Highs for a run with ``threads`` (see :func:`use_threads`)."""
    global _banner_shown
    import highspy

    use_threads(threads)

    if _banner_shown:
        h = highspy.Highs()
    else:
        try:
            with _quiet_stdout():
                h = highspy.Highs()
        except OSError:  # no usable file descriptor 1
            h = highspy.Highs()
        _banner_shown = True
    h.setOptionValue("output_flag", False)
    return h


def to_highs(model: MatrixModel, names: bool = False):
    """A highspy.Highs holding ``model`` (silent; options not yet set)."""
    import highspy

    inf = highspy.kHighsInf
    h = new_highs()
    lp = highspy.HighsLp()
    lp.num_col_ = model.n_vars
    lp.num_row_ = model.n_rows
    lp.col_cost_ = model.c
    lp.col_lower_ = model.lb
    lp.col_upper_ = model.ub
    lp.row_lower_ = np.where(np.isfinite(model.row_lo), model.row_lo, -inf)
    lp.row_upper_ = np.where(np.isfinite(model.row_hi), model.row_hi, inf)
    A = model.A.tocsc()
    A.sort_indices()
    lp.a_matrix_.format_ = highspy.MatrixFormat.kColwise
    lp.a_matrix_.start_ = A.indptr.astype(np.int32)
    lp.a_matrix_.index_ = A.indices.astype(np.int32)
    lp.a_matrix_.value_ = A.data.astype(np.float64)
    lp.a_matrix_.num_col_ = model.n_vars
    lp.a_matrix_.num_row_ = model.n_rows
    lp.sense_ = highspy.ObjSense.kMaximize if model.sense == "max" else highspy.ObjSense.kMinimize
    lp.integrality_ = [highspy.HighsVarType.kInteger if i else highspy.HighsVarType.kContinuous for i in model.integer]
    if names:
        lp.col_names_ = model.var_names()
        lp.row_names_ = model.row_names()
    h.passModel(lp)
    return h


def write_model(model: MatrixModel, path: str) -> None:
    """Write ``model`` as MPS or LP (by the file's suffix) with readable names."""
    h = to_highs(model, names=True)
    h.writeModel(str(path))
