"""The ``physical`` profile: metric units, unit surface normals, a yaw/pitch grid of
orientations, a camera from fields of view or intrinsics, control points on a ground ring
or bowl with optional weights, and true per-point occlusion by ray casting.

Pipeline (all in the vehicle frame: metres, z up, footprint centred, ground z = 0):
  1. candidate mounts on the vehicle's surface (:mod:`cpo.generators.mounts`);
  2. orientations: a yaw/pitch grid around each mount's heading, views into the mount
     surface dropped (:func:`cpo.generators.mounts.mount_orientations`);
  3. line of sight: a point can be seen from a mount if the segment between them does not
     hit the vehicle (cast once per mount and point, :mod:`cpo.generators.occlusion`);
  4. poses: a pose sees the points in its field of view and range that its mount has in
     sight (:mod:`cpo.generators.field_of_view`); it must see at least cov_min points, and
     the vehicle may fill at most self_max_fraction of its image.
"""

from __future__ import annotations

import tempfile
from dataclasses import asdict, dataclass, field

import numpy as np

from cpo.core.atomic import owned_prefix, remove_orphans
from cpo.core.errors import InputError
from cpo.core.instance import Instance
from cpo.core.paths import instance_dir
from cpo.core.timing import StepTimer

from .camera_model import CameraModel
from .control_points import PointsSpec, control_points
from .filters import cov_min_rule
from .mesh_io import load_mesh, part_mesh, voxelize
from .mesh_parts import mountable_parts
from .mounts import MountSpec, mount_orientations, shell_mounts
from .orientations import OrientationSpec, normalize
from .pose_blocks import blocks_on_dask, pose_block
from .raycast import RayCaster
from .tables import points_table, poses_table, positions_table

FEW_MOUNTS = 40  # fewer candidate mounts than this is worth a word

__all__ = ["MountSpec", "OrientationSpec", "PhysicalParams", "physical_from_mesh", "physical_instance"]


@dataclass(frozen=True)
class PhysicalParams:
    """Everything the physical profile uses; see the module docstring."""

    camera: CameraModel = field(default_factory=CameraModel)
    mounts: MountSpec = field(default_factory=MountSpec)
    orientations: OrientationSpec = field(default_factory=OrientationSpec)
    points: PointsSpec = field(default_factory=PointsSpec)
    n_cameras: int = 5
    cov_min: int | None = None
    cov_min_factor: float = 0.25
    self_max_fraction: float = 0.3
    self_samples: tuple[int, int] = (8, 6)
    occlusion: bool = True
    ray_backend: str = "auto"

    def __post_init__(self):
        if self.n_cameras < 1:
            raise InputError(f"n_cameras must be >= 1, got {self.n_cameras}")
        if not (0 <= self.self_max_fraction <= 1):
            raise InputError(f"self_max_fraction must be in [0, 1], got {self.self_max_fraction}")
        if self.cov_min is not None and self.cov_min < 0:
            raise InputError(f"cov_min must be >= 0, got {self.cov_min}")
        if min(self.self_samples) < 1:
            raise InputError(f"self_samples must be positive, got {self.self_samples}")


