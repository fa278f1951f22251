"""The thesis's world grid: placement, the candidate shell with Sobel normals, and the
bowl of control points (spec sections 2, 3 and 6).

Grids are boolean arrays indexed [z, y, x]; coordinates are (x, y, z) voxel indices with y up.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from cpo.core.errors import InputError

from .mesh_io import voxel_surface_mesh

WORLD_XZ = {32: 120, 64: 240, 128: 480, 256: 960}
BOWL_RADII = {32: (48, 36), 64: (96, 72), 128: (192, 144), 256: (384, 288)}  # (top a1, ground a2)
SUBSAMPLE = {32: 20, 64: 20, 128: 100, 256: 250}
FRUSTUM = {32: (54, 36, 27), 64: (132, 88, 66), 128: (278, 184, 138), 256: (568, 376, 282)}  # z_f, hFar, vFar


@dataclass(frozen=True)
class World:
    """The model placed in the thesis world.

    occupied, dilated: [z, y, x] bool arrays of the world (dilated = 26-neighbour dilation);
    translation: (tx, 0, tz) added to the model's indices; centre: (cx, cz) of the world."""

    occupied: np.ndarray
    dilated: np.ndarray
    translation: tuple[int, int, int]
    centre: tuple[int, int]

    @property
    def dims_xyz(self) -> tuple[int, int, int]:
        nz, ny, nx = self.occupied.shape
        return nx, ny, nz


def size_class(occupancy: np.ndarray) -> int:
    """The thesis size (32/64/128/256) of a cubic model grid."""
    nz, ny, nx = occupancy.shape
    if not (nx == ny == nz) or nx not in WORLD_XZ:
        raise InputError(
            f"the thesis profile needs a cubic grid of size 32, 64, 128 or 256, got {nx}x{ny}x{nz} "
            "(voxelize a mesh with --size, or use the physical profile)"
        )
    return nx


def place_in_world(occupancy: np.ndarray, world_xz: int, y_margin: int = 3, world_y: int | None = None) -> World:
    """Put a model grid into the thesis world (spec section 2).

    The world is world_xz x (ymax + y_margin, or world_y) x world_xz; the model is shifted in x and z
    by centre - (max - min) // 2, the extents being taken over indices < dim - 1 as the
    original program did; y is not shifted (the ground is y = 0).
    """
    z, y, x = np.nonzero(occupancy)
    if len(x) == 0:
        raise InputError("the voxel grid is empty")
    nz, ny, nx = occupancy.shape
    centre = world_xz // 2

    def half_extent(a: np.ndarray, dim: int) -> int:
        a = a[a < dim - 1]
        if len(a) == 0:
            return 0
        return int(a.max() - a.min()) // 2

    tx = centre - half_extent(x, nx)
    tz = centre - half_extent(z, nz)
    wy = int(y.max()) + y_margin if world_y is None else int(world_y)
    if y.max() >= wy:
        raise InputError(f"the model is {int(y.max()) + 1} voxels tall but the world only {wy}")
    if tx < 0 or tz < 0 or x.max() + tx >= world_xz or z.max() + tz >= world_xz:
        raise InputError(f"the model ({nx}x{ny}x{nz}) does not fit a {world_xz}-wide world")
    occ = np.zeros((world_xz, wy, world_xz), dtype=bool)
    occ[z + tz, y, x + tx] = True
    dil = ndimage.binary_dilation(occ, structure=np.ones((3, 3, 3), bool))
    return World(occ, dil, (int(tx), 0, int(tz)), (centre, centre))


def sobel_kernels() -> list[np.ndarray]:
    d = np.array([-1, 0, 1])
    s = np.array([[1, 3, 1], [3, 6, 3], [1, 3, 1]])
    ks = []
    for axis in range(3):  # array axes of a [z, y, x] grid
        k = np.zeros((3, 3, 3), dtype=np.int32)
        for idx in np.ndindex(3, 3, 3):
            others = [idx[a] for a in range(3) if a != axis]
            k[idx] = d[idx[axis]] * s[others[0], others[1]]
        ks.append(k)
    return ks  # derivative along z, y, x


