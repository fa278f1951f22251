"""Coverage rules: which control points a camera sees, computed from the camera's geometry.

Every instance records the rule its generator applied (``meta["rule"]``), and every Result is
re-evaluated with that rule from its cameras' own geometry, whether the cameras are the
instance's poses or not (cluster-centre cameras, continuous orientations, hand-placed
cameras). Three rules:

* ``thesis-pyramid`` (thesis profile): the five-plane pyramid of the camera's (possibly
  un-normalized) view vector, inclusive plane tests with the instance's signed tolerance; a
  camera whose pyramid holds more than ``self_limit`` vehicle voxels (cov_self) sees nothing.
  Control points are never occluded, as in the thesis.
* ``physical-raycast`` (physical profile): the camera model's field of view and range
  (:mod:`cpo.generators.field_of_view`), and a free line of sight from the camera to the
  point (ray cast against the vehicle mesh).
* ``matrix`` (instances without geometry, e.g. OR-Library files): a camera must be one of the
  instance's poses and sees its column of the visibility matrix.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from cpo.core.camera import camera_arrays
from cpo.core.errors import InputError

from .bvh import build_tree
from .camera_model import CameraModel
from .field_of_view import cameras_in_view
from .frustum import pyramid_planes
from .orientations import Y_UP, Z_UP, camera_frame, normalize
from .pyramid_visibility import pyramid_columns
from .raycast import RayCaster, SegmentTester, embreex_status


@dataclass(frozen=True)
class Evaluation:
    """seen: (J, C) CSC bool, the points each camera sees under the rule (all-False columns
    for invalid cameras); valid: (C,) bool; problems: one message per invalid camera."""

    seen: sp.csc_matrix
    valid: np.ndarray
    problems: tuple[str, ...]

    @property
    def views(self) -> np.ndarray:
        """(J,) number of cameras seeing each point."""
        return np.asarray(self.seen.sum(axis=1)).ravel().astype(np.int64)


class ThesisPyramidRule:
    """The thesis's pyramid rule (see the module docstring).

    frustum: (z_far, h_far, v_far); occluders: (V, 3) vehicle points for cov_self; points:
    (J, 3); self_limit: voxels allowed inside a pyramid (None: no test, as in Pub1); tol:
    signed plane tolerance; orientations: the instance's orientation set description."""

    kind = "thesis-pyramid"

    def __init__(self, frustum, occluders, points, self_limit, tol, orientations=None, cov_min=0):

        self.frustum = tuple(float(v) for v in frustum)
        self.self_limit = None if self_limit is None else int(self_limit)
        self.tol = float(tol)
        self.orientations = dict(orientations or {})
        self.cov_min = int(cov_min)
        self.occluders = np.ascontiguousarray(occluders, dtype=np.float64).reshape(-1, 3)
        self.points = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3)
        self._occ_tree = build_tree(self.occluders if self.self_limit is not None else np.zeros((0, 3)))
        self._pts_tree = build_tree(self.points)

    def describe(self) -> dict:
        return {
            "kind": self.kind,
            "frustum": list(self.frustum),
            "self_limit": self.self_limit,
            "tol": self.tol,
            "cov_min": self.cov_min,
            "orientations": self.orientations,
        }

    def planes(self, positions: np.ndarray, views: np.ndarray) -> np.ndarray:

        return pyramid_planes(np.asarray(positions, float), np.asarray(views, float), *self.frustum, world_up=Y_UP)

    def evaluate(self, cameras) -> Evaluation:

        arr = camera_arrays(cameras)
        if len(arr["position"]) == 0:
            return Evaluation(sp.csc_matrix((len(self.points), 0), dtype=bool), np.zeros(0, bool), ())
        right, _ = camera_frame(arr["view"], Y_UP)
        degenerate = np.linalg.norm(right, axis=1) == 0
        limit = (1 << 62) if self.self_limit is None else self.self_limit
        n_self, seen = pyramid_columns(
            self.planes(arr["position"], arr["view"]), self._occ_tree, self._pts_tree, tol=self.tol, self_limit=limit
        )
        valid = ~degenerate
        if self.self_limit is not None:
            valid &= n_self <= self.self_limit
        problems = []
        for c in np.flatnonzero(~valid):
            if degenerate[c]:
                problems.append(f"camera {c}: its view is parallel to the vertical (no camera frame)")
            else:
                problems.append(
                    f"camera {c}: its pyramid holds {n_self[c]} vehicle voxels, more than the {self.self_limit} allowed"
                )
        return Evaluation(_void(seen, valid), valid, tuple(problems))


