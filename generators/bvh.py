"""A bounding-volume hierarchy over a point set, and frustum queries on it, compiled with numba.

The thesis's visibility step tests millions of viewing pyramids against tens of thousands of
occupied voxels and a thousand control points. A pyramid is convex (five planes), so a box
of points can be classified at once: entirely outside one plane (skip it), entirely inside
all planes (take every point), or straddling (descend). Decisions on single points use the
same arithmetic as :func:`cpo.generators.frustum.inside_mask`, so results are identical to
the brute-force test; box shortcuts only apply with a safety margin around the tolerance.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba as nb
import numpy as np

_MARGIN = 1e-7  # box decisions must be unambiguous by this much beyond the tolerance
_STACK = 256


@dataclass(frozen=True)
class PointTree:
    """points: (M, 3) float64 in leaf order; ids: (M,) int64 original index of each point;
    centre, half: (K, 3) float64 box centre and half extent per node; left, right: (K,)
    int64 children (-1 for a leaf); start, end: (K,) int64 point range of each node."""

    points: np.ndarray
    ids: np.ndarray
    centre: np.ndarray
    half: np.ndarray
    left: np.ndarray
    right: np.ndarray
    start: np.ndarray
    end: np.ndarray

    @property
    def arrays(self) -> tuple:
        return (self.points, self.ids, self.centre, self.half, self.left, self.right, self.start, self.end)

    def __len__(self) -> int:
        return int(self.points.shape[0])


@nb.njit(cache=True)
def _build(points, leaf_size):
    m = points.shape[0]
    order = np.arange(m)
    cap = 2 * m + 1
    lo = np.empty((cap, 3))
    hi = np.empty((cap, 3))
    left = -np.ones(cap, np.int64)
    right = -np.ones(cap, np.int64)
    start = np.zeros(cap, np.int64)
    end = np.zeros(cap, np.int64)
    n_nodes = 1
    start[0] = 0
    end[0] = m
    stack = np.empty(cap, np.int64)
    top = 0
    stack[0] = 0
    top = 1
    while top > 0:
        top -= 1
        node = stack[top]
        s = start[node]
        e = end[node]
        for a in range(3):
            lo[node, a] = np.inf
            hi[node, a] = -np.inf
        for i in range(s, e):
            for a in range(3):
                v = points[order[i], a]
                if v < lo[node, a]:
                    lo[node, a] = v
                if v > hi[node, a]:
                    hi[node, a] = v
        if e - s <= leaf_size:
            continue
        axis = 0
        ext = hi[node, 0] - lo[node, 0]
        for a in range(1, 3):
            if hi[node, a] - lo[node, a] > ext:
                ext = hi[node, a] - lo[node, a]
                axis = a
        seg = order[s:e].copy()
        key = np.empty(e - s)
        for i in range(e - s):
            key[i] = points[seg[i], axis]
        srt = np.argsort(key, kind="mergesort")
        for i in range(e - s):
            order[s + i] = seg[srt[i]]
        mid = (s + e) // 2
        lc = n_nodes
        rc = n_nodes + 1
        n_nodes += 2
        start[lc] = s
        end[lc] = mid
        start[rc] = mid
        end[rc] = e
        left[node] = lc
        right[node] = rc
        stack[top] = rc
        stack[top + 1] = lc
        top += 2
    return order, lo[:n_nodes], hi[:n_nodes], left[:n_nodes], right[:n_nodes], start[:n_nodes], end[:n_nodes]


def build_tree(points: np.ndarray, leaf_size: int = 8) -> PointTree:
    """Build a median-split tree over ``points`` (M, 3)."""
    pts = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3)
    if len(pts) == 0:
        z3 = np.zeros((0, 3))
        zi = np.zeros(0, np.int64)
        return PointTree(pts, zi, z3, z3, zi, zi, zi, zi)
    order, lo, hi, left, right, start, end = _build(pts, int(leaf_size))
    return PointTree(
        points=np.ascontiguousarray(pts[order]),
        ids=order.astype(np.int64),
        centre=0.5 * (lo + hi),
        half=0.5 * (hi - lo),
        left=left,
        right=right,
        start=start,
        end=end,
    )


@nb.njit(cache=True, inline="always")
def _point_in(planes, q0, q1, q2, tol):
    for i in range(planes.shape[0]):
        v = planes[i, 0] * q0 + planes[i, 1] * q1
        v = v + planes[i, 2] * q2
        v = v + planes[i, 3]
        if not v >= -tol:
            return False
    return True


@nb.njit(cache=True, inline="always")
def _box_state(planes, centre, half, node, tol):
    """0: entirely outside; 1: entirely inside; 2: undecided."""
    inside = True
    for i in range(planes.shape[0]):
        nx = planes[i, 0]
        ny = planes[i, 1]
        nz = planes[i, 2]
        c = nx * centre[node, 0] + ny * centre[node, 1] + nz * centre[node, 2] + planes[i, 3]
        r = abs(nx) * half[node, 0] + abs(ny) * half[node, 1] + abs(nz) * half[node, 2]
        if c + r < -tol - _MARGIN:
            return 0
        if c - r < -tol + _MARGIN:
            inside = False
    return 1 if inside else 2


@nb.njit(cache=True)
def count_inside(planes, points, ids, centre, half, left, right, start, end, tol, limit):  # noqa: ARG001 (the tree's arrays, whole)
    """Number of points inside the planes, counting stops once it exceeds ``limit``."""
    if points.shape[0] == 0:
        return 0
    stack = np.empty(_STACK, np.int64)
    stack[0] = 0
    top = 1
    count = 0
    while top > 0:
        top -= 1
        node = stack[top]
        st = _box_state(planes, centre, half, node, tol)
        if st == 0:
            continue
        if st == 1:
            count += end[node] - start[node]
        elif left[node] < 0:
            for i in range(start[node], end[node]):
                if _point_in(planes, points[i, 0], points[i, 1], points[i, 2], tol):
                    count += 1
        else:
            stack[top] = right[node]
            stack[top + 1] = left[node]
            top += 2
            continue
        if count > limit:
            return count
    return count


@nb.njit(cache=True)
def list_inside(planes, points, ids, centre, half, left, right, start, end, tol, out):
    """Write the original ids of the points inside the planes to ``out``; return how many."""
    if points.shape[0] == 0:
        return 0
    stack = np.empty(_STACK, np.int64)
    stack[0] = 0
    top = 1
    n = 0
    while top > 0:
        top -= 1
        node = stack[top]
        st = _box_state(planes, centre, half, node, tol)
        if st == 0:
            continue
        if st == 1:
            for i in range(start[node], end[node]):
                out[n] = ids[i]
                n += 1
        elif left[node] < 0:
            for i in range(start[node], end[node]):
                if _point_in(planes, points[i, 0], points[i, 1], points[i, 2], tol):
                    out[n] = ids[i]
                    n += 1
        else:
            stack[top] = right[node]
            stack[top + 1] = left[node]
            top += 2
    return n