def shell_normals(world: World) -> tuple[np.ndarray, np.ndarray, dict]:
    """Candidate positions and their primary directions (spec section 3).

    Returns positions (N, 3) float64 (x, y, z) in scan order z, y, x; directions (N, 3),
    n = -Sobel(dilated * 9) with each component rescaled linearly to [-1, 1] (not
    normalized); and counts {n_boundary, n_dropped_vertical}.
    """
    occ, dil = world.occupied, world.dilated
    boundary = dil & ~occ
    zs, _ys, xs = np.nonzero(dil)
    # crop to the dilated volume plus a margin of 2 (results identical to the full world,
    # whose zero-flux boundary only matters at y = 0, which the crop keeps)
    z0, z1 = max(zs.min() - 2, 0), min(zs.max() + 3, dil.shape[0])
    y0, y1 = 0, dil.shape[1]
    x0, x1 = max(xs.min() - 2, 0), min(xs.max() + 3, dil.shape[2])
    sub = dil[z0:z1, y0:y1, x0:x1].astype(np.int32) * 9
    grads = [ndimage.correlate(sub, k, mode="nearest") for k in sobel_kernels()]  # gz, gy, gx
    bz, by, bx = np.nonzero(boundary[z0:z1, y0:y1, x0:x1])
    g = np.stack([grads[2][bz, by, bx], grads[1][bz, by, bx], grads[0][bz, by, bx]], axis=1).astype(np.float64)
    # rescale each component linearly from its range over the volume to [-1, 1]
    n = np.empty_like(g)
    for a, grad in enumerate((grads[2], grads[1], grads[0])):
        lo, hi = float(grad.min()), float(grad.max())
        if hi > lo:
            n[:, a] = -(2.0 * (g[:, a] - lo) / (hi - lo) - 1.0)
        else:
            n[:, a] = 0.0
    n[n == 0] = 0.0  # no negative zeros
    vertical = (n[:, 0] == 0) & (n[:, 2] == 0) & (np.abs(n[:, 1]) == 1)
    pos = np.stack([bx + x0, by + y0, bz + z0], axis=1).astype(np.float64)
    counts = {"n_boundary": len(pos), "n_dropped_vertical": int(vertical.sum())}
    return pos[~vertical], n[~vertical], counts


def bowl_points(
    dilated: np.ndarray,
    centre_xz: tuple[float, float],
    top_radius: float,
    ground_radius: float,
    height: int,
    float32: bool = False,
) -> np.ndarray:
    """All bowl control points in scan order z, y, x (spec section 6); (M, 3) float64 (x, y, z).

    i = (a1^2 - a2^2 - h^2) / (2h), r = sqrt(a1^2 + i^2), maxR(y) = sqrt(r^2 - (i + h - y)^2);
    a voxel with dilated == 0 and y < h is a point iff y = 0 and d <= maxR(0), or 0 < y < h
    and d - 0.5 < maxR(y) < d + 0.5, d being the x-z distance to the centre. ``float32``
    evaluates r, maxR and d in single precision, as the simulated-vehicle code did.
    """
    if height < 1:
        raise InputError(f"the bowl height must be at least 1 voxel, got {height}")
    ft = np.float32 if float32 else np.float64
    nz, ny, nx = dilated.shape
    a1, a2, h = float(top_radius), float(ground_radius), float(height)
    # double expressions, stored into float when emulating the C++ code
    i = float(ft((a1 * a1 - a2 * a2 - h * h) / (2.0 * h)))
    r = float(ft(np.sqrt(a1 * a1 + i * i)))
    cx, cz = centre_xz
    X = np.arange(nx, dtype=np.float64)
    Z = np.arange(nz, dtype=np.float64)
    d = np.sqrt((X[None, :] - cx) ** 2 + (Z[:, None] - cz) ** 2).astype(ft)  # [z, x]
    half = ft(0.5)
    out = []
    for y in range(min(int(height), ny)):
        max_r = ft(np.sqrt(max(r * r - (i + h - y) ** 2, 0.0)))
        if y == 0:
            m = d <= max_r
        else:
            m = (ft(d - half) < max_r) & (max_r < ft(d + half))
        m &= ~dilated[:, y, :]
        zz, xx = np.nonzero(m)
        out.append(np.stack([xx, np.full_like(xx, y), zz], axis=1))
    pts = np.concatenate(out) if out else np.zeros((0, 3), np.int64)
    order = np.lexsort((pts[:, 0], pts[:, 1], pts[:, 2]))  # z outer, y, x inner
    return pts[order].astype(np.float64)


def occupancy_surface(
    occupied: np.ndarray, pitch: float = 1.0, origin=(0.0, 0.0, 0.0)
) -> tuple[np.ndarray, np.ndarray]:
    """The exposed voxel faces of a [z, y, x] grid (voxel centres at origin + pitch * index),
    cropped to the occupied box first. Returns (vertices (V, 3), faces (F, 3))."""

    zs, ys, xs = np.nonzero(occupied)
    if len(xs) == 0:
        raise InputError("the voxel grid is empty")
    sub = occupied[zs.min() : zs.max() + 1, ys.min() : ys.max() + 1, xs.min() : xs.max() + 1]
    o = np.asarray(origin, dtype=np.float64) + pitch * np.array([xs.min(), ys.min(), zs.min()])
    return voxel_surface_mesh(sub, pitch, o)
