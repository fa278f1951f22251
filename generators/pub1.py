"""The thesis's Pub1 variant (APIT 2020) for the 32-voxel binvox models.

World 100 x 40 x 100; candidate positions are a random 5 % of the 26-neighbour shell
within min_y + 4 <= y <= max_y - 2; control points are a random 1 % of the free voxels in a
solid spherical segment of radius 43 voxels between the model's lowest and highest y;
nine orientations (primary, +-25.75 and +-51.5 degrees of yaw about the vertical and of
pitch) with unit normals; a 77 x 77 degree pyramid with z_f = 40 (spec sections 4-8,
discrepancy 8). The sampling is drawn from an explicit seed; the original's clock-seeded
draws cannot be repeated, so reproduce distributions, not digits.

Two points the spec leaves open are parameters here: the sphere is centred on the world
centre at the model's lowest y (``sphere_centre_y="min"``), and cov_min follows the Pub2
rule int(0.7 J / n).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from cpo.errors import InputError
from cpo.timing import StepTimer

from .filters import cov_min_rule
from .frustum import DEFAULT_TOL, plane_tolerance
from .orientations import Pub1Nine, normalize
from .thesis import PyramidModel, assemble_instance, build_pyramid_instance
from .thesis_grid import occupancy_surface, place_in_world, shell_normals


@dataclass(frozen=True)
class Pub1Params:
    seed: int = 0
    world_xz: int = 100
    world_y: int = 40
    sphere_radius: float = 43.0
    sphere_centre_y: str = "min"  # "min": the model's lowest y; "mid": halfway between lowest and highest
    point_fraction: float = 0.01
    position_fraction: float = 0.05
    y_low_offset: int = 4
    y_high_offset: int = 2
    angles_deg: tuple[float, ...] = (25.75, 51.5)
    fov_deg: float = 77.0
    z_far: float = 40.0
    n_cameras: int = 5
    self_limit: int = 0
    cov_min: int | None = None
    cov_min_factor: float = 0.7
    tol: float = DEFAULT_TOL
    on_plane: str = "inside"

    def __post_init__(self):
        if not (0 < self.point_fraction <= 1 and 0 < self.position_fraction <= 1):
            raise InputError("point_fraction and position_fraction must be in (0, 1]")
        if self.sphere_centre_y not in ("min", "mid"):
            raise InputError(f"sphere_centre_y must be 'min' or 'mid', got {self.sphere_centre_y!r}")
        if not (0 < self.fov_deg < 180) or self.z_far <= 0:
            raise InputError(f"fov_deg must be in (0, 180) and z_far > 0, got {self.fov_deg}, {self.z_far}")
        plane_tolerance(self.tol, self.on_plane)


def _sample(rng: np.random.Generator, n: int, fraction: float) -> np.ndarray:
    """A sorted random subset of range(n) of size max(1, round(fraction * n))."""
    k = min(n, max(1, round(fraction * n)))
    return np.sort(rng.choice(n, size=k, replace=False))


def pub1_from_grid(occupancy: np.ndarray, params: Pub1Params = Pub1Params()):
    """Build a Pub1-variant instance from a [z, y, x] occupancy grid (y up)."""
    timer = StepTimer()
    rng = np.random.default_rng(params.seed)
    world = place_in_world(occupancy, params.world_xz, world_y=params.world_y)
    timer.lap("place")
    positions, normals, shell_counts = shell_normals(world)
    oy = np.nonzero(world.occupied)[1]
    y_min, y_max = int(oy.min()), int(oy.max())
    in_band = (positions[:, 1] >= y_min + params.y_low_offset) & (positions[:, 1] <= y_max - params.y_high_offset)
    band_idx = np.nonzero(in_band)[0]
    if len(band_idx) == 0:
        raise InputError(
            f"no shell voxel lies within y in [{y_min + params.y_low_offset}, "
            f"{y_max - params.y_high_offset}]: the model is too flat for the Pub1 filter"
        )
    chosen = band_idx[_sample(rng, len(band_idx), params.position_fraction)]
    positions = positions[chosen]
    normals = normalize(normals[chosen])
    timer.lap("shell_normals")
    cx, cz = world.centre
    cy = y_min if params.sphere_centre_y == "min" else 0.5 * (y_min + y_max)
    nz_, ny_, nx_ = world.dilated.shape
    Z, Y, X = np.meshgrid(np.arange(nz_), np.arange(ny_), np.arange(nx_), indexing="ij")
    ball = (X - cx) ** 2 + (Y - cy) ** 2 + (Z - cz) ** 2 <= params.sphere_radius**2
    segment = ball & (y_min <= Y) & (y_max >= Y) & ~world.dilated
    sz, sy, sx = np.nonzero(segment)  # scan order z, y, x
    background = np.stack([sx, sy, sz], axis=1).astype(np.float64)
    points = background[_sample(rng, len(background), params.point_fraction)]
    timer.lap("control_points")
    half = params.z_far * math.tan(math.radians(params.fov_deg / 2))
    frustum = (params.z_far, half, half)
    cov_min = (
        params.cov_min
        if params.cov_min is not None
        else cov_min_rule(len(points), params.n_cameras, params.cov_min_factor)
    )
    oz, oyy, ox = np.nonzero(world.occupied)
    occluders = np.stack([ox, oyy, oz], axis=1).astype(np.float64)

    model = PyramidModel(
        positions,
        normals,
        Pub1Nine(params.angles_deg),
        occluders,
        points,
        frustum,
        params.self_limit,
        cov_min,
        plane_tolerance(params.tol, params.on_plane),
    )
    vis, cols = build_pyramid_instance(model)
    timer.lap("visibility")
    used = asdict(params)
    used.update(cov_min=cov_min, frustum=list(frustum), angles_deg=list(params.angles_deg))
    frame = {
        "units": "voxel",
        "up_axis": "y",
        "metres_per_unit": 0.25,
        "translation": list(world.translation),
        "world_dims_xyz": list(world.dims_xyz),
        "centre_xz": [cx, cz],
    }
    counts = {
        "n_occupied": int(world.occupied.sum()),
        "n_boundary": shell_counts["n_boundary"],
        "n_boundary_in_band": len(band_idx),
        "n_background": len(background),
    }
    return assemble_instance("pub1", used, frame, model, vis, cols, counts, timer, occupancy_surface(world.occupied))
