"""Whether a point lies in a physical camera's field of view and range (compiled kernels).

A camera is (position, right, up, view) with unit axes; a point with camera coordinates
u = r . right, v = r . up, w = r . view (r = point - position) at distance |r| is in view of
a pinhole camera iff near <= |r| <= far, w > 0, -t_left w <= u <= t_right w and
-t_down w <= v <= t_up w; of a fisheye iff near <= |r| <= far and w >= cos(half fov) |r|.
``cam`` is :meth:`cpo.generators.camera_model.CameraModel.as_array`. The generator and the
coverage rule use these same kernels, so both decide every point identically.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np


@nb.njit(cache=True, inline="always")
def in_view(cam, rx, ry, rz, vx, vy, vz, ux, uy, uz, wx, wy, wz, dist):
    """The test of the module docstring for one point; (vx, vy, vz) is the right axis, (ux,
    uy, uz) up and (wx, wy, wz) the view."""
    w = rx * wx + ry * wy + rz * wz
    u = rx * vx + ry * vy + rz * vz
    v = rx * ux + ry * uy + rz * uz
    if dist < cam[5] or dist > cam[6]:
        return False
    if cam[0] == 0.0:
        if w <= 0.0:
            return False
        return (-cam[1] * w <= u <= cam[2] * w) and (-cam[3] * w <= v <= cam[4] * w)
    return w >= cam[1] * dist


@nb.njit(cache=True, inline="always")
def _test(cam, pos, right, up, view, q):
    rx = q[0] - pos[0]
    ry = q[1] - pos[1]
    rz = q[2] - pos[2]
    dist = math.sqrt(rx * rx + ry * ry + rz * rz)
    return in_view(cam, rx, ry, rz, right[0], right[1], right[2], up[0], up[1], up[2], view[0], view[1], view[2], dist)


@nb.njit(parallel=True, cache=True)
def count_in_view(mounts, views, rights, ups, valid, cand_ptr, cand_idx, points, cam, counts):
    """counts[i, k] = points among mount i's candidates (CSR cand_ptr/cand_idx) in view of
    orientation k (-1 where valid[i, k] is False). mounts (N, 3); views, rights, ups (N, K, 3)."""
    for i in nb.prange(mounts.shape[0]):
        for k in range(views.shape[1]):
            if not valid[i, k]:
                counts[i, k] = -1
                continue
            c = 0
            for t in range(cand_ptr[i], cand_ptr[i + 1]):
                if _test(cam, mounts[i], rights[i, k], ups[i, k], views[i, k], points[cand_idx[t]]):
                    c += 1
            counts[i, k] = c


@nb.njit(parallel=True, cache=True)
def list_in_view(pos_ids, ks, mounts, views, rights, ups, cand_ptr, cand_idx, points, cam, indptr, indices):
    """Write the points in view of pose p = (mount pos_ids[p], orientation ks[p]) to
    indices[indptr[p]:indptr[p + 1]] (sized by :func:`count_in_view`)."""
    for p in nb.prange(pos_ids.shape[0]):
        i = pos_ids[p]
        k = ks[p]
        n = indptr[p]
        for t in range(cand_ptr[i], cand_ptr[i + 1]):
            j = cand_idx[t]
            if _test(cam, mounts[i], rights[i, k], ups[i, k], views[i, k], points[j]):
                indices[n] = j
                n += 1


@nb.njit(parallel=True, cache=True)
def _cameras(positions, views, rights, ups, points, cam, out):
    for c in nb.prange(positions.shape[0]):
        for j in range(points.shape[0]):
            out[c, j] = _test(cam, positions[c], rights[c], ups[c], views[c], points[j])


def cameras_in_view(positions, views, rights, ups, points, cam) -> np.ndarray:
    """(C, J) bool: point j in view of camera c (all arrays (C, 3) / (J, 3), unit axes)."""
    f = np.float64
    out = np.zeros((len(positions), len(points)), dtype=np.bool_)
    _cameras(
        np.ascontiguousarray(positions, f),
        np.ascontiguousarray(views, f),
        np.ascontiguousarray(rights, f),
        np.ascontiguousarray(ups, f),
        np.ascontiguousarray(points, f),
        np.ascontiguousarray(cam, f),
        out,
    )
    return out


@nb.njit(parallel=True, cache=True)
def count_all_in_view(positions, views, rights, ups, points, cam, counts):
    """counts[p] = points (J, 3) in view of camera p (positions, views, rights, ups (P, 3))."""
    for p in nb.prange(positions.shape[0]):
        c = 0
        for j in range(points.shape[0]):
            if _test(cam, positions[p], rights[p], ups[p], views[p], points[j]):
                c += 1
        counts[p] = c


@nb.njit(parallel=True, cache=True)
def list_all_in_view(positions, views, rights, ups, points, cam, indptr, indices):
    """Write the points in view of camera p to indices[indptr[p]:indptr[p + 1]] (sized by
    :func:`count_all_in_view`)."""
    for p in nb.prange(positions.shape[0]):
        n = indptr[p]
        for j in range(points.shape[0]):
            if _test(cam, positions[p], rights[p], ups[p], views[p], points[j]):
                indices[n] = j
                n += 1
