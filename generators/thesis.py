"""The ``thesis`` profile: the discrete model exactly as the thesis ran it (Pub2).

Voxel grid -> world placement -> 26-neighbour shell with un-normalized Sobel normals ->
97 orientations (5 degree cross up to +-120 degrees) -> five-plane pyramids -> cov_self
against the occupied voxels and cov_min on the sampled bowl points. Poses are kept in the
thesis's k-major order (all positions for k = 0, then k = 1, ...). See
``../shared/spec/thesis-discrete-model.md`` sections 2-7.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from cpo.core.errors import InputError
from cpo.core.instance import Instance
from cpo.core.timing import StepTimer

from .filters import cov_min_rule
from .frustum import DEFAULT_TOL, plane_tolerance, pyramid_planes
from .orientations import Y_UP, ThesisCross, camera_frame, check_thesis_steps
from .pyramid_visibility import PoseVisibility, pyramid_visibility
from .tables import points_table, poses_table, positions_table
from .thesis_grid import (
    BOWL_RADII,
    FRUSTUM,
    SUBSAMPLE,
    WORLD_XZ,
    bowl_points,
    occupancy_surface,
    place_in_world,
    shell_normals,
    size_class,
)


@dataclass(frozen=True)
class ThesisParams:
    """Parameters of the thesis profile; ``None`` means the thesis's value for the grid size.

    n_cameras: n of cov_min = int(cov_min_factor * J / n_cameras).
    step_deg, steps: rotation cross (Phi = 1 + 4 * steps orientations).
    frustum: (z_far, h_far, v_far) in voxels.
    bowl_radii: (top a1, ground a2) in voxels; subsample: keep every k-th bowl point.
    self_limit: largest number of vehicle voxels allowed inside a pyramid (cov_self).
    cov_min: smallest number of control points a pose must see (None: the rule above).
    tol: plane tolerance; on_plane: whether points exactly on a plane count as inside
        (the thesis's inclusive test, default) or outside (a strict test).
    bowl_float32: evaluate the bowl's radii and distances in single precision as the
        thesis's C++ code did (default; it decides a few points on the bowl's edges, and
        with them the mining truck's greedy 345/405 of Pub2 Table 3).
    """

    n_cameras: int = 5
    step_deg: float = 5.0
    steps: int = 24
    frustum: tuple[float, float, float] | None = None
    bowl_radii: tuple[float, float] | None = None
    subsample: int | None = None
    self_limit: int = 0
    cov_min: int | None = None
    cov_min_factor: float = 0.7
    tol: float = DEFAULT_TOL
    on_plane: str = "inside"
    bowl_float32: bool = True

    @property
    def signed_tol(self) -> float:
        return plane_tolerance(self.tol, self.on_plane)

    def __post_init__(self):
        if self.n_cameras < 1:
            raise InputError(f"n_cameras must be >= 1, got {self.n_cameras}")
        if not (0 < self.step_deg <= 180) or self.steps < 0:
            raise InputError(
                f"rotation step must be in (0, 180] degrees and steps >= 0, got {self.step_deg}, {self.steps}"
            )
        check_thesis_steps(self.step_deg, self.steps)
        if self.frustum is not None and (len(self.frustum) != 3 or min(self.frustum) <= 0):
            raise InputError(f"frustum must be three positive numbers (z_far, h_far, v_far), got {self.frustum}")
        if self.subsample is not None and self.subsample < 1:
            raise InputError(f"subsample must be >= 1, got {self.subsample}")
        if self.self_limit < 0:
            raise InputError(f"self_limit must be >= 0, got {self.self_limit}")
        if self.cov_min is not None and self.cov_min < 0:
            raise InputError(f"cov_min must be >= 0, got {self.cov_min}")
        plane_tolerance(self.tol, self.on_plane)


@dataclass(frozen=True)
class PyramidModel:
    """Everything the pyramid visibility step needs.

    positions, normals: (N, 3) candidate positions and primary directions; orientations:
    an orientation set (``ThesisCross``, ``Pub1CodeNine``: ``count``, ``all(d0)`` -> (K, n, 3),
    ``pick(d0, k)`` -> (n, 3)); occluders: (V, 3) vehicle points for cov_self; points:
    (J, 3) control points; frustum: (z_far, h_far, v_far); self_limit, cov_min: the
    filters; tol: signed plane tolerance. Pose (k, i) has candidate id k * N + i.
    """

    positions: np.ndarray
    normals: np.ndarray
    orientations: object
    occluders: np.ndarray
    points: np.ndarray
    frustum: tuple[float, float, float]
    self_limit: int
    cov_min: int
    tol: float

    @property
    def n_positions(self) -> int:
        return len(self.positions)

    def planes_for(self, first: int, stop: int) -> tuple[np.ndarray, np.ndarray]:
        """Pyramids (n, 5, 4) and candidate ids (n,) of all orientations at positions [first, stop)."""
        dirs = self.orientations.all(self.normals[first:stop])  # (K, m, 3)
        p = np.broadcast_to(self.positions[first:stop], dirs.shape)
        planes = pyramid_planes(p.reshape(-1, 3), dirs.reshape(-1, 3), *self.frustum)
        ids = (np.arange(dirs.shape[0])[:, None] * self.n_positions + np.arange(first, stop)[None, :]).ravel()
        return planes, ids

    def rule_meta(self) -> dict:
        """The coverage rule of this model, as an instance's metadata records it
        (:func:`cpo.generators.rules.rule_of` rebuilds the rule from it)."""
        return {
            "kind": "thesis-pyramid",
            "frustum": [float(v) for v in self.frustum],
            "self_limit": None if self.self_limit is None else int(self.self_limit),
            "cov_min": int(self.cov_min),
            "tol": float(self.tol),
            "world_up": "y",
            "orientations": self.orientations.describe(),
        }

    def views_of(self, candidate_ids: np.ndarray) -> np.ndarray:
        """(n, 3) view vectors of the given candidate poses."""
        ids = np.asarray(candidate_ids, dtype=np.int64)
        return self.orientations.pick(self.normals[ids % self.n_positions], ids // self.n_positions)


def build_pyramid_instance(model: PyramidModel, description: str = "visibility") -> tuple[PoseVisibility, dict]:
    """Test every pose of ``model``; return the visibility and the kept poses' columns."""
    vis = pyramid_visibility(
        model.n_positions,
        model.planes_for,
        model.occluders,
        model.points,
        self_limit=model.self_limit,
        cov_min=model.cov_min,
        tol=model.tol,
        description=description,
    )
    pos_idx = vis.candidates % model.n_positions
    view = model.views_of(vis.candidates)
    right, up = camera_frame(view, Y_UP)
    cols = {
        "candidate_id": vis.candidates,
        "position_id": pos_idx,
        "orientation": vis.candidates // model.n_positions,
        "pos": model.positions[pos_idx],
        "view": view,
        "up": up,
        "right": right,
        "normal": model.normals[pos_idx],
    }
    return vis, cols


def thesis_model(occupancy: np.ndarray, params: ThesisParams = ThesisParams()) -> tuple[PyramidModel, dict]:
    """The thesis (Pub2) pyramid model of a cubic [z, y, x] occupancy grid, and what the
    instance's metadata records about it (used parameters, frame, counts, timings)."""
    timer = StepTimer()
    size = size_class(occupancy)
    world = place_in_world(occupancy, WORLD_XZ[size])
    timer.lap("place")
    positions, normals, shell_counts = shell_normals(world)
    timer.lap("shell_normals")
    a1, a2 = params.bowl_radii or BOWL_RADII[size]
    height = int(0.75 * world.dims_xyz[1])
    bowl = bowl_points(world.dilated, world.centre, a1, a2, height, float32=params.bowl_float32)
    step = params.subsample or SUBSAMPLE[size]
    points = bowl[::step]
    timer.lap("control_points")
    frustum = tuple(float(v) for v in (params.frustum or FRUSTUM[size]))
    cov_min = (
        params.cov_min
        if params.cov_min is not None
        else cov_min_rule(len(points), params.n_cameras, params.cov_min_factor)
    )
    oz, oy, ox = np.nonzero(world.occupied)
    occluders = np.stack([ox, oy, oz], axis=1).astype(np.float64)
    model = PyramidModel(
        positions,
        normals,
        ThesisCross(params.step_deg, params.steps),
        occluders,
        points,
        frustum,
        params.self_limit,
        cov_min,
        params.signed_tol,
    )
    used = asdict(params)
    used.update(
        frustum=list(frustum), bowl_radii=[a1, a2], subsample=step, cov_min=cov_min, size=size, bowl_height=height
    )
    vehicle = occupancy_surface(world.occupied)
    timer.lap("vehicle_surface")
    info = {
        "params": used,
        "frame": {
            "units": "voxel",
            "up_axis": "y",
            "metres_per_unit": 8.0 / size,
            "translation": list(world.translation),
            "world_dims_xyz": list(world.dims_xyz),
            "centre_xz": list(world.centre),
        },
        "counts": {
            "n_occupied": int(world.occupied.sum()),
            "n_boundary": shell_counts["n_boundary"],
            "n_bowl_points": len(bowl),
        },
        "timer": timer,
        "vehicle": vehicle,
    }
    return model, info


def thesis_from_grid(occupancy: np.ndarray, params: ThesisParams = ThesisParams()):
    """Build a thesis-profile (Pub2) instance from a cubic [z, y, x] occupancy grid.

    Returns an :class:`cpo.core.instance.Instance` whose meta holds the parameters
    as used (per-size values filled in), counts and step timings; the caller adds the
    name and the source.
    """
    model, info = thesis_model(occupancy, params)
    vis, cols = build_pyramid_instance(model)
    info["timer"].lap("visibility")
    return assemble_instance(
        "pub2", info["params"], info["frame"], model, vis, cols, info["counts"], info["timer"], info["vehicle"]
    )


def assemble_instance(
    variant: str,
    params: dict,
    frame: dict,
    model: PyramidModel,
    vis: PoseVisibility,
    cols: dict,
    counts: dict,
    timer: StepTimer,
    vehicle=None,
):
    """The Instance of a pyramid-model run, with the standard counts added to ``counts``."""

    positions, normals, points = model.positions, model.normals, model.points
    counts = dict(counts)
    counts.update(
        {
            "n_positions": len(positions),
            "n_orientations": int(model.orientations.count),
            "n_candidate_poses": int(vis.n_candidates),
            "rejected_self": vis.rejected_self,
            "rejected_coverage": vis.rejected_coverage,
            "n_poses": len(vis.candidates),
            "n_points": len(points),
            "nnz": int(vis.matrix.nnz),
            "n_coverable_points": int((np.diff(vis.matrix.tocsr().indptr) > 0).sum()),
        }
    )
    meta = {
        "profile": "thesis",
        "variant": variant,
        "params": params,
        "rule": model.rule_meta(),
        "frame": frame,
        "counts": counts,
        "timings_s": dict(timer.times),
    }
    return Instance(
        poses_table(cols, vis.matrix),
        points_table(points),
        vis.matrix,
        positions_table(positions, normals),
        meta,
        vehicle,
        occluders=model.occluders,
    )
