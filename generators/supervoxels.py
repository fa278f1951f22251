"""Supervoxels of point clouds: the thesis's Pub3 method (k-means with adaptive centroid
initialization on position, colour and normal), the same method as the thesis's camera
placement code ran it (the multiresolution solver's clustering), and SLIC-3D on positions
alone (a reference) -- one implementation, three variants.

Pub3 (Puligandla & Loncaric, IEEE Access 2022; the thesis's section 2.2 and Pub3 chapter):

* points p_i = (x, y, z, r, g, b, nx, ny, nz), K supervoxels asked for, a search radius S;
* seeds: voxelize the candidate points with side S (mean position, colour and normal per
  voxel), bin the voxels' normals on a Fibonacci spiral of b_n = 2K + 1 bins (bin d at polar
  angle asin(2d / b_n) + pi/2 and azimuth 2 pi mod(d, tau) / tau, tau the golden ratio,
  d = (1 - b_n)/2 .. (b_n - 1)/2), one voxel of each non-empty bin becomes a seed (chosen
  with the seed's generator), the remaining K - b'_n at equal intervals over the other voxels,
  each snapped to its nearest point;
* distance D^2 = d_n^2 + d_s^2 / n_s^2 + d_c^2 / n_c^2 with n_s = S and n_c = 256. The
  paper's text divides the squared distances by S and 256 themselves, not by their squares
  (``normalizers="as-written"`` runs that): with S in metres the whole search radius then
  weighs S <= 0.35 while a colour noise of 4 / 255 per channel alone weighs 0.375, so points
  follow the colour noise and the supervoxels fragment (compactness about 0.01 on cpo's
  scans, against the paper's own finding that Pub3 is the most compact). The default,
  ``"squared"``, is SLIC's convention (each distance relative to its normalizer);
* assignment: each point takes the centre within S (spatially) nearest in D; points with no
  centre within S are outliers;
* update: with c_size = N // K, centres with fewer than 0.1 c_size points are removed, the
  others re-estimated as means, and N_ol // c_size new seeds initialized among the
  unassigned points the same way, until (N_ol(t) - N_ol(t+1)) / N_ol(t) < 0.1 or no seed can
  be added; outliers stay unassigned (label -1).

The radius: ``radius`` in the cloud's units (a supervoxel resolution, as VCCS's seed
resolution) or, when not given, S = sqrt(A / K) with A the cloud's surface area estimated
from each point's 8 nearest neighbours (sum of pi d_8^2 / 8) -- the grid interval of SLIC
for a surface. (The thesis's camera-placement use, on voxel-index coordinates, takes
S = cbrt(N // K); that is the ``thesis-cpo`` variant.)

``thesis-cpo`` is the clustering exactly as the thesis's code ran it for camera positions
(spec section 10): no colour, D^2 = (m d_s / S)^2 + d_n^2 with m = 1, S = cbrt(N // K),
2K bins on a Fibonacci sphere lattice, the first voxel of each non-empty bin, only empty
clusters dropped, the stop test on the absolute change of the outlier count, at most
``max_iter`` rounds, and leftover points given to the spatially nearest centre (every
point labelled). ``slic3d`` is plain SLIC on positions: seeds on a regular grid of step S,
D = d_s within 2 S, ``max_iter`` rounds (10 by default), no re-seeding, leftovers to the
nearest centre.

Assignment is a compiled (numba) pass over points in parallel with centres hashed in cells
of side S (each point looks at 27 cells); a point's centre is the first of the nearest in
centre order, so the result does not depend on the thread count.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba as nb
import numpy as np
from scipy.spatial import cKDTree

from cpo.core.errors import InputError
from cpo.core.memory import check_memory, memory_budget

VARIANTS = ("pub3", "thesis-cpo", "slic3d")
NORMALIZERS = ("squared", "as-written")
N_C = 256.0  # the paper's colour normalizer
MIN_FRACTION = 0.1  # Pub3: centres with fewer than this share of N / K points are removed
AREA_NEIGHBOURS = 8  # the surface-area estimate's neighbours per point
BYTES_PER_POINT = 400  # working memory: the arrays, the KD-tree and its 9-neighbour query


@dataclass(frozen=True)
class Supervoxels:
    """labels: (N,) supervoxel of each point, 0..K'-1, -1 for outliers (Pub3 keeps them
    unassigned); centres: (K', 3) mean positions; normals: (K', 3) mean normals (not
    normalized); colors: (K', 3) mean colours (zeros without colour); sizes: (K',) points per
    supervoxel; radius: the search radius S used; k: the count asked for; iterations: rounds
    run; variant: "pub3", "thesis-cpo" or "slic3d"; history: one dict per round -- centres
    (assigned to), removed (too small or empty), outliers (after the removal), added (new
    seeds) -- and c_size = N // K."""

    labels: np.ndarray
    centres: np.ndarray
    normals: np.ndarray
    colors: np.ndarray
    sizes: np.ndarray
    radius: float
    k: int
    iterations: int
    variant: str
    history: tuple = ()
    c_size: int = 0

    @property
    def n_clusters(self) -> int:
        return len(self.centres)

    @property
    def n_outliers(self) -> int:
        return int((self.labels < 0).sum())

    def members(self, c: int) -> np.ndarray:
        """(m,) indices of the points of supervoxel c."""
        return np.flatnonzero(self.labels == c)


