"""Test helpers: instances without geometry (a few poses as point sets), and a deadline that
runs out after a number of looks instead of on a clock."""

from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp

from cpo.core.instance import Instance


def tiny(cols, n_points, positions=None, weights=None, costs=None):
    """An instance without geometry from a list of point sets, one per pose."""
    r = [j for c in cols for j in c]
    c = [p for p, cs in enumerate(cols) for _ in cs]
    A = sp.csc_matrix((np.ones(len(r), bool), (r, c)), shape=(n_points, len(cols)))
    return Instance.from_matrix(A, positions, weights, costs, name="tiny")


class ChecksDeadline:
    """A deadline injected into the solver layer that expires after ``checks`` looks at it
    (no clock): a time limit tested without depending on the machine's speed."""

    def __init__(self, checks: int):
        self.left, self.limit, self.outer, self.start = checks, 1.0, None, time.perf_counter()
        self.user_limit = self.limit

    def expired(self) -> bool:
        self.left -= 1
        return self.left < 0

    def elapsed(self) -> float:
        return 0.0

    def remaining(self, floor: float = 0.0):
        return max(floor, 0.01)

    def share(self, fraction: float, floor: float = 0.0):
        return max(floor, 0.01)

    def sub(self, limit):
        return self
