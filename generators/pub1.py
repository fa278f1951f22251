"""The thesis's Pub1 variant (APIT 2020) for the 32-voxel binvox models, rule for rule as the
Pub1 code built it (spec section 13; the code's files and lines are cited there).

* World 100 x 40 x 100 (x, y, z; y up). The model's voxels are read in binvox order (x
  slowest, then z, y fastest) and shifted in x and z by world_centre - (max - min) // 2;
  y is not shifted. ``objectCenter`` is (min + (max - min) // 2) in x and z but
  (max_y - min_y) // 2 in y, as the code computes it.
* Dilation: every vehicle voxel visits its 26 neighbours (x, then y, then z from -1 to 1,
  skipping y < 0); a neighbour that is not vehicle gets density 11 and is appended to the
  boundary list *every time it is visited* (duplicates), when min_y + 4 <= y <= max_y - 2.
* Normals: Sobel ([1, 2, 1] x [1, 2, 1] / 16 per axis; / 12 and / 32 on the ground row)
  on the density volume (vehicle 15, shell 11, empty 0), negated and normalized as Qt does
  (in double, stored as float32). Entries whose normal is exactly (0, +-1, 0) are erased.
* Nine orientations (:class:`~cpo.generators.orientations.Pub1CodeNine`): the normal, then
  rotations by -2, -1, 1, 2 x 25.75 degrees about ``axis1``, then about ``axis2``, the
  global axes chosen by comparing *signed* normal components (a normal facing -x or -z is
  rotated about itself: four identical copies), in float32 as the code does.
* Sampling: each boundary entry is kept with probability 5 % and each background voxel with
  probability 1 %, Bernoulli draws in list order. The original seeds ``rand`` from the
  clock's milliseconds before each of the two loops, so both loops usually read the same
  random sequence; ``streams="shared"`` (the default) reproduces that (point i and entry i
  share their draw), ``"independent"`` draws them separately. The seed is explicit: the
  clock-seeded draws cannot be repeated, so compare distributions over seeds, not digits.
* Control points: voxels of density 0 after the dilation with distance < 43 from
  objectCenter and min_y <= y <= max_y, in x, z, y loop order.
* Pyramid: 77 x 77 degrees, z_f = 40, hFar = vFar = 40 tan 38.5 degrees, five planes,
  points on a plane inside; no self-occlusion test, no cov_min, no occlusion of points.

A voxel kept twice is two candidate positions (the greedy may choose it again through its
other entry). An entry whose Sobel normal is zero (flat density: 374 of the mining truck's
entries, 41 of the scraper's, none of the bulldozer's) is drawn like the others but sees
nothing, as NaN planes on the GPU do, and is not a candidate. Coverage is covered sampled
points / J.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from cpo.core.errors import InputError
from cpo.core.timing import StepTimer

from .frustum import DEFAULT_TOL, plane_tolerance
from .orientations import Pub1CodeNine
from .thesis import PyramidModel, assemble_instance, build_pyramid_instance
from .thesis_grid import occupancy_surface

VEHICLE, SHELL = 15, 11  # PolyVox MaterialDensityPair44: max density 15, boundary 15 * 3 / 4
OFFSETS = np.array([(a, b, c) for a in (-1, 0, 1) for b in (-1, 0, 1) for c in (-1, 0, 1) if (a, b, c) != (0, 0, 0)])


@dataclass(frozen=True)
class Pub1Params:
    """seed: the sampling's seed; streams: "shared" (the code's same-millisecond reseeding:
    one random sequence for both loops) or "independent"; position_probability,
    point_probability: the Bernoulli rates (5 %, 1 %); world_xz, world_y: the world;
    sphere_radius: control points lie at distance < this from objectCenter; y_low_offset,
    y_high_offset: the boundary band; fov_half_deg, z_far: the pyramid; tol, on_plane: the
    plane test's tolerance (points on a plane count as inside, as ``>= 0``)."""

    seed: int = 0
    streams: str = "shared"
    position_probability: float = 0.05
    point_probability: float = 0.01
    world_xz: int = 100
    world_y: int = 40
    sphere_radius: float = 43.0
    y_low_offset: int = 4
    y_high_offset: int = 2
    fov_half_deg: float = 38.5
    z_far: float = 40.0
    tol: float = DEFAULT_TOL
    on_plane: str = "inside"

    def __post_init__(self):
        if not (0 < self.point_probability <= 1 and 0 < self.position_probability <= 1):
            raise InputError(
                "point_probability and position_probability must be in (0, 1], got "
                f"{self.point_probability} and {self.position_probability}"
            )
        if self.streams not in ("shared", "independent"):
            raise InputError(f"streams must be 'shared' or 'independent', got {self.streams!r}")
        if not (0 < self.fov_half_deg < 90) or self.z_far <= 0:
            raise InputError(f"fov_half_deg must be in (0, 90) and z_far > 0, got {self.fov_half_deg}, {self.z_far}")
        if not (3 <= self.world_xz <= 1024 and 3 <= self.world_y <= 1024):
            raise InputError(f"the world must be 3..1024 voxels each way, got {self.world_xz} x {self.world_y}")
        if self.seed < 0:
            raise InputError(f"seed must be a whole number >= 0, got {self.seed}")
        plane_tolerance(self.tol, self.on_plane)