def fibonacci_sphere(n: int) -> np.ndarray:
    """(n, 3) nearly uniform unit vectors (the Fibonacci lattice the thesis's code binned on)."""
    i = np.arange(n) + 0.5
    z = 1.0 - 2.0 * i / n
    r = np.sqrt(np.maximum(0.0, 1.0 - z * z))
    phi = i * math.pi * (3.0 - math.sqrt(5.0))
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)


def fibonacci_spiral(b: int) -> np.ndarray:
    """(b, 3) bin directions of Pub3's Fibonacci spiral, b odd: bin d = (1-b)/2 .. (b-1)/2 at
    polar angle asin(2d/b) + pi/2 and azimuth 2 pi mod(d, tau) / tau."""
    if b < 1 or b % 2 == 0:
        raise InputError(f"the Fibonacci spiral needs an odd number of bins >= 1, got {b}")
    tau = (1.0 + math.sqrt(5.0)) / 2.0
    d = np.arange(b, dtype=np.float64) - (b - 1) / 2.0
    theta = np.arcsin(2.0 * d / b) + math.pi / 2.0
    phi = 2.0 * math.pi * np.mod(d, tau) / tau
    return np.stack([np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)], axis=1)


def surface_area(points: np.ndarray) -> float:
    """The surface area of a point cloud (N, 3), sum over points of pi d_8^2 / 8 with d_8 the
    distance to the 8th nearest neighbour (for a uniformly sampled surface of density rho
    that disk holds 8 points, so each term is 1 / rho)."""
    n = len(points)
    if n < 2:
        return 0.0
    k = min(AREA_NEIGHBOURS, n - 1)
    d, _ = cKDTree(points).query(points, k=k + 1, workers=-1)
    return float(np.sum(math.pi * d[:, k] ** 2 / k))


# ---------------------------------------------------------------------------------------- #
# compiled assignment


@nb.njit(cache=True)
def _cell_keys(xyz, origin, inv, dims):
    n = xyz.shape[0]
    keys = np.empty(n, np.int64)
    for i in range(n):
        a = np.int64(math.floor((xyz[i, 0] - origin[0]) * inv))
        b = np.int64(math.floor((xyz[i, 1] - origin[1]) * inv))
        c = np.int64(math.floor((xyz[i, 2] - origin[2]) * inv))
        keys[i] = (a * dims[1] + b) * dims[2] + c
    return keys


