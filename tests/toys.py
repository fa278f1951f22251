"""Instances without geometry for unit tests: a few poses as point sets."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from cpo.instances.instance import Instance


def tiny(cols, n_points, positions=None, weights=None, costs=None):
    """An instance without geometry from a list of point sets, one per pose."""
    r = [j for c in cols for j in c]
    c = [p for p, cs in enumerate(cols) for _ in cs]
    A = sp.csc_matrix((np.ones(len(r), bool), (r, c)), shape=(n_points, len(cols)))
    return Instance.from_matrix(A, positions, weights, costs, name="tiny")
