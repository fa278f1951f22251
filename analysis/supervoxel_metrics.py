"""The four supervoxel metrics of Pub3 on 2-D label images, and their 3-D versions for
unorganized point clouds.

2-D (the paper's definitions, on (H, W) label images; pixels where ``valid`` is False -- no
depth return -- belong to no segment and are left out of N and of every neighbourhood):

* a pixel is a **boundary pixel** of a labelling when one of its 4 neighbours (valid) has
  another label, so boundaries are two pixels wide;
* **boundary recall** R = TP / (TP + FN): the share of ground-truth boundary pixels with a
  supervoxel boundary pixel within eps = 2 px (the (2 eps + 1)^2 square around it);
* **undersegmentation error** UE = (1 / N) sum_S sum_{P : P n S != 0} min(|P n S|, |P - S|),
  S the ground-truth segments, P the supervoxels, N the valid pixels;
* **compactness** C = sum_P Q_P |P| / N with Q_P = 4 pi A_P / L_P^2, A_P the pixels of P and
  L_P its perimeter: the pixel edges between P and anything else (another label, a pixel
  without depth, the image border) -- a square has Q = pi / 4, a one-pixel line about 0;
* **contour density** CD = |B| / (2 N), B the supervoxel boundary pixels.

Unassigned points (label -1: Pub3's outliers, VCCS's points without a supervoxel) are kept
as one segment of their own, so they count against every metric as any segment would.

3-D (on (N, 3) points with labels; definitions chosen by cpo, documented here): the graph is
each point's 8 nearest neighbours within 3 h, h the median nearest-neighbour distance; a
boundary point has a neighbour with another label; R counts ground-truth boundary points
with a supervoxel boundary point within eps = 2 h; UE is the formula above over points; CD =
|B| / (2 N); compactness replaces the isoperimetric quotient by the ratio of the
supervoxel's area (its points' share of the cloud's area, sum of pi d_8^2 / 8) to the area
of the disk with the same second moment about its centroid, A_P / (2 pi mean |p - c|^2): 1
for a disk, 0.955 for a square, 0.45 for a 1 x 4 rectangle, capped at 1 (supervoxels of
one or two points would otherwise exceed it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage
from scipy.spatial import cKDTree

from cpo.core.errors import InputError

EPS_PX = 2
NEIGHBOURS_3D = 8


def _check(gt: np.ndarray | None, sv: np.ndarray, valid: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    sv = np.asarray(sv)
    if sv.ndim != 2:
        raise InputError(f"expected an (H, W) label image, got shape {sv.shape}")
    if gt is not None and np.shape(gt) != sv.shape:
        raise InputError(f"label images differ in shape: {np.shape(gt)} and {sv.shape}")
    v = np.ones(sv.shape, bool) if valid is None else np.asarray(valid, bool)
    if v.shape != sv.shape:
        raise InputError(f"the valid mask has shape {v.shape}, the labels {sv.shape}")
    if not v.any():
        raise InputError("no valid pixel to evaluate")
    return sv.astype(np.int64), v


def boundary_map(labels: np.ndarray, valid: np.ndarray | None = None) -> np.ndarray:
    """(H, W) bool: valid pixels with a valid 4-neighbour of another label."""
    lab, v = _check(None, labels, valid)
    b = np.zeros(lab.shape, bool)
    for a, c in (((slice(None), slice(1, None)), (slice(None), slice(None, -1))),
                 ((slice(1, None), slice(None)), (slice(None, -1), slice(None)))):  # fmt: skip
        diff = (lab[a] != lab[c]) & v[a] & v[c]
        b[a] |= diff
        b[c] |= diff
    return b


def boundary_recall(gt: np.ndarray, sv: np.ndarray, valid: np.ndarray | None = None, eps: int = EPS_PX) -> float:
    """Share of ground-truth boundary pixels with a supervoxel boundary pixel within eps
    (1.0 when the ground truth has no boundary)."""
    sv, v = _check(gt, sv, valid)
    g = boundary_map(gt, v)
    if not g.any():
        return 1.0
    near = ndimage.binary_dilation(boundary_map(sv, v), structure=np.ones((2 * eps + 1, 2 * eps + 1), bool))
    return float((g & near).sum() / g.sum())


def _overlaps(gt: np.ndarray, sv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For every (segment, supervoxel) pair that overlaps: the overlap count, and that
    supervoxel's size."""
    _, g = np.unique(gt, return_inverse=True)
    _, s = np.unique(sv, return_inverse=True)
    g, s = g.ravel(), s.ravel()
    pair = g.astype(np.int64) * (s.max() + 1) + s
    keys, inter = np.unique(pair, return_counts=True)
    size = np.bincount(s)
    return inter, size[keys % (s.max() + 1)]


def undersegmentation_error(gt: np.ndarray, sv: np.ndarray, valid: np.ndarray | None = None) -> float:
    """UE = (1/N) sum over segments and overlapping supervoxels of min(inside, outside)."""
    sv, v = _check(gt, sv, valid)
    return _ue(np.asarray(gt)[v], sv[v])


def _ue(gt: np.ndarray, sv: np.ndarray) -> float:
    inter, size = _overlaps(gt, sv)
    return float(np.minimum(inter, size - inter).sum() / len(gt))


