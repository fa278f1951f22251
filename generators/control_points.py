"""Control points of the physical profile: a ground ring or a bowl around the vehicle,
in metres (z-up, footprint centred on the origin), with optional per-point weights."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from cpo.core.errors import InputError

LAYOUTS = ("ring", "bowl")


@dataclass(frozen=True)
class Zone:
    """A weighted region of the ground.

    kind "box": points with xmin <= x <= xmax and ymin <= y <= ymax;
    kind "band": points whose distance to the vehicle's footprint rectangle lies in
    [dmin, dmax]. Later zones override earlier ones; points in no zone weigh 1.
    """

    kind: str
    weight: float
    xmin: float = -math.inf
    xmax: float = math.inf
    ymin: float = -math.inf
    ymax: float = math.inf
    dmin: float = 0.0
    dmax: float = math.inf
    name: str = ""

    def __post_init__(self):
        if self.kind not in ("box", "band"):
            raise InputError(f"zone kind must be 'box' or 'band', got {self.kind!r}")
        if not (self.weight >= 0 and math.isfinite(self.weight)):
            raise InputError(f"zone weight must be a finite number >= 0, got {self.weight}")
        if self.xmin > self.xmax or self.ymin > self.ymax or self.dmin > self.dmax:
            raise InputError(f"zone bounds are inverted: {self}")

    @staticmethod
    def parse(text: str) -> Zone:
        """Parse 'box:XMIN,XMAX,YMIN,YMAX:WEIGHT' or 'band:DMIN,DMAX:WEIGHT'."""
        try:
            kind, bounds, weight = text.split(":")
            vals = [float(v) for v in bounds.split(",")]
            w = float(weight)
        except ValueError:
            raise InputError(
                f"cannot parse zone {text!r}; expected box:XMIN,XMAX,YMIN,YMAX:W or band:DMIN,DMAX:W"
            ) from None
        if kind == "box" and len(vals) == 4:
            return Zone("box", w, xmin=vals[0], xmax=vals[1], ymin=vals[2], ymax=vals[3], name=text)
        if kind == "band" and len(vals) == 2:
            return Zone("band", w, dmin=vals[0], dmax=vals[1], name=text)
        raise InputError(f"cannot parse zone {text!r}; expected box:XMIN,XMAX,YMIN,YMAX:W or band:DMIN,DMAX:W")


@dataclass(frozen=True)
class PointsSpec:
    """layout "ring": a square grid of ground points (z = 0) whose distance to the
    footprint rectangle lies in [inner_m, outer_m]; layout "bowl": the thesis's bowl in
    metres (a ground disc of radius ground_radius_m plus a one-layer wall rising to
    height_m, whose radius reaches top_radius_m at the top), without the footprint.
    spacing_m: grid step (ground) and step along the wall.
    """

    layout: str = "ring"
    spacing_m: float = 0.5
    inner_m: float = 0.0
    outer_m: float = 8.0
    ground_radius_m: float = 9.0
    top_radius_m: float = 12.0
    height_m: float | None = None
    zones: tuple[Zone, ...] = field(default_factory=tuple)

    def __post_init__(self):
        if self.layout not in LAYOUTS:
            raise InputError(f"points layout must be one of {', '.join(LAYOUTS)}, got {self.layout!r}")
        if not self.spacing_m > 0:
            raise InputError(f"point spacing must be positive, got {self.spacing_m}")
        if not (0 <= self.inner_m < self.outer_m):
            raise InputError(f"ring distances must satisfy 0 <= inner < outer, got {self.inner_m}, {self.outer_m}")
        if not (0 < self.ground_radius_m <= self.top_radius_m):
            raise InputError(
                f"bowl radii must satisfy 0 < ground <= top, got {self.ground_radius_m}, {self.top_radius_m}"
            )
        if self.height_m is not None and not self.height_m > 0:
            raise InputError(f"bowl height must be positive, got {self.height_m}")


def footprint_distance(xy: np.ndarray, half_extent: tuple[float, float]) -> np.ndarray:
    """Distance of ground points (n, 2) to the rectangle [-hx, hx] x [-hy, hy] (0 inside)."""
    hx, hy = half_extent
    dx = np.maximum(np.abs(xy[:, 0]) - hx, 0.0)
    dy = np.maximum(np.abs(xy[:, 1]) - hy, 0.0)
    return np.hypot(dx, dy)


def control_points(
    spec: PointsSpec, half_extent: tuple[float, float], vehicle_height: float
) -> tuple[np.ndarray, np.ndarray]:
    """Points (J, 3) and weights (J,), ordered by z, then y, then x (as the thesis scans)."""
    s = spec.spacing_m
    hx, hy = half_extent
    if spec.layout == "ring":
        rx, ry = hx + spec.outer_m, hy + spec.outer_m
        xs = np.arange(-math.floor(rx / s), math.floor(rx / s) + 1) * s
        ys = np.arange(-math.floor(ry / s), math.floor(ry / s) + 1) * s
        gx, gy = np.meshgrid(xs, ys, indexing="xy")
        xy = np.stack([gx.ravel(), gy.ravel()], axis=1)
        d = footprint_distance(xy, half_extent)
        keep = (d > 0) & (d >= spec.inner_m) & (d <= spec.outer_m)
        pts = np.concatenate([xy[keep], np.zeros((keep.sum(), 1))], axis=1)
    else:
        a1, a2 = spec.top_radius_m, spec.ground_radius_m
        h = spec.height_m if spec.height_m is not None else max(0.75 * vehicle_height, s)
        i = (a1 * a1 - a2 * a2 - h * h) / (2 * h)
        r = math.sqrt(a1 * a1 + i * i)
        n = math.floor(a2 / s)
        xs = np.arange(-n, n + 1) * s
        gx, gy = np.meshgrid(xs, xs, indexing="xy")
        xy = np.stack([gx.ravel(), gy.ravel()], axis=1)
        keep = (np.hypot(xy[:, 0], xy[:, 1]) <= a2) & (footprint_distance(xy, half_extent) > 0)
        parts = [np.concatenate([xy[keep], np.zeros((keep.sum(), 1))], axis=1)]
        z = s
        while z < h:
            rad = math.sqrt(max(r * r - (i + h - z) ** 2, 0.0))
            m = max(round(2 * math.pi * rad / s), 3)
            ang = np.arange(m) * (2 * math.pi / m)
            parts.append(np.stack([rad * np.cos(ang), rad * np.sin(ang), np.full(m, z)], axis=1))
            z += s
        pts = np.concatenate(parts)
    if len(pts) == 0:
        raise InputError("the control-point layout produced no point; check spacing and distances")
    order = np.lexsort((pts[:, 0], pts[:, 1], pts[:, 2]))
    pts = pts[order]
    return pts, point_weights(pts, spec.zones, half_extent)


def point_weights(points: np.ndarray, zones: tuple[Zone, ...], half_extent: tuple[float, float]) -> np.ndarray:
    """Weight of each point: that of the last zone containing it, else 1."""
    w = np.ones(len(points))
    if not zones:
        return w
    d = footprint_distance(points[:, :2], half_extent)
    for z in zones:
        if z.kind == "box":
            m = (
                (points[:, 0] >= z.xmin)
                & (points[:, 0] <= z.xmax)
                & (points[:, 1] >= z.ymin)
                & (points[:, 1] <= z.ymax)
            )
        else:
            m = (d >= z.dmin) & (d <= z.dmax)
        w[m] = z.weight
    return w