@nb.njit(parallel=True, cache=True)
def _assign(pts, nrm, col, centres, cnrm, ccol, r2, w_s, w_n, w_c, origin, inv, dims, ckeys, corder, labels, best):
    """Each point's centre: among the centres within sqrt(r2) spatially (hashed in cells of
    side 1/inv, sorted keys ``ckeys`` with the centres' indices ``corder``), the one with the
    smallest w_s d_s^2 + w_n d_n^2 + w_c d_c^2, the lowest index on ties."""
    n = pts.shape[0]
    nc = col.shape[1]
    for i in nb.prange(n):
        a0 = np.int64(math.floor((pts[i, 0] - origin[0]) * inv))
        b0 = np.int64(math.floor((pts[i, 1] - origin[1]) * inv))
        c0 = np.int64(math.floor((pts[i, 2] - origin[2]) * inv))
        lab = -1
        bd = np.inf
        for da in range(-1, 2):
            for db in range(-1, 2):
                for dc in range(-1, 2):
                    a = a0 + da
                    b = b0 + db
                    c = c0 + dc
                    if a < 0 or b < 0 or c < 0 or a >= dims[0] or b >= dims[1] or c >= dims[2]:
                        continue
                    key = (a * dims[1] + b) * dims[2] + c
                    lo = np.searchsorted(ckeys, key)
                    while lo < ckeys.shape[0] and ckeys[lo] == key:
                        j = corder[lo]
                        lo += 1
                        ds = 0.0
                        dn = 0.0
                        for t in range(3):
                            e = pts[i, t] - centres[j, t]
                            ds += e * e
                            f = nrm[i, t] - cnrm[j, t]
                            dn += f * f
                        if ds > r2:
                            continue
                        dcol = 0.0
                        for t in range(nc):
                            g = col[i, t] - ccol[j, t]
                            dcol += g * g
                        d = w_s * ds + w_n * dn + w_c * dcol
                        if d < bd or (d == bd and j < lab):
                            bd = d
                            lab = j
        labels[i] = lab
        best[i] = bd


