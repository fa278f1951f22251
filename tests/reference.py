"""A plain reference implementation of the pyramid visibility step, for tests.

Brute force in numpy: every pose against every control point and, for the poses that see
enough points, every vehicle voxel, with :func:`cpo.generators.frustum.inside_mask`. It
must give exactly the kept poses and visibility matrix of the compiled, tree-pruned
:func:`cpo.generators.pyramid_visibility.pyramid_visibility`.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from cpo.generators.frustum import inside_mask
from cpo.generators.pyramid_visibility import PlaneSource, PoseVisibility


def reference_visibility(
    n_positions: int,
    planes_for: PlaneSource,
    occluders: np.ndarray,
    points: np.ndarray,
    *,
    self_limit: int,
    cov_min: int,
    tol: float,
    chunk: int = 64,
    occluder_chunk: int = 256,
) -> PoseVisibility:
    occluders = np.asarray(occluders, dtype=np.float64).reshape(-1, 3)
    # a fixed shuffle spreads each chunk over the whole vehicle, so that most poses are
    # rejected by the first chunks (the result does not depend on the order)
    occluders = occluders[np.random.default_rng(0).permutation(len(occluders))]
    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    ids_all, cols_all = [], []
    n_cand = rej_self = rej_cov = 0
    for first in range(0, n_positions, chunk):
        stop = min(first + chunk, n_positions)
        planes, ids = planes_for(first, stop)
        n_cand += len(planes)
        seen = inside_mask(planes, points, tol)
        enough = seen.sum(axis=1) >= cov_min
        n_self = np.zeros(len(planes), np.int64)
        idx = np.nonzero(enough)[0]
        for a in range(0, len(occluders), occluder_chunk):
            if len(idx) == 0:
                break
            n_self[idx] += inside_mask(planes[idx], occluders[a : a + occluder_chunk], tol).sum(axis=1)
            idx = idx[n_self[idx] <= self_limit]  # a rejected pose stays rejected
        keep = enough & (n_self <= self_limit)
        rej_cov += int((~enough).sum())
        rej_self += int((enough & ~keep).sum())
        for i in np.nonzero(keep)[0]:
            ids_all.append(int(ids[i]))
            cols_all.append(np.nonzero(seen[i])[0])
    order = np.argsort(ids_all, kind="stable")
    ids = np.asarray(ids_all, dtype=np.int64)[order]
    cols = [cols_all[i] for i in order]
    indptr = np.zeros(len(cols) + 1, np.int64)
    np.cumsum([len(c) for c in cols], out=indptr[1:])
    indices = np.concatenate(cols).astype(np.int32) if cols else np.zeros(0, np.int32)
    matrix = sp.csc_matrix((np.ones(len(indices), bool), indices, indptr), shape=(len(points), len(ids)))
    # the split between the two rejection reasons depends on the order the filters run in
    return PoseVisibility(ids, matrix, n_cand, rej_self, rej_cov)