class PhysicalRule:
    """The physical profile's rule (see the module docstring). camera: a CameraModel;
    points: (J, 3); vehicle: (vertices, faces) or None; occlusion: test the line of sight."""

    kind = "physical-raycast"

    def __init__(self, camera, points, vehicle, occlusion: bool = True, ray_backend: str = "auto"):
        self.camera = camera
        self.points = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3)
        self.vehicle = vehicle
        self.occlusion = bool(occlusion)
        self.ray_backend = ray_backend
        if self.occlusion and vehicle is None:
            raise InputError("the physical rule needs the vehicle mesh (vehicle.ply) to test occlusion")

    def prepare(self) -> None:
        """Build the segment tester now (its import and acceleration structure), so that
        verifying a result later costs only its rays."""
        if self.occlusion:
            _ = self.segments

    @functools.cached_property
    def caster(self):

        return RayCaster(*self.vehicle, backend=self.ray_backend)

    def describe(self) -> dict:
        from dataclasses import asdict

        return {"kind": self.kind, "camera": asdict(self.camera), "occlusion": self.occlusion}

    def frames(self, arr: dict) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Unit view, right, up (C, 3); missing right/up are derived with z up and no roll."""
        view = normalize(arr["view"])
        right, up = arr["right"].copy(), arr["up"].copy()
        missing = ~np.all(np.isfinite(right), axis=1) | ~np.all(np.isfinite(up), axis=1)
        if missing.any():
            r = normalize(np.cross(view[missing], Z_UP))
            right[missing] = r
            up[missing] = np.cross(r, view[missing])
        return view, right, up

    @functools.cached_property
    def segments(self):
        """What tests a line of sight: embreex's Embree directly where it loads (the same
        test as the build's caster, without importing open3d), else the caster itself."""
        return SegmentTester(*self.vehicle) if embreex_status()[0] else self.caster

    def line_of_sight(self, origins: np.ndarray, targets: np.ndarray) -> np.ndarray:
        """(R,) bool: the segment from each origin to its target is free."""
        if not self.occlusion or len(origins) == 0:
            return np.ones(len(origins), bool)
        return ~self.segments.segment_blocked(origins, targets)

    def _visible(self, arr: dict, points: np.ndarray, pairs_per_block: int | None):
        """The visible (camera, point) pairs of cameras ``arr`` (:func:`camera_arrays`) and
        points (Q, 3), in blocks of points of about ``pairs_per_block`` pairs (None: one
        block): yields (the block's points a:b, camera indices, point indices in the block).
        A camera without a frame (a vertical view and no up vector) sees nothing."""
        view, right, up = self.frames(arr)
        ok = np.linalg.norm(right, axis=1) > 0
        pos, view, right, up = (np.ascontiguousarray(x) for x in (arr["position"], view, right, up))
        cam = self.camera.as_array()
        step = len(points) if pairs_per_block is None else pairs_per_block // len(pos)
        step = max(1, step)
        for a in range(0, len(points), step):
            q = points[a : a + step]
            cc, jj = np.nonzero(cameras_in_view(pos, view, right, up, q, cam) & ok[:, None])
            free = self.line_of_sight(pos[cc], q[jj])
            yield a, a + len(q), cc[free], jj[free]

    def evaluate(self, cameras) -> Evaluation:

        arr = camera_arrays(cameras)
        C, J = len(arr["position"]), len(self.points)
        blocks = list(self._visible(arr, self.points, None)) if C else []  # one block: every pair
        cc = np.concatenate([c for _, _, c, _ in blocks]) if blocks else np.zeros(0, np.int64)
        jj = np.concatenate([a + j for a, _, _, j in blocks]) if blocks else np.zeros(0, np.int64)
        seen = sp.csc_matrix((np.ones(len(cc), bool), (jj, cc)), shape=(J, C))
        valid = np.linalg.norm(self.frames(arr)[1], axis=1) > 0 if C else np.zeros(0, bool)
        problems = tuple(f"camera {c}: its view is vertical and it has no up vector" for c in np.flatnonzero(~valid))
        return Evaluation(seen, valid, problems)

    def view_counts(self, cameras, points: np.ndarray, pairs_per_block: int = 1_000_000) -> np.ndarray:
        """(Q,) int32: how many of the cameras see each of ``points`` (Q, 3), by this rule
        (the pairs of :meth:`evaluate`), taken in blocks of about ``pairs_per_block``
        (camera, point) pairs, so the memory is bounded by the block, not by Q."""
        pts = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3)
        out = np.zeros(len(pts), np.int32)
        arr = camera_arrays(cameras)
        if len(arr["position"]) == 0:
            return out
        for a, b, _, jj in self._visible(arr, pts, pairs_per_block):
            out[a:b] = np.bincount(jj, minlength=b - a)
        return out