class _Grid:
    """The hash of a cloud's bounding box in cells of side ``cell`` (padded by one cell)."""

    def __init__(self, pts: np.ndarray, cell: float):
        self.cell = cell
        self.inv = 1.0 / cell
        self.origin = pts.min(axis=0) - cell
        span = pts.max(axis=0) - self.origin + cell
        self.dims = np.maximum(np.ceil(span * self.inv).astype(np.int64) + 1, 1)
        if float(np.prod(self.dims.astype(np.float64))) > 2.0**62:
            raise InputError(f"the cloud spans {span.max():.3g} units: too large for cells of {cell:.3g}")

    def order(self, xyz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        keys = _cell_keys(np.ascontiguousarray(xyz), self.origin, self.inv, self.dims)
        order = np.argsort(keys, kind="stable")
        return keys[order], order.astype(np.int64)


# ---------------------------------------------------------------------------------------- #
# seeds


def _voxel_means(points: np.ndarray, normals: np.ndarray, leaf: float) -> tuple[np.ndarray, np.ndarray]:
    """Mean position (V, 3) and normal (V, 3) per occupied cell of a grid with the given
    leaf, cells in order of their first point (deterministic)."""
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


def _seeds(
    points: np.ndarray,
    normals: np.ndarray,
    candidates: np.ndarray,
    k: int,
    leaf: float,
    variant: str,
    rng: np.random.Generator | None,
) -> np.ndarray:
    """(k',) indices into ``points`` of up to k seeds among ``candidates`` (module docstring)."""
    if k <= 0 or len(candidates) == 0:
        return np.zeros(0, np.int64)
    cp = points[candidates]
    dpos, dnrm = _voxel_means(cp, normals[candidates], leaf)
    lengths = np.linalg.norm(dnrm, axis=1, keepdims=True)
    unit = np.divide(dnrm, lengths, out=np.zeros_like(dnrm), where=lengths > 0)
    if variant == "thesis-cpo":
        lattice = fibonacci_sphere(max(2 * k, 1))
        bins = np.argmax(unit @ lattice.T, axis=1)
        _, first = np.unique(bins, return_index=True)
        first = np.sort(first)
    else:
        lattice = fibonacci_spiral(2 * k + 1)
        _, bins = cKDTree(lattice).query(unit)  # nearest direction = largest dot product
        key = rng.random(len(bins)) if rng is not None else np.arange(len(bins), dtype=np.float64)
        order = np.lexsort((key, bins))  # by bin, then by the random key
        starts = np.flatnonzero(np.r_[True, bins[order][1:] != bins[order][:-1]])
        first = np.sort(order[starts])
    chosen = first[:k]
    if len(chosen) < k:
        rest = np.setdiff1d(np.arange(len(dpos)), chosen)
        need = k - len(chosen)
        if len(rest):
            step = max(len(rest) / need, 1.0)
            extra = rest[(np.arange(min(need, len(rest))) * step).astype(np.int64)]
            chosen = np.concatenate([chosen, extra])
    _, nearest = cKDTree(cp).query(dpos[np.asarray(chosen, dtype=np.int64)])
    return np.unique(candidates[np.asarray(nearest, dtype=np.int64)])


def _grid_seeds(points: np.ndarray, step: float) -> np.ndarray:
    """SLIC-3D seeds: the point nearest to the centre of each occupied cell of side ``step``."""
    cell = np.floor((points - points.min(axis=0)) / step).astype(np.int64)
    cells = np.unique(cell, axis=0)
    centre = points.min(axis=0) + (cells + 0.5) * step
    _, nearest = cKDTree(points).query(centre)
    return np.unique(np.asarray(nearest, dtype=np.int64))


# ---------------------------------------------------------------------------------------- #
# the method


def _as_array(x, name: str, n: int | None) -> np.ndarray:
    try:
        a = np.ascontiguousarray(x, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise InputError(f"{name}: expected an (N, 3) array of numbers, got {type(x).__name__}") from e
    if a.ndim != 2 or a.shape[1] != 3:
        raise InputError(f"{name}: expected an (N, 3) array, got shape {a.shape}")
    if n is not None and len(a) != n:
        raise InputError(f"{name}: expected one row per point ({n}), got {len(a)}")
    if not np.isfinite(a).all():
        raise InputError(f"{name}: expected finite numbers, got {int((~np.isfinite(a)).sum())} NaN or infinite")
    return a


def supervoxels(
    points,
    colors=None,
    normals=None,
    k: int = 100,
    *,
    variant: str = "pub3",
    radius: float | None = None,
    seed: int | None = 0,
    m: float = 1.0,
    max_iter: int | None = None,
    normalizers: str = "squared",
) -> Supervoxels:
    """Supervoxels of a point cloud (the module docstring has the rules).

    points: (N, 3), or an open3d PointCloud (its colours, in 0..1, and normals are used);
    colors: (N, 3) RGB in 0..255 or None (Pub3 without colour); normals: (N, 3) or None
    (estimated with open3d from 30 neighbours, oriented towards the origin -- the sensor of a
    single-view scan); k: supervoxels asked for; radius: S in the cloud's units (default:
    from N and k, see the module docstring); seed: picks the seed voxel of each bin (Pub3;
    None: the first); m: the thesis variant's spatial weight; max_iter: most rounds (default
    20, SLIC-3D 10); normalizers: Pub3's distance, "squared" (default) or "as-written"
    (module docstring).
    """
    pts, nrm, col, k = _inputs(points, colors, normals, k, variant, radius, normalizers)
    n = len(pts)
    S, (w_s, w_n, w_c), c_size = _scale(pts, k, variant, radius, m, normalizers)
    if max_iter is None:
        max_iter = 10 if variant == "slic3d" else 20
    reach = 2.0 * S if variant == "slic3d" else S + (1e-9 if variant == "thesis-cpo" else 0.0)
    grid = _Grid(pts, reach)
    rng = np.random.default_rng(seed) if (variant == "pub3" and seed is not None) else None
    if variant == "slic3d":
        seeds = _grid_seeds(pts, S)
    else:
        seeds = _seeds(pts, nrm, np.arange(n), k, S, variant, rng)
    centres, cnrm, ccol = pts[seeds].copy(), nrm[seeds].copy(), col[seeds].copy()
    labels = -np.ones(n, np.int64)
    best = np.empty(n)
    prev_out = None
    rounds = 0
    history = []
    for rounds in range(1, max_iter + 1):  # noqa: B007 - the count is reported
        ckeys, corder = grid.order(centres)
        _assign(
            pts, nrm, col, centres, cnrm, ccol, reach * reach, w_s, w_n, w_c,
            grid.origin, grid.inv, grid.dims, ckeys, corder, labels, best,
        )  # fmt: skip
        counts = np.bincount(labels[labels >= 0], minlength=len(centres))
        keep = counts >= (MIN_FRACTION * c_size if variant == "pub3" else 1)
        remap = -np.ones(len(centres), np.int64)
        remap[keep] = np.arange(int(keep.sum()))
        labels = np.where(labels >= 0, remap[np.maximum(labels, 0)], -1)
        centres, cnrm, ccol = _means(labels, int(keep.sum()), pts, nrm, col)
        outliers = np.flatnonzero(labels < 0)
        n_out = len(outliers)
        history.append({"centres": len(keep), "removed": int((~keep).sum()), "outliers": n_out, "added": 0})
        if variant == "slic3d":
            continue
        if prev_out is not None:
            change = (prev_out - n_out) if variant == "pub3" else abs(prev_out - n_out)
            if change < 0.1 * max(prev_out, 1):
                break
        prev_out = n_out
        n_new = n_out // c_size
        if n_new == 0:
            break
        new = _seeds(pts, nrm, outliers, n_new, S, variant, rng)
        if len(new) == 0:
            break
        history[-1]["added"] = len(new)
        centres = np.concatenate([centres, pts[new]])
        cnrm = np.concatenate([cnrm, nrm[new]])
        ccol = np.concatenate([ccol, col[new]])
    labels, centres, cnrm, ccol, sizes = _final(labels, centres, pts, nrm, col, variant)
    return Supervoxels(labels, centres, cnrm, ccol, sizes, float(S), k, rounds, variant, tuple(history), c_size)


def _final(labels: np.ndarray, centres: np.ndarray, pts, nrm, col, variant: str):
    """The last labelling: (other than Pub3) the leftovers to the spatially nearest centre,
    the used labels numbered 0.., and each supervoxel's means and size."""
    if variant != "pub3":  # every point labelled: leftovers to the spatially nearest centre
        left = np.flatnonzero(labels < 0)
        if len(left) and len(centres):
            _, near = cKDTree(centres).query(pts[left])
            labels[left] = near
    used = np.unique(labels[labels >= 0])
    remap = -np.ones(max(len(centres), 1), np.int64)
    remap[used] = np.arange(len(used))
    labels = np.where(labels >= 0, remap[np.maximum(labels, 0)], -1)
    centres, cnrm, ccol = _means(labels, len(used), pts, nrm, col)
    sizes = np.bincount(labels[labels >= 0], minlength=len(used))
    if col.shape[1] == 0:
        ccol = np.zeros((len(used), 3))
    return labels, centres, cnrm, ccol, sizes


def _inputs(points, colors, normals, k, variant: str, radius, normalizers: str):
    """The checked inputs of :func:`supervoxels`: (N, 3) points, (N, 3) normals (given, or
    estimated; zeros for SLIC-3D), (N, 3) or (N, 0) colours, and k capped at N."""
    if variant not in VARIANTS:
        raise InputError(f"supervoxel variant: expected one of {', '.join(VARIANTS)}, got {variant!r}")
    if normalizers not in NORMALIZERS:
        raise InputError(f"normalizers: expected one of {', '.join(NORMALIZERS)}, got {normalizers!r}")
    if hasattr(points, "points") and normals is None and colors is None:
        pcd = points
        points = np.asarray(pcd.points)
        normals = np.asarray(pcd.normals) if pcd.has_normals() else None
        colors = np.asarray(pcd.colors) * 255.0 if pcd.has_colors() else None
    pts = _as_array(points, "points", None)
    n = len(pts)
    if n == 0:
        raise InputError("cannot make supervoxels of an empty point set")
    check_memory(
        n * BYTES_PER_POINT, f"supervoxels of {n:,} points", f"{BYTES_PER_POINT} B per point", memory_budget(),
        "give fewer points (downsample the cloud) or raise --max-memory",
    )  # fmt: skip
    if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or k < 1:
        raise InputError(f"the number of supervoxels must be an integer >= 1, got {k!r}")
    if radius is not None and not (isinstance(radius, (int, float)) and math.isfinite(radius) and radius > 0):
        raise InputError(f"radius: expected a finite number > 0, got {radius!r}")
    if variant == "thesis-cpo":
        if normals is None:
            raise InputError("the thesis-cpo variant needs normals (the candidate positions' own)")
        colors = None
    if normals is not None:
        nrm = _as_array(normals, "normals", n)
    else:  # SLIC-3D does not use them
        nrm = np.zeros((n, 3)) if variant == "slic3d" else estimate_normals(pts)
    col = _as_array(colors, "colors", n) if colors is not None else np.zeros((n, 0))
    if col.shape[1] and (col.min() < 0 or col.max() > 255):
        raise InputError(f"colors: expected RGB values in 0..255, got {col.min():.3g}..{col.max():.3g}")
    return pts, nrm, col, int(min(k, n))


def _scale(pts: np.ndarray, k: int, variant: str, radius, m: float, normalizers: str):
    """(S, the distance's weights (spatial, normal, colour), the points per supervoxel)."""
    n = len(pts)
    c_size = max(n // k, 1)
    if variant == "thesis-cpo":
        S = max(c_size ** (1.0 / 3.0), 1e-9) if radius is None else float(radius)
        w_s, w_n, w_c = (float(m) * (1.0 / S)) ** 2, 1.0, 0.0  # as the thesis code: (m * (1 / S))^2
    else:
        S = float(radius) if radius is not None else math.sqrt(max(surface_area(pts), 1e-300) / k)
        if variant == "pub3":
            literal = normalizers == "as-written"
            w_s, w_n, w_c = (1.0 / S, 1.0, 1.0 / N_C) if literal else (1.0 / S**2, 1.0, 1.0 / N_C**2)
        else:
            w_s, w_n, w_c = 1.0, 0.0, 0.0
    return S, (w_s, w_n, w_c), c_size


def _means(labels: np.ndarray, k: int, *arrays: np.ndarray) -> list[np.ndarray]:
    """Per-label means (k, c) of each (N, c) array over the labelled points."""
    on = labels >= 0
    lab = labels[on]
    cnt = np.bincount(lab, minlength=k).astype(np.float64)
    out = []
    for a in arrays:
        sub = a[on]
        cols = [np.bincount(lab, weights=sub[:, j], minlength=k) for j in range(a.shape[1])]
        s = np.stack(cols, axis=1) if cols else np.zeros((k, 0))
        out.append(s / np.maximum(cnt, 1.0)[:, None])
    return out


def estimate_normals(points: np.ndarray, neighbours: int = 30) -> np.ndarray:
    """(N, 3) unit normals from the ``neighbours`` nearest points (open3d), oriented towards
    the origin (the sensor of a single-view scan in its own frame)."""
    import open3d as o3d

    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.asarray(points, dtype=np.float64)))
    pcd.estimate_normals(o3d.geometry.KDTreeSearchParamKNN(knn=int(neighbours)))
    pcd.orient_normals_towards_camera_location(np.zeros(3))
    return np.asarray(pcd.normals).copy()