def physical_instance(
    mesh_vertices: np.ndarray,
    mesh_faces: np.ndarray,
    occupancy: np.ndarray,
    grid_origin: np.ndarray,
    pitch: float,
    params: PhysicalParams = PhysicalParams(),
    timer: StepTimer | None = None,
    extra_meta: dict | None = None,
    client=None,
    face_mountable: np.ndarray | None = None,
    face_part: np.ndarray | None = None,
):
    """Build a physical-profile instance.

    mesh_vertices (V, 3), mesh_faces (F, 3): the vehicle surface in metres (z up, ground
    z = 0); occupancy: [z, y, x] bool grid of the vehicle with voxel (0, 0, 0) centred at
    ``grid_origin`` and voxel size ``pitch`` (the mount spacing). client: a
    distributed.Client to build the line of sight and the poses as Dask tasks of mount
    blocks (:mod:`cpo.generators.pose_blocks`; the same instance as the serial build).
    face_mountable: (F,) bool, the faces cameras may be mounted on (None: all; every face
    occludes); face_part: (F,) the part of each face (recorded per mount position).
    """

    timer = timer or StepTimer()
    verts = np.asarray(mesh_vertices, dtype=np.float64)
    faces = np.asarray(mesh_faces, dtype=np.int64)
    caster = RayCaster(verts, faces, backend=params.ray_backend)
    tri = verts[faces]
    face_normals = normalize(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]))
    mounts = shell_mounts(occupancy, grid_origin, pitch, caster, params.mounts, face_normals, face_mountable)
    timer.lap("mounts")
    lo, hi = verts.min(0), verts.max(0)
    half_extent = (max(abs(lo[0]), abs(hi[0])), max(abs(lo[1]), abs(hi[1])))
    points, weights = control_points(params.points, half_extent, float(hi[2]))
    timer.lap("control_points")
    orient = mount_orientations(mounts, params.orientations)
    timer.lap("orientations")
    cov_min = (
        params.cov_min
        if params.cov_min is not None
        else cov_min_rule(len(points), params.n_cameras, params.cov_min_factor)
    )
    kept, dask_report = _visible_poses(mounts, orient, points, params, caster, cov_min, verts, faces, client)
    occ_counts = {k: kept.counts.pop(k) for k in ("n_pairs_in_range", "n_pairs_occluded")}
    timer.lap("visibility")
    cols, extra = _pose_columns(mounts, orient, kept)
    counts = dict(mounts.counts) | occ_counts | kept.counts
    counts |= {
        "n_positions": len(mounts.positions),
        "n_orientations": orient.count,
        "n_candidate_poses": int(len(mounts.positions) * orient.count),
        "n_poses": len(kept.pos_ids),
        "n_points": len(points),
        "nnz": int(kept.matrix.nnz),
        "n_coverable_points": int((np.diff(kept.matrix.tocsr().indptr) > 0).sum()),
        "total_weight": float(weights.sum()),
    }
    meta = _meta(params, cov_min, caster, hi - lo, counts, timer)
    if dask_report is not None:
        meta["built_on_dask"] = dask_report
    meta.update(extra_meta or {})
    if len(mounts.positions) < FEW_MOUNTS:
        meta.setdefault("mount_parts", {"parts": [], "notes": []}).setdefault("notes", []).append(
            f"only {len(mounts.positions)} candidate mounts at a spacing of {pitch:g} m on a vehicle "
            f"{max(hi[:2] - lo[:2]):.3g} m long: check its size (-s length=, -s unit=) or use a finer -s spacing="
        )
    return Instance(
        poses_table(cols, kept.matrix, extra),
        points_table(points, weights),
        kept.matrix,
        positions_table(
            mounts.positions, mounts.normals, None if face_part is None else np.asarray(face_part)[mounts.faces]
        ),
        meta,
        (verts, faces),
    )


def _visible_poses(mounts, orient, points, params, caster, cov_min, verts, faces, client):
    """Steps 3 and 4 for every mount: serially, or on Dask in blocks of mounts."""
    if client is None:
        return pose_block(mounts, orient, points, params, caster, cov_min, 0, len(mounts.positions)), None
    root = instance_dir()
    root.mkdir(parents=True, exist_ok=True)
    remove_orphans(root, ".visibility-parts-")  # what a killed build on Dask left
    with tempfile.TemporaryDirectory(prefix=owned_prefix(".visibility-parts-"), dir=root) as parts:
        return blocks_on_dask(client, verts, faces, mounts, orient, points, params, cov_min, parts)


