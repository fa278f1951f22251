"""The thesis's five-plane viewing pyramid (spec section 5) and the plain inside test.

A pyramid is stored as 5 planes (n_x, n_y, n_z, offset) with unit inward normals: a point
q is inside iff ``n . q + offset >= -tol`` for all five (inclusive; ``tol`` absorbs the
rounding of points that lie exactly on a plane, which are common with integer voxel
coordinates). A plane whose normal is zero (degenerate frame) accepts every point.
"""

from __future__ import annotations

import numpy as np

from cpo.core.errors import InputError

from .orientations import Y_UP, camera_frame, normalize

DEFAULT_TOL = 1e-6


def pyramid_planes(
    p: np.ndarray, d: np.ndarray, z_far: float, h_far: float, v_far: float, world_up: np.ndarray = Y_UP
) -> np.ndarray:
    """Planes of the pyramids with apex ``p`` (n, 3) and view vector ``d`` (n, 3).

    farCentre = p + d * z_far (d un-normalized, so the range is |d| * z_far); the far
    rectangle has half sizes h_far (along right) and v_far (along up), right and up being
    recomputed from the world up. Returns (n, 5, 4): left, bottom, right, top, far.
    """
    p = np.asarray(p, dtype=np.float64)
    d = np.asarray(d, dtype=np.float64)
    right, up = camera_frame(d, world_up)
    fc = p + d * z_far
    tl = fc + up * v_far - right * h_far
    bl = fc - up * v_far - right * h_far
    br = fc - up * v_far + right * h_far
    tr = fc + up * v_far + right * h_far
    planes = np.empty(p.shape[:-1] + (5, 4))
    to_centre = fc - p
    for i, (a, b) in enumerate(((tl, bl), (bl, br), (br, tr), (tr, tl))):
        n = np.cross(a - p, b - p)
        sign = np.where(np.sum(n * to_centre, axis=-1, keepdims=True) < 0, -1.0, 1.0)
        n = normalize(n * sign)
        planes[..., i, :3] = n
        planes[..., i, 3] = -np.sum(n * p, axis=-1)
    nf = normalize(-d)
    planes[..., 4, :3] = nf
    planes[..., 4, 3] = -np.sum(nf * fc, axis=-1)
    return planes


def inside_mask(planes: np.ndarray, q: np.ndarray, tol: float = DEFAULT_TOL) -> np.ndarray:
    """Plain reference test: (n_poses, n_points) bool, True where point q is in the pyramid.

    planes: (n_poses, 5, 4); q: (n_points, 3). The value of each plane is computed as
    ``((nx*qx + ny*qy) + nz*qz) + offset`` in float64, the same operations in the same
    order as the compiled kernels, so both give bit-identical decisions.
    """
    q = np.asarray(q, dtype=np.float64)
    out = np.ones((planes.shape[0], q.shape[0]), dtype=bool)
    for i in range(planes.shape[1]):
        pl = planes[:, i, :]
        v = pl[:, 0:1] * q[None, :, 0] + pl[:, 1:2] * q[None, :, 1]
        v = v + pl[:, 2:3] * q[None, :, 2]
        v = v + pl[:, 3:4]
        out &= v >= -tol
    return out


def plane_tolerance(tol: float, on_plane: str) -> float:
    """The signed tolerance of the inside test: points within ``tol`` of a plane are inside
    (``on_plane="inside"``) or outside (``"outside"``)."""
    if not tol >= 0:
        raise InputError(f"tol must be >= 0, got {tol}")
    if on_plane not in ("inside", "outside"):
        raise InputError(f"on_plane must be 'inside' or 'outside', got {on_plane!r}")
    return float(tol) if on_plane == "inside" else -float(tol)
