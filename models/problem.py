"""What is optimized: the model kinds and their parameters, independent of the modelling layer.

max-coverage             maximize the weight of the points seen by n cameras (compact form)
max-coverage-linearized  the same, in the thesis's linearized-product form (small instances)
set-cover                fewest cameras (or least cost) seeing every coverable point, or a
                         fraction of the point weight
k-coverage               maximize sum_j w_j f(views_j) for a non-decreasing f given by its
                         values f(1), f(2), ... (Bogaerts et al.: reward the second view;
                         concave f is submodular, others such as "seen by >= 2" are not)
max-coverage-continuous  max coverage with each camera's yaw and pitch free in its mount's
                         box (the MINLP of cpo.models.minlp; solved by the continuous methods)
biobjective              Pub1's lexicographic model: the fewest cameras reaching a share p
                         of the weight, then the best coverage with as many
"""

from __future__ import annotations

from dataclasses import fields as dc_fields
from enum import StrEnum

import numpy as np

from cpo.core.errors import InputError


class ModelKind(StrEnum):
    """The model kinds of the module docstring (each is its own text: ``ModelKind.SET_COVER
    == "set-cover"``, so specs, JSON and the command line spell them the same way)."""

    MAX_COVERAGE = "max-coverage"
    MAX_COVERAGE_LINEARIZED = "max-coverage-linearized"
    SET_COVER = "set-cover"
    K_COVERAGE = "k-coverage"
    MAX_COVERAGE_CONTINUOUS = "max-coverage-continuous"
    BIOBJECTIVE = "biobjective"


KINDS = tuple(ModelKind)


class Model:
    """What every model answers: its ``kind``, whether it is maximized, and the
    constraints it shares. The typed models of :mod:`cpo.models.specs` (MaxCoverage,
    SetCover, KCoverage, Biobjective) are the models: formulations, reductions, methods and
    verification take them as they are. The class attributes here are what a model without
    such a field means: no cardinality (``n`` None), no camera costs, no budget."""

    n: int | None = None
    exact_n: bool = False
    cost_column: str | None = None
    budget: float | None = None
    reduce: bool = True
    min_distance_m: float | None = None
    continuous = False

    # What a model answers, so that no layer asks for its kind (each model class sets its own):
    # maximize: higher is better (set cover: the cost is minimized); covers: the points seen
    # are a constraint (a share p of the weight) and the cameras' cost the objective;
    # counts_views: a point's value grows with its views (k-coverage's f(views)).
    maximize = True
    covers = False
    counts_views = False

    @property
    def kind(self) -> ModelKind:
        raise NotImplementedError

    @property
    def formulation(self) -> str | None:
        """The name of the model's MIP formulation (its Pyomo module in cpo.models and its
        rows in :mod:`cpo.models.matrix`), None for a model solved otherwise."""
        return None

    @property
    def view_marginals(self) -> np.ndarray | None:
        """f(k) - f(k - 1) of a model that counts views (what swap searches and bounds
        optimize), None for one that counts a point once."""
        return None

    @property
    def lp_fixable(self) -> bool:
        """Whether LP reduced-cost fixing and pose dominance apply (compact max coverage with
        n cameras, no costs or budget)."""
        return False

    @property
    def swappable(self) -> bool:
        """Whether a selection of n cameras is improved by exchanging one camera for another
        (a cardinality model without a budget: max coverage, k-coverage)."""
        return False

    def fields(self) -> dict:
        """The model's own fields ({name: value}, tuples as lists): what a Result records."""
        return {f.name: list(v) if isinstance(v := getattr(self, f.name), tuple) else v for f in dc_fields(self)}


def check_spacing(model) -> None:
    """Refuse a negative minimum camera distance, or one without one camera per mount."""
    d = model.min_distance_m
    if d is None:
        return
    if not (isinstance(d, (int, float)) and d >= 0 and np.isfinite(d)):
        raise InputError(f"min_distance_m must be a distance >= 0 (metres), got {d!r}")
    if d > 0 and not model.one_per_position:
        raise InputError("min_distance_m keeps cameras apart, so it needs one camera per mount (one_per_position)")


def check_costs(model, needs_budget: bool) -> None:
    """Refuse a cost column that is not a column name (letters, digits, "_"), or, where the
    costs matter only under a budget (``needs_budget``), one given without a budget."""
    c = model.cost_column
    if c is None:
        return
    if not isinstance(c, str) or not c.isidentifier() or not c.isascii():
        raise InputError(f"cost_column: expected the name of a poses column (letters, digits, '_'), got {c!r}")
    if needs_budget and model.budget is None:
        raise InputError(
            f"cost_column={c}: camera costs count only under a budget; give -p budget=... too (or drop cost_column)"
        )


def check_cameras(n: int) -> None:
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise InputError(f"the number of cameras must be an integer >= 1, got {n!r}")


def check_share(p: float, name: str = "p") -> None:
    if not (0 < p <= 1):
        raise InputError(f"{name} must be in (0, 1], got {p}")


def check_view_values(view_values) -> tuple[float, ...]:
    """view_values as floats, refused unless non-negative, non-decreasing and ending above 0."""
    try:
        v = np.asarray(view_values, dtype=float).ravel()
    except (TypeError, ValueError):
        raise InputError(f"view_values must be numbers f(1), f(2), ..., got {view_values!r}") from None
    if len(v) == 0 or not np.all(np.isfinite(v)) or v[-1] <= 0 or np.any(np.diff(np.concatenate([[0.0], v])) < 0):
        raise InputError(f"view_values must be non-negative, non-decreasing and end above 0, got {view_values}")
    return tuple(float(x) for x in v)


def pose_costs(instance, spec: Model) -> np.ndarray:
    """(n_poses,) camera costs."""
    if spec.cost_column is None:
        return np.ones(instance.n_poses)
    if spec.cost_column not in instance.poses.column_names:
        raise InputError(f"the instance has no poses column {spec.cost_column!r} for camera costs")
    c = instance.poses.column(spec.cost_column).to_numpy().astype(float)
    if np.any(~np.isfinite(c)) or np.any(c < 0):
        raise InputError(f"camera costs in {spec.cost_column!r} must be finite and >= 0")
    return c
