"""The objective of a model, in one place: the value of a selection or of per-point view
counts, whether a selection is feasible, and the bound that needs no solver. ``settle``
(what a Result reports), the exact path (on the reduced problem), the heuristics' local
search and the reductions' users all evaluate through :class:`Objective`."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from cpo.core.quality import Quality

from .problem import Model, pose_costs
from .specs import KCoverage, MaxCoverage


@dataclass(frozen=True)
class Objective:
    """The objective of ``spec``: max coverage (the weight of the points seen), k-coverage
    (sum_j w_j f(views_j), f(0) = 0, f(1), f(2), ... = view_values, constant after the
    last), set cover (the cost of the cameras, minimized). ``marginals``: a k-coverage
    quality given by its marginal values f(k) - f(k - 1) instead (the local search's form;
    evaluated by :class:`cpo.core.quality.Quality`)."""

    spec: Model
    marginals: tuple[float, ...] | None = None

    @classmethod
    def of_marginals(cls, marginals=None) -> Objective:
        """Max coverage (``marginals`` None) or the k-coverage of these marginal values."""
        if marginals is None:  # f = 1 for a point seen at least once, evaluated as a quality
            return cls(MaxCoverage(), (1.0,))
        return cls(KCoverage(), tuple(float(v) for v in marginals))

    @property
    def maximize(self) -> bool:
        return self.spec.maximize

    def of_views(self, weights: np.ndarray, views: np.ndarray) -> float:
        """The value of per-point view counts ``views`` (J,) with point weights (J,)."""
        if self.marginals is not None:
            return float((weights * Quality(self.marginals).value(views)).sum())
        if self.spec.counts_views:
            f = np.concatenate([[0.0], np.asarray(self.spec.view_values, dtype=float)])
            return float((weights * f[np.minimum(views, len(f) - 1)]).sum())
        return float(weights[views > 0].sum())

    @staticmethod
    def views(A: sp.spmatrix, cols) -> np.ndarray:
        """(J,) how many of the columns ``cols`` of the (J, P) matrix ``A`` see each point."""
        cols = list(cols)
        if not cols:
            return np.zeros(A.shape[0], np.int64)
        return np.asarray(A[:, cols].sum(axis=1)).ravel().astype(np.int64)

    def value(self, A: sp.spmatrix, weights: np.ndarray, cols, costs: np.ndarray | None = None) -> float:
        """The objective of the columns ``cols`` (set cover: the sum of their ``costs``)."""
        if self.spec.covers:
            cols = np.asarray(list(cols), dtype=np.int64)
            return float((np.ones(A.shape[1]) if costs is None else costs)[cols].sum())
        return self.of_views(weights, self.views(A, cols))

    def score(self, A, weights, cols, costs=None) -> float:
        """The value oriented so that higher is better (set cover: minus the cost)."""
        v = self.value(A, weights, cols, costs)
        return v if self.maximize else -v

    def feasible(self, A, weights, cols, total_weight: float) -> bool:
        """Set cover: the columns cover every point of ``A`` (or the share p of
        ``total_weight``); else: n columns (at most n without exact_n)."""
        cols = list(cols)
        spec = self.spec
        if spec.covers:
            covered = self.views(A, cols) > 0
            if spec.p >= 1.0:
                return bool(covered.all())
            return float(weights[covered].sum()) >= spec.p * total_weight - 1e-9
        return len(cols) == spec.n or (not spec.exact_n and len(cols) <= spec.n)

    def trivial_bound(self, weights: np.ndarray, seen_by: np.ndarray) -> float | None:
        """A bound without a solver, from how many poses see each point (``seen_by`` (J,)):
        max coverage, the weight some pose sees (continuous orientation: all of it);
        k-coverage, each point seen by as many of the n cameras as poses see it; set cover
        none."""
        spec = self.spec
        if spec.covers:
            return None
        if spec.continuous:  # continuous cameras may see points no pose sees
            return float(weights.sum())
        if spec.counts_views:
            return self.of_views(weights, np.minimum(seen_by, self.spec.n))
        return float(weights[seen_by > 0].sum())


def objective_value(instance, spec: Model, selected, views: np.ndarray | None = None) -> float:
    """The model's objective for a selection of pose ids, computed from the instance alone."""
    obj = Objective(spec)
    if spec.covers:
        return obj.value(instance.visibility, instance.weights, selected, pose_costs(instance, spec))
    if views is None:
        views = obj.views(instance.visibility, np.asarray(list(selected), dtype=np.int64))
    return obj.of_views(instance.weights, views)