def _pose_columns(mounts, orient, kept) -> tuple[dict, dict]:
    """The poses table's geometry columns and its extra columns (yaw, pitch, self share)."""
    p, k = kept.pos_ids, kept.ks
    cols = {
        "candidate_id": k * len(mounts.positions) + p,
        "position_id": p,
        "orientation": k,
        "pos": mounts.positions[p],
        "view": orient.views[p, k],
        "up": orient.ups[p, k],
        "right": orient.rights[p, k],
        "normal": mounts.normals[p],
    }
    extra = {
        "yaw_deg": np.rad2deg(orient.heading[p, k]) % 360.0,
        "yaw_offset_deg": orient.yaw_offset_deg[k],
        "pitch_deg": orient.pitch_deg[k],
        "self_fraction": kept.self_fraction,
    }
    return cols, extra


def _meta(params: PhysicalParams, cov_min: int, caster, extents, counts: dict, timer: StepTimer) -> dict:
    """The metadata of a physical instance: parameters used, its rule, frame, counts."""
    used = asdict(params)
    used["cov_min"] = cov_min
    return {
        "profile": "physical",
        "variant": "physical",
        "params": used,
        "rule": {
            "kind": "physical-raycast",
            "camera": asdict(params.camera),
            "occlusion": bool(params.occlusion),
            "ray_backend": caster.backend,
        },
        "frame": {
            "units": "m",
            "up_axis": "z",
            "metres_per_unit": 1.0,
            "ray_backend": caster.backend,
            "vehicle_extents_m": [float(e) for e in extents],
        },
        "counts": counts,
        "timings_s": dict(timer.times),
    }


def on_surface(mesh, surface: str, tol: float) -> np.ndarray:
    """(F,) bool: the faces of the normalized vehicle ``mesh`` whose centre lies within
    ``tol`` of the mesh file ``surface`` (given in the vehicle file's coordinates, brought
    into the vehicle frame by the same transform)."""
    to_vehicle = (mesh.metadata or {}).get("to_vehicle")
    if to_vehicle is None:
        raise InputError("a mountable surface (mounts.surface) needs a vehicle given as a mesh file")
    surf = load_mesh(surface)
    v = np.asarray(surf.vertices) @ np.asarray(to_vehicle)[:3, :3].T + np.asarray(to_vehicle)[:3, 3]
    caster = RayCaster(v, np.asarray(surf.faces, np.int64))
    centres = np.asarray(mesh.triangles_center)
    closest, _ = caster.closest_points(centres)
    near = np.linalg.norm(closest - centres, axis=1) <= tol
    if not near.any():
        raise InputError(
            f"mounts.surface {surface}: no face of the vehicle lies within {tol:g} m of it; is it in the "
            "vehicle file's coordinates and units?"
        )
    return near


def physical_from_mesh(mesh, params: PhysicalParams = PhysicalParams(), extra_meta: dict | None = None, client=None):
    """Physical-profile instance of a normalized vehicle mesh (metres, z up, ground z = 0);
    client: build the poses on Dask (see :func:`physical_instance`)."""

    timer = StepTimer()
    pitch = params.mounts.spacing_m
    parts = part_mesh(mesh)
    ok, notes = mountable_parts(parts, params.mounts.parts, params.mounts.exclude_parts)
    face_ok = None if ok.all() else ok[parts.face_part]
    if params.mounts.surface:
        near = on_surface(mesh, params.mounts.surface, 0.5 * pitch)
        notes.append(f"cameras only within {0.5 * pitch:g} m of {params.mounts.surface} ({int(near.sum())} faces)")
        face_ok = near if face_ok is None else face_ok & near
    occ, origin = voxelize(mesh, pitch, fill=True)
    if not occ.any():
        raise InputError("the mesh voxelizes to an empty grid; is the mount spacing larger than the vehicle?")
    timer.lap("voxelize")
    meta = dict(extra_meta or {})
    meta["mount_parts"] = {
        "parts": [{"name": n, "mountable": bool(o)} for n, o in zip(parts.names, ok, strict=True)],
        "notes": notes,
    }
    return physical_instance(
        np.asarray(mesh.vertices),
        np.asarray(mesh.faces),
        occ,
        origin,
        pitch,
        params,
        timer,
        meta,
        client,
        face_mountable=face_ok,
        face_part=parts.face_part if len(parts.names) > 1 else None,
    )
