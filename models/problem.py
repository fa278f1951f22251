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
                         (cover_fraction) of the weight, then the best coverage with as many
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

import numpy as np

from cpo.errors import InputError

from .quality import Quality

PRODUCTS = ("all", "seen")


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


@dataclass(frozen=True)
class ModelSpec:
    """kind: one of KINDS. n: number of cameras (max / k coverage); exact_n: sum x = n (else
    <= n); one_per_position: at most one orientation per mount position; cost_column: a
    poses column holding camera costs (None: every camera costs 1); budget: largest total
    cost; cover_fraction: set cover: share of the total point weight to cover (1: every
    coverable point); view_values: k-coverage f(1), f(2), ... (non-decreasing, f(0) = 0,
    constant after the last; concave for a submodular objective); max_products: the
    linearized form refuses to build more product variables than this; products: the
    linearized form's products, "all" (one per (point, pose) pair, J * P, as the thesis
    built it) or "seen" (only the pairs with
    g_jp = 1; the others have coefficient 0 in every cover row, so the optimum is the same);
    reduce: apply the exact reductions before solving."""

    kind: ModelKind = ModelKind.MAX_COVERAGE
    n: int = 5
    exact_n: bool = True
    one_per_position: bool = True
    cost_column: str | None = None
    budget: float | None = None
    cover_fraction: float = 1.0
    view_values: tuple[float, ...] = (1.0, 1.5)
    max_products: int = 2_000_000
    products: str = "all"
    reduce: bool = True

    def __post_init__(self):
        if self.kind not in KINDS:
            raise InputError(f"unknown model {self.kind!r}; expected one of {', '.join(KINDS)}")
        object.__setattr__(self, "kind", ModelKind(self.kind))
        if self.kind != ModelKind.SET_COVER and self.n < 1:
            raise InputError(f"the number of cameras must be >= 1, got {self.n}")
        if not (0 < self.cover_fraction <= 1):
            raise InputError(f"cover_fraction must be in (0, 1], got {self.cover_fraction}")
        if self.products not in PRODUCTS:
            raise InputError(f"products must be one of {', '.join(PRODUCTS)}, got {self.products!r}")
        if self.budget is not None and self.budget < 0:
            raise InputError(f"budget must be >= 0, got {self.budget}")
        v = np.asarray(self.view_values, dtype=float)
        if len(v) == 0 or not np.all(np.isfinite(v)) or v[-1] <= 0 or np.any(np.diff(np.concatenate([[0.0], v])) < 0):
            raise InputError(
                f"view_values must be non-negative, non-decreasing and end above 0, got {self.view_values}"
            )

    @property
    def maximize(self) -> bool:
        return self.kind != ModelKind.SET_COVER

    @property
    def concave(self) -> bool:
        """k-coverage: whether f is concave (the objective monotone submodular; the MIP's
        views need no binary variables). A non-concave f (e.g. "seen by >= 2") is solved
        with ordered binary views."""

        return Quality(tuple(float(v) for v in self.marginal_values)).submodular

    @property
    def marginal_values(self) -> np.ndarray:
        """f(k) - f(k-1) for k = 1..K."""
        return np.diff(np.concatenate([[0.0], np.asarray(self.view_values, dtype=float)]))


def pose_costs(instance, spec: ModelSpec) -> np.ndarray:
    """(n_poses,) camera costs."""
    if spec.cost_column is None:
        return np.ones(instance.n_poses)
    if spec.cost_column not in instance.poses.column_names:
        raise InputError(f"the instance has no poses column {spec.cost_column!r} for camera costs")
    c = instance.poses.column(spec.cost_column).to_numpy().astype(float)
    if np.any(~np.isfinite(c)) or np.any(c < 0):
        raise InputError(f"camera costs in {spec.cost_column!r} must be finite and >= 0")
    return c
