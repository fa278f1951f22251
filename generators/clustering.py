"""Orientation-aware SLIC clustering of surface points with normals (thesis Pub2/Pub3,
spec section 10), deterministic, for the multiresolution solver and for any point cloud.

Points are 6-D (position, normal). With N points and K clusters, S = cbrt(floor(N / K)) is
the grid interval and D = sqrt((m * d_s / S)^2 + d_n^2) the distance (d_s spatial, d_n
between normals; m = 1 as in the thesis's code, the paper writes 2). Seeds: downsample on a
voxel grid of leaf S, bin the downsampled normals on a Fibonacci sphere lattice of about 2K
bins, take the first entry of each non-empty bin, fill up to K at regular intervals from
the rest, and snap every seed to its nearest original point. Each centre claims the points
within S (spatially) that it is closer to (in D) than their current centre; empty clusters
are dropped, means recomputed, and floor(n_outliers / (N / K)) new seeds added among the
unassigned points the same way, until the outlier count changes by less than 10 % or no
seed can be added (at most ``max_iter`` rounds); leftovers go to the spatially nearest
centre.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba as nb
import numpy as np
from scipy.spatial import cKDTree

from cpo.errors import InputError


@dataclass(frozen=True)
class Clustering:
    """labels: (N,) cluster of each point, 0..K'-1; centres: (K', 3) mean positions;
    normals: (K', 3) mean normals (not normalized); sizes: (K',); iterations: rounds run."""

    labels: np.ndarray
    centres: np.ndarray
    normals: np.ndarray
    sizes: np.ndarray
    iterations: int

    @property
    def n_clusters(self) -> int:
        return len(self.centres)

    def members(self, k: int) -> np.ndarray:
        return np.flatnonzero(self.labels == k)


def fibonacci_sphere(n: int) -> np.ndarray:
    """(n, 3) nearly uniform unit vectors (the Fibonacci lattice)."""
    i = np.arange(n) + 0.5
    z = 1.0 - 2.0 * i / n
    r = np.sqrt(np.maximum(0.0, 1.0 - z * z))
    phi = i * math.pi * (3.0 - math.sqrt(5.0))
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)


def _voxel_downsample(points: np.ndarray, normals: np.ndarray, leaf: float) -> tuple[np.ndarray, np.ndarray]:
    """Mean position and normal per occupied cell of a grid with the given leaf size, cells
    in order of their first point (deterministic)."""
    cell = np.floor((points - points.min(axis=0)) / leaf).astype(np.int64)
    _, first, inverse = np.unique(cell, axis=0, return_index=True, return_inverse=True)
    inverse = inverse.ravel()
    order = np.argsort(first, kind="stable")
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    g = rank[inverse]
    cnt = np.bincount(g).astype(np.float64)
    pos = np.stack([np.bincount(g, weights=points[:, a]) for a in range(3)], axis=1) / cnt[:, None]
    nrm = np.stack([np.bincount(g, weights=normals[:, a]) for a in range(3)], axis=1) / cnt[:, None]
    return pos, nrm


def _seeds(points: np.ndarray, normals: np.ndarray, candidates: np.ndarray, k: int, leaf: float) -> np.ndarray:
    """Indices (into points) of up to k seeds chosen among ``candidates`` as in the module
    docstring."""
    if k <= 0 or len(candidates) == 0:
        return np.zeros(0, np.int64)
    cp, cn = points[candidates], normals[candidates]
    dpos, dnrm = _voxel_downsample(cp, cn, leaf)
    lattice = fibonacci_sphere(max(2 * k, 1))
    lengths = np.linalg.norm(dnrm, axis=1, keepdims=True)
    unit = np.divide(dnrm, lengths, out=np.zeros_like(dnrm), where=lengths > 0)
    bins = np.argmax(unit @ lattice.T, axis=1)
    _, first = np.unique(bins, return_index=True)
    first = np.sort(first)
    chosen = list(first[:k])
    if len(chosen) < k:
        rest = np.setdiff1d(np.arange(len(dpos)), chosen, assume_unique=False)
        need = k - len(chosen)
        if len(rest):
            step = max(len(rest) / need, 1.0)
            extra = rest[(np.arange(min(need, len(rest))) * step).astype(np.int64)]
            chosen += list(extra)
    seed_pos = dpos[np.asarray(chosen, dtype=np.int64)]
    sub = cKDTree(cp)
    _, nearest = sub.query(seed_pos)
    return np.unique(candidates[np.asarray(nearest, dtype=np.int64)])


@nb.njit(cache=True)
def _assign(points, normals, centres, cnormals, neigh_ptr, neigh_idx, inv_s, m, best_d, labels):
    """Each centre claims the points within S (given as neighbour lists) it is closer to."""
    for c in range(centres.shape[0]):
        for t in range(neigh_ptr[c], neigh_ptr[c + 1]):
            i = neigh_idx[t]
            ds = 0.0
            dn = 0.0
            for a in range(3):
                e = points[i, a] - centres[c, a]
                ds += e * e
                f = normals[i, a] - cnormals[c, a]
                dn += f * f
            d = (m * inv_s) ** 2 * ds + dn
            if d < best_d[i]:
                best_d[i] = d
                labels[i] = c


def slic_clusters(points, normals=None, k: int = 100, m: float = 1.0, max_iter: int = 20) -> Clustering:
    """Cluster points (N, 3) with normals (N, 3) into about k clusters. ``points`` may also be
    an open3d PointCloud (its normals are used)."""
    if normals is None and hasattr(points, "points"):
        pcd = points
        points = np.asarray(pcd.points)
        normals = np.asarray(pcd.normals) if pcd.has_normals() else np.zeros_like(points)
    pts = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3)
    nrm = np.ascontiguousarray(normals, dtype=np.float64).reshape(-1, 3)
    N = len(pts)
    if N == 0:
        raise InputError("cannot cluster an empty point set")
    if nrm.shape != pts.shape:
        raise InputError(f"expected one normal per point, got {nrm.shape} for {pts.shape}")
    if not (k >= 1):
        raise InputError(f"the number of clusters must be >= 1, got {k}")
    k = min(k, N)
    c_size = max(N // k, 1)
    S = max(c_size ** (1.0 / 3.0), 1e-9)
    tree = cKDTree(pts)
    labels = -np.ones(N, np.int64)
    best_d = np.full(N, np.inf)
    seeds = _seeds(pts, nrm, np.arange(N), k, S)
    centres, cnormals = pts[seeds].copy(), nrm[seeds].copy()
    prev_out = None
    rounds = 0
    for rounds in range(1, max_iter + 1):  # noqa: B007 - the count is reported
        labels[:] = -1
        best_d[:] = np.inf
        neigh = tree.query_ball_point(centres, r=S + 1e-9)
        ptr = np.zeros(len(neigh) + 1, np.int64)
        ptr[1:] = np.cumsum([len(x) for x in neigh])
        idx = np.concatenate([np.asarray(x, np.int64) for x in neigh]) if ptr[-1] else np.zeros(0, np.int64)
        _assign(pts, nrm, centres, cnormals, ptr, idx, 1.0 / S, float(m), best_d, labels)
        used = np.unique(labels[labels >= 0])
        remap = -np.ones(len(centres), np.int64)
        remap[used] = np.arange(len(used))
        labels = np.where(labels >= 0, remap[np.maximum(labels, 0)], -1)
        sizes = np.bincount(labels[labels >= 0], minlength=len(used)).astype(np.float64)
        assigned = labels >= 0
        centres = (
            np.stack(
                [np.bincount(labels[assigned], weights=pts[assigned, a], minlength=len(used)) for a in range(3)], axis=1
            )
            / sizes[:, None]
        )
        cnormals = (
            np.stack(
                [np.bincount(labels[assigned], weights=nrm[assigned, a], minlength=len(used)) for a in range(3)], axis=1
            )
            / sizes[:, None]
        )
        outliers = np.flatnonzero(~assigned)
        n_out = len(outliers)
        if prev_out is not None and abs(prev_out - n_out) < 0.1 * max(prev_out, 1):
            break
        prev_out = n_out
        n_new = n_out // c_size
        if n_new == 0:
            break
        new = _seeds(pts, nrm, outliers, n_new, S)
        if len(new) == 0:
            break
        centres = np.concatenate([centres, pts[new]])
        cnormals = np.concatenate([cnormals, nrm[new]])
    # leftovers: the spatially nearest centre
    left = np.flatnonzero(labels < 0)
    if len(left):
        _, near = cKDTree(centres).query(pts[left])
        labels[left] = near
    used = np.unique(labels)
    remap = -np.ones(len(centres), np.int64)
    remap[used] = np.arange(len(used))
    labels = remap[labels]
    sizes = np.bincount(labels, minlength=len(used))
    centres = np.stack([np.bincount(labels, weights=pts[:, a]) for a in range(3)], axis=1) / sizes[:, None]
    cnormals = np.stack([np.bincount(labels, weights=nrm[:, a]) for a in range(3)], axis=1) / sizes[:, None]
    return Clustering(labels, centres, cnormals, sizes, rounds)
