"""Candidate camera mounts of the physical profile, and the orientations tried at each.

Mounts: the 26-neighbour shell of the vehicle voxelized at the mount spacing, snapped onto
the surface (closest point) and pushed out by a small offset, with unit normals from the
mesh (oriented outwards) or from the grid's Sobel gradient. Orientations: heading = the
normal's azimuth (or the direction away from the vehicle centre for roof mounts) plus yaw
offsets, times pitch angles below the horizon; views looking into the mount surface are
marked invalid.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from cpo.core.errors import InputError

from .mesh_parts import WHEEL_PATTERNS
from .orientations import OrientationSpec, normalize, view_from_yaw_pitch
from .raycast import RayCaster
from .thesis_grid import sobel_kernels


@dataclass(frozen=True)
class MountSpec:
    """spacing_m: voxel pitch of the candidate shell (about the distance between mounts);
    offset_m: how far in front of the surface the camera sits; min/max_height_m: allowed
    mount heights; max_down_deg: how far below horizontal a mount normal may point;
    normals: "mesh" (face normals, oriented outwards) or "grid" (unit Sobel gradient);
    parts: glob patterns of the parts cameras may be mounted on (part names, node paths or
    materials; empty: every part); exclude_parts: patterns of parts without cameras unless
    ``parts`` names them (default: wheels, tyres and tracks); keep_out: regions without
    cameras in vehicle coordinates (metres), "box:x0,y0,z0,x1,y1,z1" or
    "sphere:x,y,z,r", separated by ";"; surface: a mesh file of the surface cameras may be
    mounted on, in the vehicle file's coordinates (a face of the vehicle within half the
    spacing of it takes cameras). Parts without cameras still occlude."""

    spacing_m: float = 0.25
    offset_m: float = 0.02
    min_height_m: float = 0.3
    max_height_m: float | None = None
    max_down_deg: float = 30.0
    normals: str = "mesh"
    parts: tuple[str, ...] = ()
    exclude_parts: tuple[str, ...] = WHEEL_PATTERNS
    keep_out: str = ""
    surface: str = ""

    def __post_init__(self):
        if not self.spacing_m > 0 or self.offset_m < 0:
            raise InputError(f"mount spacing must be > 0 and offset >= 0, got {self.spacing_m}, {self.offset_m}")
        if self.max_height_m is not None and self.max_height_m < self.min_height_m:
            raise InputError(f"max mount height {self.max_height_m} is below the minimum {self.min_height_m}")
        if self.normals not in ("mesh", "grid"):
            raise InputError(f"normals must be 'mesh' or 'grid', got {self.normals!r}")
        if not (0 <= self.max_down_deg <= 90):
            raise InputError(f"max_down_deg must be in [0, 90], got {self.max_down_deg}")
        keep_out_regions(self.keep_out)  # refuses a malformed region


def keep_out_regions(text: str) -> list[tuple[str, np.ndarray]]:
    """The keep-out regions of ``text`` ("box:x0,y0,z0,x1,y1,z1;sphere:x,y,z,r") as
    (kind, numbers) pairs."""
    out = []
    for item in filter(None, (t.strip() for t in str(text or "").split(";"))):
        kind, _, nums = item.partition(":")
        want = {"box": 6, "sphere": 4}.get(kind.strip().lower())
        try:
            v = np.array([float(x) for x in nums.split(",")])
        except ValueError:
            v = np.zeros(0)
        if want is None or len(v) != want or not np.all(np.isfinite(v)):
            raise InputError(
                f"keep-out region {item!r}: expected box:x0,y0,z0,x1,y1,z1 or sphere:x,y,z,r (metres, vehicle frame)"
            )
        if kind.strip().lower() == "sphere" and v[3] <= 0:
            raise InputError(f"keep-out region {item!r}: the radius must be > 0")
        out.append((kind.strip().lower(), v))
    return out


def in_keep_out(points: np.ndarray, text: str) -> np.ndarray:
    """(N,) bool: which of the (N, 3) points lie in a keep-out region of ``text``."""
    inside = np.zeros(len(points), bool)
    for kind, v in keep_out_regions(text):
        if kind == "box":
            lo, hi = np.minimum(v[:3], v[3:]), np.maximum(v[:3], v[3:])
            inside |= np.all((points >= lo) & (points <= hi), axis=1)
        else:
            inside |= np.linalg.norm(points - v[:3], axis=1) <= v[3]
    return inside


@dataclass(frozen=True)
class Mounts:
    """positions: (N, 3) camera positions; normals: (N, 3) unit outward normals;
    headings: (N,) radians, the azimuth orientations are measured from; faces: (N,) the
    mesh face each mount sits on."""

    positions: np.ndarray
    normals: np.ndarray
    headings: np.ndarray
    counts: dict
    faces: np.ndarray | None = None


def shell_mounts(
    occupancy: np.ndarray,
    origin: np.ndarray,
    pitch: float,
    caster: RayCaster,
    spec: MountSpec,
    face_normals: np.ndarray | None,
    face_mountable: np.ndarray | None = None,
) -> Mounts:
    """Candidate mounts from a [z, y, x] z-up occupancy grid with voxel (0,0,0) centred at
    ``origin`` and voxel size ``pitch`` (see the module docstring, step 1); a mount whose
    nearest face is not ``face_mountable`` (F,) or that lies in a keep-out region is
    dropped."""
    occ = np.pad(np.asarray(occupancy, dtype=bool), 2)
    origin = np.asarray(origin, dtype=np.float64) - 2 * pitch
    dil = ndimage.binary_dilation(occ, structure=np.ones((3, 3, 3), bool))
    shell = dil & ~occ
    sz, sy, sx = np.nonzero(shell)
    grads = [ndimage.correlate(dil.astype(np.int32), k, mode="nearest") for k in sobel_kernels()]  # gz, gy, gx
    g = np.stack([grads[2][sz, sy, sx], grads[1][sz, sy, sx], grads[0][sz, sy, sx]], axis=1).astype(np.float64)
    grid_normal = normalize(-g)
    centres = origin + pitch * np.stack([sx, sy, sz], axis=1)
    counts = {"n_shell": len(centres)}
    surface, tri = caster.closest_points(centres)
    gap = np.linalg.norm(centres - surface, axis=1)
    near = gap <= 1.5 * math.sqrt(3) * pitch  # cavity shells and stray voxels are far from the surface
    if spec.normals == "mesh" and face_normals is not None:
        n = face_normals[tri]
        outward = np.where(
            np.linalg.norm(grid_normal, axis=1, keepdims=True) > 0, grid_normal, normalize(centres - surface)
        )
        n = np.where(np.sum(n * outward, axis=1, keepdims=True) < 0, -n, n)
    else:
        n = grid_normal
    n = normalize(n)
    ok = near & (np.linalg.norm(n, axis=1) > 0.5)
    mount = surface + spec.offset_m * n
    ok &= mount[:, 2] >= spec.min_height_m
    if spec.max_height_m is not None:
        ok &= mount[:, 2] <= spec.max_height_m
    ok &= n[:, 2] >= -math.sin(math.radians(spec.max_down_deg)) - 1e-12
    counts["dropped_far_from_surface"] = int((~near).sum())
    if face_mountable is not None:
        on_part = np.asarray(face_mountable, bool)[tri]
        counts["dropped_on_excluded_parts"] = int((ok & ~on_part).sum())
        ok &= on_part
    if spec.keep_out:
        kept_out = in_keep_out(mount, spec.keep_out)
        counts["dropped_in_keep_out"] = int((ok & kept_out).sum())
        ok &= ~kept_out
    mount, n, tri = mount[ok], n[ok], tri[ok]
    # several shell voxels snap to the same place (edges, corners): keep one per half-pitch cell
    cell = np.floor(mount / (0.5 * pitch)).astype(np.int64)
    _, first = np.unique(cell, axis=0, return_index=True)
    first = np.sort(first)
    mount, n, tri = mount[first], n[first], tri[first]
    counts["n_mounts"] = len(mount)
    if len(mount) == 0:
        raise InputError(
            "no candidate mount position survives the mount filters (height, normal direction, parts, keep-out "
            "regions); relax -s min_height= or -s mounts.max_down_deg=..., the parts (-s mount_parts=, "
            "-s no_mount_parts=) or the keep-out regions, or check the mesh's up axis (-s up=)"
        )
    return Mounts(mount, n, mount_headings(mount, n), counts, np.asarray(tri, np.int64))


def mount_headings(positions: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """(N,) radians: the azimuth yaw is measured from at each mount, the horizontal
    direction of its normal, or away from the vehicle's centre (the origin) where the normal
    is nearly vertical (roof mounts)."""
    horiz = np.hypot(normals[:, 0], normals[:, 1])
    radial = np.arctan2(positions[:, 1], positions[:, 0])
    return np.where(horiz >= 0.2, np.arctan2(normals[:, 1], normals[:, 0]), radial)


@dataclass(frozen=True)
class Orientations:
    """The orientations of every mount: views, rights, ups (N, K, 3) unit vectors; valid
    (N, K): the view is within the allowed angle of the mount normal; heading (N, K)
    radians; yaw_offset_deg, pitch_deg (K,) of the grid."""

    views: np.ndarray
    rights: np.ndarray
    ups: np.ndarray
    valid: np.ndarray
    heading: np.ndarray
    yaw_offset_deg: np.ndarray
    pitch_deg: np.ndarray

    @property
    def count(self) -> int:
        return len(self.yaw_offset_deg)


def mount_orientations(mounts: Mounts, spec: OrientationSpec) -> Orientations:
    """Every orientation of the grid ``spec`` at every mount (see the module docstring)."""
    yaw_off, pitch_deg = spec.grid()
    heading = mounts.headings[:, None] + np.deg2rad(yaw_off)[None, :]
    views, rights, ups = view_from_yaw_pitch(heading, np.broadcast_to(np.deg2rad(pitch_deg), heading.shape))
    cos_max = math.cos(math.radians(spec.max_view_to_normal_deg))
    valid = np.einsum("ikj,ij->ik", views, mounts.normals) >= cos_max - 1e-12
    return Orientations(
        np.ascontiguousarray(views),
        np.ascontiguousarray(rights),
        np.ascontiguousarray(ups),
        valid,
        heading,
        yaw_off,
        pitch_deg,
    )