def compactness(sv: np.ndarray, valid: np.ndarray | None = None) -> float:
    """C = sum_P Q_P |P| / N, Q_P = 4 pi A_P / L_P^2 with L_P the pixel edges on P's border."""
    lab, v = _check(None, sv, valid)
    _, idx = np.unique(lab[v], return_inverse=True)
    full = np.full(lab.shape, -1, np.int64)
    full[v] = idx.ravel()
    k = int(idx.max()) + 1
    area = np.bincount(idx.ravel(), minlength=k).astype(np.float64)
    per = np.zeros(k)
    pad = np.pad(full, 1, constant_values=-1)
    centre = pad[1:-1, 1:-1]
    for shifted in (pad[:-2, 1:-1], pad[2:, 1:-1], pad[1:-1, :-2], pad[1:-1, 2:]):
        edge = (centre >= 0) & (shifted != centre)
        per += np.bincount(centre[edge], minlength=k)
    q = 4.0 * math.pi * area / np.maximum(per, 1.0) ** 2
    return float((q * area).sum() / area.sum())


def contour_density(sv: np.ndarray, valid: np.ndarray | None = None) -> float:
    """CD = |B| / (2 N), B the supervoxel boundary pixels, N the valid pixels."""
    lab, v = _check(None, sv, valid)
    return float(boundary_map(lab, v).sum() / (2.0 * v.sum()))


def metrics_2d(gt: np.ndarray, sv: np.ndarray, valid: np.ndarray | None = None, eps: int = EPS_PX) -> dict:
    """The four metrics and the number of supervoxels, as a dict (recall, ue, compactness,
    contour_density, supervoxels)."""
    sv, v = _check(gt, sv, valid)
    return {
        "recall": boundary_recall(gt, sv, v, eps),
        "ue": undersegmentation_error(gt, sv, v),
        "compactness": compactness(sv, v),
        "contour_density": contour_density(sv, v),
        "supervoxels": len(np.unique(sv[v][sv[v] >= 0])),
    }


# ---------------------------------------------------------------------------------------- #
# 3-D


@dataclass(frozen=True)
class CloudGraph:
    """The 3-D metrics' neighbourhood of a cloud: points (N, 3), neighbours (N, 8) indices,
    near (N, 8) whether each is within 3 h, area (N,) each point's share of the surface
    area, h the median nearest-neighbour distance. Build once per cloud with :func:`graph`."""

    points: np.ndarray
    neighbours: np.ndarray
    near: np.ndarray
    area: np.ndarray
    h: float


def graph(points: np.ndarray) -> CloudGraph:
    """The :class:`CloudGraph` of points (N, 3), N > 8."""
    pts = np.asarray(points, np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) < NEIGHBOURS_3D + 1:
        raise InputError(f"expected (N, 3) points with N > {NEIGHBOURS_3D}, got shape {pts.shape}")
    d, nb = cKDTree(pts).query(pts, k=NEIGHBOURS_3D + 1, workers=-1)
    h = float(np.median(d[:, 1]))
    area = math.pi * d[:, NEIGHBOURS_3D] ** 2 / NEIGHBOURS_3D
    return CloudGraph(pts, nb[:, 1:], d[:, 1:] <= 3.0 * h, area, h)


def metrics_3d(points, gt: np.ndarray, sv: np.ndarray, eps: float | None = None) -> dict:
    """The 3-D versions (module docstring) on points (N, 3) -- or their :class:`CloudGraph`
    -- with ground-truth labels (N,) and supervoxel labels (N,); eps in the cloud's units
    (default 2 h)."""
    g = points if isinstance(points, CloudGraph) else graph(points)
    pts, nb, near = g.points, g.neighbours, g.near
    gt, sv = np.asarray(gt), np.asarray(sv)
    if gt.shape != (len(pts),) or sv.shape != (len(pts),):
        raise InputError(f"expected one label per point ({len(pts)}), got {gt.shape} and {sv.shape}")

    def boundary(lab):
        return np.any((lab[nb] != lab[:, None]) & near, axis=1)

    bg, bs = boundary(gt), boundary(sv)
    eps = 2.0 * g.h if eps is None else float(eps)
    if bg.any() and bs.any():
        dist, _ = cKDTree(pts[bs]).query(pts[bg], distance_upper_bound=eps * (1 + 1e-9))
        recall = float(np.isfinite(dist).mean())
    else:
        recall = 1.0 if not bg.any() else 0.0
    _, s = np.unique(sv, return_inverse=True)
    s = s.ravel()
    k = int(s.max()) + 1
    cnt = np.bincount(s, minlength=k).astype(np.float64)
    cen = np.stack([np.bincount(s, weights=pts[:, a], minlength=k) for a in range(3)], axis=1) / cnt[:, None]
    second = np.bincount(s, weights=((pts - cen[s]) ** 2).sum(axis=1), minlength=k) / cnt
    a_p = np.bincount(s, weights=g.area, minlength=k)
    q = np.where(second > 0, a_p / (2.0 * math.pi * np.maximum(second, 1e-300)), 0.0)
    return {
        "recall": recall,
        "ue": _ue(gt, sv),
        "compactness": float((np.minimum(q, 1.0) * cnt).sum() / cnt.sum()),
        "contour_density": float(bs.sum() / (2.0 * len(pts))),
        "supervoxels": len(np.unique(sv[sv >= 0])),
        "h": g.h,
    }
