"""The thesis's simulated car, van, truck and bus (Pub2 Tables 1-2), built exactly as the
authors' code did (``../shared/spec/thesis-simulated-vehicles.md``).

The vehicles are hollow one-voxel plates with a constant normal each; candidate positions
are the vehicle voxels themselves, in plate order (x outer, y, z inner within a plate),
and the van's slanted windows are rasterized line segments. The sizes S / M / L / H are
resolutions of the same 4.7 m vehicle.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from cpo.core.errors import InputError
from cpo.core.timing import StepTimer

from .filters import cov_min_rule
from .frustum import plane_tolerance
from .orientations import ThesisCross, check_thesis_steps
from .thesis import PyramidModel, assemble_instance, build_pyramid_instance
from .thesis_grid import bowl_points, occupancy_surface

SHAPES = ("car", "van", "truck", "bus")
ROOF_NORMAL = (0.0, 0.92, 0.0)


@dataclass(frozen=True)
class SimSize:
    """World dims (x, y, z), vehicle centre (cx, cz), L (z), W (x), H (y) and camera
    (z_far, h_far, v_far), all in voxels."""

    world: tuple[int, int, int]
    centre: tuple[int, int]
    length: int
    width: int
    height: int
    frustum: tuple[float, float, float]


SIZES = {
    "T": SimSize((60, 10, 60), (30, 30), 7, 5, 5, (26.0, 16.0, 12.0)),
    "S": SimSize((60, 10, 60), (30, 30), 9, 5, 5, (26.0, 16.0, 12.0)),
    "M": SimSize((70, 14, 70), (35, 35), 11, 7, 7, (30.0, 20.0, 15.0)),
    "L": SimSize((100, 20, 100), (50, 50), 17, 13, 13, (48.0, 32.0, 24.0)),
    "H": SimSize((130, 30, 130), (65, 65), 23, 19, 19, (66.0, 44.0, 33.0)),
}


@dataclass(frozen=True)
class SimulatedVehicle:
    """positions: (N, 3) float64 voxel coordinates (x, y, z) in candidate order;
    normals: (N, 3) float64 plate normals; occupancy: [z, y, x] bool world grid."""

    shape: str
    size: str
    positions: np.ndarray
    normals: np.ndarray
    occupancy: np.ndarray
    dims: SimSize

    @property
    def metres_per_voxel(self) -> float:
        return 4.7 / self.dims.length


def _derived(d: SimSize) -> dict:
    L, W, H = d.length, d.width, d.height
    nb = (H - 1) // 2
    T = math.ceil(L / 3)
    if T % 2 == 0:
        T += 1
    t = (T - 1) // 2
    z_half = (L - 1) // 2
    return {
        "x_half": (W - 1) // 2,
        "z_half": z_half,
        "nb": nb,
        "y_lim1": 1 + nb,
        "y_lim2": 2 + nb,
        "y_lim3": 1 + nb + nb,
        "y_end": H + 1,
        "T": T,
        "t": t,
        "C": z_half - t + 1,
    }


class _Builder:
    def __init__(self, dims: SimSize):
        self.dims = dims
        nx, ny, nz = dims.world
        self.occ = np.zeros((nz, ny, nx), dtype=bool)
        self.pos: list[tuple[int, int, int]] = []
        self.nrm: list[tuple[float, float, float]] = []

    def plate(self, xr, yr, zr, normal) -> None:
        for x in range(xr[0], xr[1] + 1):
            for y in range(yr[0], yr[1] + 1):
                for z in range(zr[0], zr[1] + 1):
                    self.add(x, y, z, normal)

    def add(self, x, y, z, normal) -> None:
        self.occ[z, y, x] = True
        self.pos.append((x, y, z))
        self.nrm.append(tuple(float(v) for v in normal))

    def segment(self, a, b, normal) -> None:
        """Rasterize the segment a-b (x, y, z integer end points): every voxel of its
        bounding box within 0.5 of the infinite line (float32), unless already set."""
        a32 = np.array(a, np.float32)
        b32 = np.array(b, np.float32)
        direction = b32 - a32
        length = np.float32(np.sqrt(np.float32(np.dot(direction, direction))))
        unit = direction / length if length > 0 else direction
        lo = np.minimum(a, b)
        hi = np.maximum(a, b)
        for x in range(lo[0], hi[0] + 1):
            for y in range(lo[1], hi[1] + 1):
                for z in range(lo[2], hi[2] + 1):
                    if self.occ[z, y, x]:
                        continue
                    q = np.array((x, y, z), np.float32) - a32
                    if length > 0:
                        proj = a32 + np.float32(np.dot(q, unit)) * unit
                        diff = np.array((x, y, z), np.float32) - proj
                    else:
                        diff = q
                    dist = np.float32(np.sqrt(np.float32(np.dot(diff, diff))))
                    if dist <= np.float32(0.5):
                        self.add(x, y, z, normal)


def simulated_vehicle(shape: str, size: str) -> SimulatedVehicle:
    """Build the thesis's simulated ``shape`` (car, van, truck, bus) at ``size`` (S, M, L, H;
    T = the unused "tiny")."""
    if shape not in SHAPES:
        raise InputError(f"unknown simulated vehicle {shape!r}; expected one of {', '.join(SHAPES)}")
    if size not in SIZES:
        raise InputError(f"unknown simulated size {size!r}; expected one of S, M, L, H")
    dims = SIZES[size]
    k = _derived(dims)
    cx, cz = dims.centre
    xh, zh, t = k["x_half"], k["z_half"], k["t"]
    body_y = (2, k["y_lim1"])
    cab_y = (k["y_lim2"], k["y_lim3"])
    roof_y = (k["y_end"], k["y_end"])
    inner_x = (cx - xh + 1, cx + xh - 1)
    b = _Builder(dims)
    left, right, front, rear = (-1, 0, 0), (1, 0, 0), (0, 0, -1), (0, 0, 1)
    if shape == "bus":
        full_y = (2, dims.height)
        b.plate((cx - xh, cx - xh), full_y, (cz - zh, cz + zh), left)
        b.plate((cx + xh, cx + xh), full_y, (cz - zh, cz + zh), right)
        b.plate(inner_x, full_y, (cz - zh, cz - zh), front)
        b.plate(inner_x, full_y, (cz + zh, cz + zh), rear)
        b.plate(inner_x, roof_y, (cz - zh + 1, cz + zh - 1), ROOF_NORMAL)
    else:
        b.plate((cx - xh, cx - xh), body_y, (cz - zh, cz + zh), left)
        b.plate((cx + xh, cx + xh), body_y, (cz - zh, cz + zh), right)
        b.plate(inner_x, body_y, (cz - zh, cz - zh), front)
        b.plate(inner_x, body_y, (cz + zh, cz + zh), rear)
        if shape == "car":
            b.plate((cx - xh, cx - xh), cab_y, (cz - t, cz + t), left)
            b.plate((cx + xh, cx + xh), cab_y, (cz - t, cz + t), right)
            b.plate(inner_x, cab_y, (cz - t, cz - t), front)
            b.plate(inner_x, cab_y, (cz + t, cz + t), rear)
            b.plate(inner_x, roof_y, (cz - t + 1, cz + t - 1), ROOF_NORMAL)
        elif shape == "truck":
            b.plate((cx - xh, cx - xh), cab_y, (cz - zh, cz - t), left)
            b.plate((cx + xh, cx + xh), cab_y, (cz - zh, cz - t), right)
            b.plate(inner_x, cab_y, (cz - zh, cz - zh), front)
            b.plate(inner_x, cab_y, (cz - t, cz - t), rear)
            b.plate(inner_x, roof_y, (cz - zh + 1, cz - t - 1), ROOF_NORMAL)
        else:  # van
            b.plate((cx - xh, cx - xh), cab_y, (cz - t, cz + t), left)
            b.plate((cx + xh, cx + xh), cab_y, (cz - t, cz + t), right)
            b.plate(inner_x, roof_y, (cz - t + 1, cz + t - 1), ROOF_NORMAL)
            y2, y3 = k["y_lim2"], k["y_lim3"]
            for x, nrm in ((cx - xh, left), (cx + xh, right)):
                s = 0  # front triangle
                while cz - zh + s <= cz - t and y3 - s >= y2:
                    b.segment((x, y3 - s, cz - t), (x, y2, cz - zh + s), nrm)
                    s += 1
                s = 0  # rear triangle
                while cz + zh - s >= cz + t and y3 - s >= y2:
                    b.segment((x, y3 - s, cz + t), (x, y2, cz + zh - s), nrm)
                    s += 1
            dy, dz = y3 - y2, zh - t
            norm = math.hypot(dy, dz)
            front_slope = (0.0, dz / norm, -dy / norm)
            rear_slope = (0.0, -dz / norm, -dy / norm)  # the original's sign bug, kept
            for x in range(cx - xh, cx + xh + 1):
                b.segment((x, y2, cz - zh), (x, y3, cz - t), front_slope)
            for x in range(cx - xh, cx + xh + 1):
                b.segment((x, y3, cz + t), (x, y2, cz + zh), rear_slope)
    return SimulatedVehicle(shape, size, np.array(b.pos, np.float64), np.array(b.nrm, np.float64), b.occ, dims)


def bowl_parameters(size: str) -> dict:
    """Top radius, ground radius and height of the simulated bowl, in voxels (spec section 6)."""
    d = SIZES[size]
    vox = 4.7 / d.length
    a1 = math.floor(12.0 / vox + 0.5)
    h = math.floor(0.75 * d.height + 0.5)  # C round: half away from zero
    return {"top_radius": a1, "ground_radius": a1 - 6, "height": h, "metres_per_voxel": vox}


@dataclass(frozen=True)
class SimulatedParams:
    """Thesis-profile parameters of the simulated vehicles (HEAD of the authors' code)."""

    n_cameras: int = 5
    step_deg: float = 5.0
    steps: int = 24
    subsample: int = 4
    self_limit: int = 1
    cov_min: int | None = None
    cov_min_factor: float = 0.7
    tol: float = 1e-6
    on_plane: str = "inside"

    def __post_init__(self):
        if self.n_cameras < 1 or self.subsample < 1 or self.self_limit < 0 or self.steps < 0:
            raise InputError("n_cameras and subsample must be >= 1, self_limit and steps >= 0")
        if not (0 < self.step_deg <= 180):
            raise InputError(f"rotation step must be in (0, 180] degrees, got {self.step_deg}")
        check_thesis_steps(self.step_deg, self.steps)
        if self.cov_min is not None and self.cov_min < 0:
            raise InputError(f"cov_min must be >= 0, got {self.cov_min}")
        plane_tolerance(self.tol, self.on_plane)


def simulated_model(shape: str, size: str, params: SimulatedParams = SimulatedParams()):
    """The pyramid model of a simulated vehicle, and what the metadata records about it."""
    p = params
    timer = StepTimer()
    veh = simulated_vehicle(shape, size)
    timer.lap("vehicle")
    bp = bowl_parameters(size)
    cx, cz = veh.dims.centre
    bowl = bowl_points(veh.occupancy, (cx, cz), bp["top_radius"], bp["ground_radius"], bp["height"], float32=True)
    points = bowl[:: p.subsample]
    timer.lap("control_points")
    cmin = p.cov_min if p.cov_min is not None else cov_min_rule(len(points), p.n_cameras, p.cov_min_factor)
    model = PyramidModel(
        veh.positions,
        veh.normals,
        ThesisCross(p.step_deg, p.steps),
        veh.positions,
        points,
        veh.dims.frustum,
        p.self_limit,
        cmin,
        plane_tolerance(p.tol, p.on_plane),
    )
    used = asdict(params)
    used.update(shape=shape, size=size, cov_min=cmin, frustum=list(veh.dims.frustum), bowl=bp, dims=asdict(veh.dims))
    info = {
        "params": used,
        "frame": {
            "units": "voxel",
            "up_axis": "y",
            "metres_per_unit": veh.metres_per_voxel,
            "world_dims_xyz": list(veh.dims.world),
            "centre_xz": [cx, cz],
        },
        "counts": {"n_occupied": int(veh.occupancy.sum()), "n_bowl_points": len(bowl)},
        "timer": timer,
        "vehicle": occupancy_surface(veh.occupancy),
    }
    return model, info


def simulated_thesis_instance(shape: str, size: str, params: SimulatedParams = SimulatedParams()):
    """The thesis-profile instance of a simulated vehicle (Pub2 Tables 1-2)."""
    model, info = simulated_model(shape, size, params)
    vis, cols = build_pyramid_instance(model)
    info["timer"].lap("visibility")
    return assemble_instance(
        "simulated", info["params"], info["frame"], model, vis, cols, info["counts"], info["timer"], info["vehicle"]
    )