class MatrixRule:
    """Instances without geometry: a camera is one of the instance's poses."""

    kind = "matrix"

    def __init__(self, visibility: sp.csc_matrix):
        self.visibility = visibility

    def describe(self) -> dict:
        return {"kind": self.kind}

    def evaluate(self, cameras) -> Evaluation:
        cams = list(cameras)
        ids = np.array([-1 if c.pose_id is None else c.pose_id for c in cams], dtype=np.int64)
        valid = (ids >= 0) & (ids < self.visibility.shape[1])
        problems = tuple(
            f"camera {c}: not a pose of this instance, which has no geometry to evaluate it with"
            for c in np.flatnonzero(~valid)
        )
        cols = self.visibility[:, np.where(valid, ids, 0)] if len(ids) else self.visibility[:, :0]
        return Evaluation(_void(sp.csc_matrix(cols, dtype=bool), valid), valid, problems)


def _void(seen: sp.csc_matrix, valid: np.ndarray) -> sp.csc_matrix:
    """``seen`` with the columns of invalid cameras emptied."""
    if valid.all():
        return seen
    keep = sp.diags(valid.astype(np.int8), dtype=np.int8)
    out = sp.csc_matrix(seen.astype(np.int8) @ keep, dtype=bool)
    out.eliminate_zeros()
    return out


def rule_of(instance, prepared: bool = False):
    """The coverage rule of an instance, from its metadata and stored geometry; made once
    per instance (its acceleration structures are kept with the instance). ``prepared``:
    with everything an evaluation needs built now (a method's run calls it before its time
    budget is shared out, so the verification after it is quick)."""
    cached = instance.__dict__.get("_rule")
    if cached is None:
        cached = _make_rule(instance)
        instance.__dict__["_rule"] = cached
    if prepared and hasattr(cached, "prepare"):
        cached.prepare()
    return cached


def share_rule(sub, instance) -> None:
    """Let ``sub`` (an instance over the same geometry) use ``instance``'s rule."""
    sub.__dict__["_rule"] = rule_of(instance)


def _make_rule(instance):
    meta = instance.meta
    desc = meta.get("rule") or {}
    kind = desc.get("kind") or ("matrix" if meta.get("profile") in (None, "matrix", "set-cover") else None)
    pts = np.stack([instance.column("points", c) for c in "xyz"], axis=1) if instance.n_points else np.zeros((0, 3))
    if kind == "thesis-pyramid":
        if instance.occluders is None and desc.get("self_limit") is not None:
            raise InputError(f"instance {instance.name!r}: its occluder voxels are missing (rebuild it with --force)")
        return ThesisPyramidRule(
            desc["frustum"],
            instance.occluders if instance.occluders is not None else np.zeros((0, 3)),
            pts,
            desc.get("self_limit"),
            desc["tol"],
            desc.get("orientations"),
            desc.get("cov_min", 0),
        )
    if kind == "physical-raycast":
        cam = dict(desc["camera"])
        if cam.get("intrinsics") is not None:
            cam["intrinsics"] = tuple(cam["intrinsics"])
        return PhysicalRule(
            CameraModel(**cam), pts, instance.vehicle, desc.get("occlusion", True), desc.get("ray_backend", "auto")
        )
    if kind == "matrix":
        return MatrixRule(instance.visibility)
    raise InputError(
        f"instance {instance.name!r} does not record its coverage rule (built by an older cpo?): "
        "rebuild it with --force"
    )
