"""Line of sight and self-occlusion for the physical profile, by ray casting.

Occlusion of a point does not depend on the camera's orientation, only on where the camera
sits: the segment from the mount to the point is cast once per (mount, point) pair and the
result serves every orientation of that mount.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.sparse as sp

from cpo.core.progress import progress

from .camera_model import CameraModel
from .raycast import RayCaster


def mount_point_visibility(
    positions: np.ndarray,
    normals: np.ndarray,
    points: np.ndarray,
    camera: CameraModel,
    max_view_to_normal_deg: float,
    caster: RayCaster | None,
    chunk: int = 256,
) -> tuple[sp.csr_matrix, dict]:
    """(N, J) CSR bool: point j is within range of mount i (positions, normals (N, 3)),
    inside the cone any allowed orientation can see (camera half angle plus the largest
    angle between view and mount normal), and, when ``caster`` is given, not hidden by the
    vehicle. Also returns counts of the pairs in range and occluded."""
    half = camera.max_half_angle_deg() + max_view_to_normal_deg
    cos_cone = math.cos(math.radians(min(half, 180.0)))
    rows, cols = [], []
    n_in_range = n_blocked = 0
    with progress("occlusion", len(positions)) as bar:
        for a in range(0, len(positions), chunk):
            b = min(a + chunk, len(positions))
            rel = points[None, :, :] - positions[a:b, None, :]
            dist = np.linalg.norm(rel, axis=2)
            ok = (dist >= camera.near_m) & (dist <= camera.far_m)
            if half < 180.0:
                cosang = np.einsum("ijk,ik->ij", rel, normals[a:b]) / np.maximum(dist, 1e-12)
                ok &= cosang >= cos_cone - 1e-12
            ii, jj = np.nonzero(ok)
            n_in_range += len(ii)
            if caster is not None and len(ii):
                blocked = caster.segment_blocked(positions[a + ii], points[jj])
                n_blocked += int(blocked.sum())
                ii, jj = ii[~blocked], jj[~blocked]
            rows.append(ii + a)
            cols.append(jj)
            bar.advance(b - a)
    r = np.concatenate(rows) if rows else np.zeros(0, np.int64)
    c = np.concatenate(cols) if cols else np.zeros(0, np.int64)
    m = sp.csr_matrix((np.ones(len(r), bool), (r, c)), shape=(len(positions), len(points)))
    m.sort_indices()
    return m, {"n_pairs_in_range": int(n_in_range), "n_pairs_occluded": int(n_blocked)}


def self_occlusion_fraction(
    positions: np.ndarray,
    views: np.ndarray,
    rights: np.ndarray,
    ups: np.ndarray,
    camera: CameraModel,
    samples: tuple[int, int],
    caster: RayCaster,
    show: bool | None = None,
) -> np.ndarray:
    """(P,) share of a grid of image rays (``samples`` = (nu, nv)) of each camera
    (positions, views, rights, ups (P, 3)) that hit the vehicle within the camera's range
    (``show``: the progress bar; None: when progress is on)."""
    dirs_cam = camera.sample_directions(*samples)  # (S, 3) in (right, up, forward)
    frac = np.zeros(len(positions))
    if len(positions) == 0:
        return frac
    with progress("self-occlusion", len(positions), show) as bar:
        step = max(1, 2_000_000 // len(dirs_cam))
        for a in range(0, len(positions), step):
            b = min(a + step, len(positions))
            d = (
                dirs_cam[None, :, 0:1] * rights[a:b, None, :]
                + dirs_cam[None, :, 1:2] * ups[a:b, None, :]
                + dirs_cam[None, :, 2:3] * views[a:b, None, :]
            )
            o = np.repeat(positions[a:b], len(dirs_cam), axis=0)
            t = caster.first_hit(o, d.reshape(-1, 3)).reshape(b - a, len(dirs_cam))
            frac[a:b] = np.mean(t <= camera.far_m, axis=1)
            bar.advance(b - a)
    return frac