@dataclass(frozen=True)
class Pub1World:
    """The deterministic part of the Pub1 code (before any random draw).

    vehicle: (V, 3) int64 world voxels (x, y, z) in binvox order; density: [x, y, z] uint8
    volume (15 vehicle, 11 shell, 0 empty); entries: (E, 3) int64 boundary list with
    duplicates, in the code's order; normals: (E, 3) float32 normalized Sobel normals of the
    entries; background: (B, 3) int64 control-point candidates in x, z, y order;
    centre: objectCenter (x, y, z); translation: the x and z shift; y_min, y_max."""

    vehicle: np.ndarray
    density: np.ndarray
    entries: np.ndarray
    normals: np.ndarray
    background: np.ndarray
    centre: tuple[int, int, int]
    translation: tuple[int, int, int]
    y_min: int
    y_max: int
    n_boundary_entries: int
    n_erased_vertical: int


def _vehicle_voxels(occupancy: np.ndarray, params: Pub1Params):
    """World voxels of a [z, y, x] grid, binvox order; (vehicle (V, 3), translation, centre)."""
    occ_xzy = np.asarray(occupancy, bool).transpose(2, 0, 1)  # [x, z, y]: binvox's flat order
    x, z, y = np.nonzero(occ_xzy)
    if len(x) == 0:
        raise InputError("the voxel grid is empty")
    half = [(int(a.max()) - int(a.min())) // 2 for a in (x, y, z)]
    tx = params.world_xz // 2 - half[0]
    tz = params.world_xz // 2 - half[2]
    wx, wz = x + tx, z + tz
    if wx.min() < 1 or wz.min() < 1 or wx.max() >= params.world_xz - 1 or wz.max() >= params.world_xz - 1:
        raise InputError(f"the model ({occupancy.shape[2]} wide) does not fit a {params.world_xz}-voxel world")
    if y.max() >= params.world_y - 1:
        raise InputError(f"the model is {int(y.max()) + 1} voxels tall but the world only {params.world_y}")
    vehicle = np.stack([wx, y, wz], axis=1).astype(np.int64)
    centre = (int(wx.min()) + half[0], half[1], int(wz.min()) + half[2])
    return vehicle, (int(tx), 0, int(tz)), centre


def _sobel(density: np.ndarray, at: np.ndarray) -> np.ndarray:
    """The code's Sobel gradient (dx, dy, dz) float32 at voxels ``at`` (n, 3) of a [x, y, z]
    volume (reads outside the volume are 0): per axis, sum of w_a w_b (D[+1] - D[-1]) over the
    3 x 3 neighbours across it (w = 1, 2, 1), / 16. On the ground row (y == 0) the terms
    at y - 1 are left out: dx and dz sum the y and y + 1 rows / 12, dy only adds the y + 1
    plane / 32 (nothing subtracted), as the code does."""
    d = np.pad(density.astype(np.int64), 1)
    p = np.asarray(at, np.int64) + 1
    ground = at[:, 1] == 0
    w = (1, 2, 1)
    out = np.empty((len(at), 3), np.float32)
    for axis in range(3):
        o1, o2 = (a for a in range(3) if a != axis)
        full = np.zeros(len(at), np.int64)
        gsum = np.zeros(len(at), np.int64)
        for i in range(3):
            for j in range(3):
                q = p.copy()
                q[:, o1] += i - 1
                q[:, o2] += j - 1
                hi, lo = q.copy(), q.copy()
                hi[:, axis] += 1
                lo[:, axis] -= 1
                vhi, vlo = d[hi[:, 0], hi[:, 1], hi[:, 2]], d[lo[:, 0], lo[:, 1], lo[:, 2]]
                full += w[i] * w[j] * (vhi - vlo)
                if axis == 1:
                    gsum += w[i] * w[j] * vhi
                elif (q[:, 1] >= p[:, 1]).all():  # this term's row is y or y + 1
                    gsum += w[i] * w[j] * (vhi - vlo)
        scale = np.float32(1.0) / np.float32(32 if axis == 1 else 12)
        out[:, axis] = np.where(
            ground,
            scale * gsum.astype(np.float32),
            (np.float32(1.0) / np.float32(16)) * full.astype(np.float32),
        )
    return out


def qt_normalized(v: np.ndarray) -> np.ndarray:
    """QVector3D::normalize on float32 rows: the squared length in double; left as is when it
    is within 1e-12 of 1 or of 0; else each component is divided in double by the root and
    stored as float32."""
    v = np.asarray(v, np.float32)
    d = v.astype(np.float64)
    length2 = np.sum(d * d, axis=1)
    change = (np.abs(length2 - 1.0) > 1e-12) & (np.abs(length2) > 1e-12)
    out = v.copy()
    out[change] = (d[change] / np.sqrt(length2[change])[:, None]).astype(np.float32)
    return out


def pub1_world(occupancy: np.ndarray, params: Pub1Params = Pub1Params()) -> Pub1World:
    """Everything of the Pub1 code that does not depend on a random draw (module docstring)."""
    vehicle, translation, centre = _vehicle_voxels(occupancy, params)
    dims = (params.world_xz, params.world_y, params.world_xz)
    density = np.zeros(dims, np.uint8)
    density[vehicle[:, 0], vehicle[:, 1], vehicle[:, 2]] = VEHICLE
    y_min, y_max = int(vehicle[:, 1].min()), int(vehicle[:, 1].max())
    nb = vehicle[:, None, :] + OFFSETS[None, :, :]  # (V, 26, 3): vehicle-major, the code's loop order
    nb = nb.reshape(-1, 3)
    visited = nb[:, 1] >= 0
    visited[visited] = density[nb[visited, 0], nb[visited, 1], nb[visited, 2]] != VEHICLE
    shell = nb[visited]
    density[shell[:, 0], shell[:, 1], shell[:, 2]] = SHELL
    band = (shell[:, 1] >= y_min + params.y_low_offset) & (shell[:, 1] <= y_max - params.y_high_offset)
    entries = shell[band]
    if len(entries) == 0:
        raise InputError(
            f"no shell voxel lies within y in [{y_min + params.y_low_offset}, {y_max - params.y_high_offset}]: "
            "the model is too flat for the Pub1 band"
        )
    normals = qt_normalized(-_sobel(density, entries))
    vertical = (normals[:, 0] == 0) & (normals[:, 2] == 0) & (np.abs(normals[:, 1]) == 1)
    n_boundary = len(entries)
    entries, normals = entries[~vertical], normals[~vertical]
    # control points: empty voxels (neither vehicle nor shell) of the solid sphere segment, x, z, y order
    X, Z, Y = np.meshgrid(np.arange(dims[0]), np.arange(dims[2]), np.arange(dims[1]), indexing="ij")
    cx, cy, cz = centre
    dist = np.sqrt((cx - X).astype(np.float64) ** 2 + (cy - Y) ** 2 + (cz - Z) ** 2)
    free = density.transpose(0, 2, 1) == 0  # [x, z, y]
    keep = free & (dist < params.sphere_radius) & (y_min <= Y) & (y_max >= Y)
    bx, bz, by = np.nonzero(keep)
    background = np.stack([bx, by, bz], axis=1).astype(np.int64)
    return Pub1World(
        vehicle,
        density,
        entries,
        normals,
        background,
        centre,
        translation,
        y_min,
        y_max,
        n_boundary,
        int(vertical.sum()),
    )


def pub1_draws(world: Pub1World, params: Pub1Params) -> tuple[np.ndarray, np.ndarray]:
    """The two Bernoulli samplings (kept entries (E,) bool, kept background voxels (B,) bool)."""
    E, B = len(world.entries), len(world.background)
    if params.streams == "shared":
        u = np.random.default_rng(params.seed).random(max(E, B))
        return u[:E] < params.position_probability, u[:B] < params.point_probability
    a, b = (np.random.default_rng(s) for s in np.random.SeedSequence(params.seed).spawn(2))
    return a.random(E) < params.position_probability, b.random(B) < params.point_probability


def pub1_from_grid(occupancy: np.ndarray, params: Pub1Params = Pub1Params()):
    """Build the Pub1 instance of a [z, y, x] occupancy grid (y up), as the Pub1 code did."""
    timer = StepTimer()
    world = pub1_world(occupancy, params)
    timer.lap("world")
    drawn, keep_point = pub1_draws(world, params)
    # a zero normal (a shell voxel where the density is flat) defines no pyramid: normalizing a
    # zero vector on the GPU gives NaN planes, which hold no point, so the entry is drawn but
    # can see nothing (the published coverages rule out the other reading, zero planes that
    # hold every point); it is not made a candidate position
    zero = ~np.any(world.normals != 0, axis=1)
    keep_entry = drawn & ~zero
    if not keep_entry.any() or not keep_point.any():
        raise InputError(
            f"seed {params.seed} kept {int(keep_entry.sum())} candidate positions and {int(keep_point.sum())} "
            "control points: nothing to optimize (raise the probabilities or change the seed)"
        )
    orientations = Pub1CodeNine(params.fov_half_deg)
    normals = world.normals[keep_entry]
    nine = orientations.all(world.normals)  # (9, E, 3)
    copies = (np.abs(nine[1:5] - nine[0][None]).max(axis=(0, 2)) == 0) | (
        np.abs(nine[5:9] - nine[0][None]).max(axis=(0, 2)) == 0
    )  # four rotations about the normal itself: four identical copies of it
    positions = world.entries[keep_entry].astype(np.float64)
    points = world.background[keep_point].astype(np.float64)
    timer.lap("sampling")
    half = float(np.float32(params.z_far) * np.tan(np.float32(math.radians(params.fov_half_deg)), dtype=np.float32))
    frustum = (float(params.z_far), half, half)
    model = PyramidModel(
        positions,
        normals.astype(np.float64),
        orientations,
        world.vehicle.astype(np.float64),
        points,
        frustum,
        None,
        0,
        plane_tolerance(params.tol, params.on_plane),
    )
    vis, cols = build_pyramid_instance(model)
    timer.lap("visibility")
    used = asdict(params)
    used.update(frustum=list(frustum), self_limit=None, cov_min=0)
    occ_zyx = np.zeros((params.world_xz, params.world_y, params.world_xz), bool)
    occ_zyx[world.vehicle[:, 2], world.vehicle[:, 1], world.vehicle[:, 0]] = True
    frame = {
        "units": "voxel",
        "up_axis": "y",
        "metres_per_unit": 0.25,
        "translation": list(world.translation),
        "world_dims_xyz": [params.world_xz, params.world_y, params.world_xz],
        "centre_xz": [world.centre[0], world.centre[2]],
        "object_centre": list(world.centre),
    }
    counts = {
        "n_occupied": len(world.vehicle),
        "n_boundary_entries": world.n_boundary_entries,
        "n_boundary_unique": len(np.unique(world.entries, axis=0)) if len(world.entries) else 0,
        "n_erased_vertical": world.n_erased_vertical,
        "n_entries": len(world.entries),
        "n_entries_with_identical_copies": int(copies.sum()),
        "n_background": len(world.background),
        "n_zero_normals": int(zero.sum()),
        "n_drawn_entries": int(drawn.sum()),
        "n_kept_entries": int(keep_entry.sum()),
        "n_kept_unique_voxels": len(np.unique(positions, axis=0)),
        "n_kept_entries_with_identical_copies": int(copies[keep_entry].sum()),
    }
    return assemble_instance("pub1", used, frame, model, vis, cols, counts, timer, occupancy_surface(occ_zyx))
