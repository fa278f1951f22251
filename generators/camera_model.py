"""Physical camera models: a pinhole camera from fields of view or intrinsics, and an
equidistant fisheye with a circular field of view. Both have a near and far range."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cpo.core.errors import InputError

MODELS = ("pinhole", "fisheye")


@dataclass(frozen=True)
class CameraModel:
    """model: "pinhole" or "fisheye".
    hfov_deg, vfov_deg: full horizontal and vertical field of view (pinhole); fisheye uses
        hfov_deg as its full circular field of view (may exceed 180).
    near_m, far_m: range of distances at which a point counts as seen.
    intrinsics: optional (fx, fy, cx, cy, width, height) in pixels; overrides the fields of
        view of a pinhole camera (an off-centre principal point gives an asymmetric view).
    """

    model: str = "pinhole"
    hfov_deg: float = 90.0
    vfov_deg: float = 65.0
    near_m: float = 0.1
    far_m: float = 10.0
    intrinsics: tuple[float, float, float, float, float, float] | None = None

    def __post_init__(self):
        if self.model not in MODELS:
            raise InputError(f"camera model must be one of {', '.join(MODELS)}, got {self.model!r}")
        if not (0 <= self.near_m < self.far_m):
            raise InputError(f"camera range must satisfy 0 <= near < far, got near={self.near_m}, far={self.far_m}")
        if self.model == "pinhole":
            if self.intrinsics is None and not (0 < self.hfov_deg < 180 and 0 < self.vfov_deg < 180):
                raise InputError(
                    f"pinhole fields of view must be in (0, 180) degrees, got {self.hfov_deg} x {self.vfov_deg}"
                )
        elif not (0 < self.hfov_deg <= 360):
            raise InputError(f"fisheye field of view must be in (0, 360] degrees, got {self.hfov_deg}")
        if self.intrinsics is not None:
            if self.model != "pinhole":
                raise InputError("intrinsics apply to the pinhole model only")
            if len(self.intrinsics) != 6:
                raise InputError(f"intrinsics must be (fx, fy, cx, cy, width, height), got {self.intrinsics}")
            fx, fy, cx, cy, w, h = self.intrinsics
            if not (fx > 0 and fy > 0 and w > 0 and h > 0 and 0 < cx < w and 0 < cy < h):
                raise InputError(
                    f"intrinsics need fx, fy, width, height > 0 and the principal point inside the "
                    f"image, got {self.intrinsics}"
                )

    def tangent_bounds(self) -> tuple[float, float, float, float]:
        """Pinhole view as tangents: (left, right, down, up), a point (u, v, w) in camera
        coordinates (right, up, forward) being inside iff -left <= u/w <= right and
        -down <= v/w <= up."""
        if self.model != "pinhole":
            raise InputError("tangent bounds exist for the pinhole model only")
        if self.intrinsics is not None:
            fx, fy, cx, cy, w, h = self.intrinsics
            return cx / fx, (w - cx) / fx, (h - cy) / fy, cy / fy
        th = math.tan(math.radians(self.hfov_deg) / 2)
        tv = math.tan(math.radians(self.vfov_deg) / 2)
        return th, th, tv, tv

    def max_half_angle_deg(self) -> float:
        """Largest angle between the optical axis and a ray inside the view."""
        if self.model == "fisheye":
            return self.hfov_deg / 2
        lft, rgt, dwn, up = self.tangent_bounds()
        return math.degrees(math.atan(math.hypot(max(lft, rgt), max(dwn, up))))

    def as_array(self) -> np.ndarray:
        """(7,) float64 for the compiled kernels: model code, 4 tangents or cos(half fov), near, far."""
        if self.model == "pinhole":
            lft, rgt, dwn, up = self.tangent_bounds()
            return np.array([0.0, lft, rgt, dwn, up, self.near_m, self.far_m])
        half = math.radians(self.hfov_deg / 2)
        return np.array([1.0, math.cos(half), 0.0, 0.0, 0.0, self.near_m, self.far_m])

    def sample_directions(self, nu: int, nv: int) -> np.ndarray:
        """(nu * nv, 3) unit ray directions spread over the view, in camera coordinates
        (right, up, forward): used to measure how much of the image the vehicle fills."""
        if self.model == "pinhole":
            lft, rgt, dwn, up = self.tangent_bounds()
            su = np.linspace(-lft, rgt, nu + 2)[1:-1]
            sv = np.linspace(-dwn, up, nv + 2)[1:-1]
            uu, vv = np.meshgrid(su, sv, indexing="ij")
            d = np.stack([uu.ravel(), vv.ravel(), np.ones(uu.size)], axis=1)
        else:
            half = math.radians(self.hfov_deg / 2)
            a = np.linspace(-1, 1, nu + 2)[1:-1]
            b = np.linspace(-1, 1, nv + 2)[1:-1]
            aa, bb = np.meshgrid(a, b, indexing="ij")
            keep = aa**2 + bb**2 <= 1.0
            theta = np.hypot(aa[keep], bb[keep]) * half
            phi = np.arctan2(bb[keep], aa[keep])
            d = np.stack([np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)], axis=1)
        return d / np.linalg.norm(d, axis=1, keepdims=True)
