"""The thesis's continuous camera model (Pub4, IEEE T-IV 2023) on a vehicle mesh: the
``pub4`` profile. See ``../shared/spec/thesis-continuous-model.md``; the points the paper
leaves open are parameters here.

Space: the mesh as the physical profile normalizes it (z up, footprint centred, ground z =
0, metres); B its bounding-box size (``radius_from="full"`` extents, as the spec's r = 19.29
for the bulldozer mesh; "half" extents as the alternative), the hemisphere S of radius
r = sqrt(2) max(b_x, b_y) about the origin; control points on the ground on a square grid of
``point_spacing`` with r <= distance <= 2 r (a Euclidean annulus, or ``ring="square"``).

A camera is (theta, phi, h): A' = r (cos theta sin phi, sin theta sin phi, cos phi) on S
and B = (0, 0, h) on the axis; the ray from A' towards B meets the mesh first at the
camera's position P (pushed ``offset`` along the view off the surface), and the camera
looks along normalize(A' - B), outwards. theta in [0, 2 pi), phi in [0, pi/2), h in [0, r].
Its frame is level (right = view x z, up = right x view); it sees a control point inside
its pinhole view (|u/w| <= tan(hfov/2), |v/w| <= tan(vfov/2), w > 0) whose segment from P is
free of the mesh.

Validity (the paper's occlusion rule): a camera is invalid when its ray misses the mesh, or
when any mesh vertex projects inside its view (w > 0). ``validity`` chooses what an
invalid camera does to a configuration: "literal" (the paper's death penalty: the whole
configuration scores 0; about 1 random 4-camera configuration in 10^5 is valid on the
bulldozer mesh), "drop" (the invalid camera sees nothing, the others count) or "repair"
(an invalid camera is replaced by the first valid camera of a fixed, seeded sequence of
ever wider perturbations of its (theta, phi, h); the configuration is then scored as
"drop"). Results state which rule produced them.

Tables: ``table=1`` Pub4 Table I (N = 4, a 90 x 90 degree view), ``table=2`` Table II (N = 5,
75 x 56.25 degrees). The discrete baseline (method B) is the grid of ``grid_theta`` x
``grid_phi`` x ``grid_h`` cameras of the same model, as the instance's candidate poses.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cpo.core.camera import Camera
from cpo.core.errors import InputError
from cpo.core.instance import Instance
from cpo.core.params import from_dict
from cpo.core.timing import StepTimer
from cpo.generators.rules import rule_of

from .orientations import Z_UP, normalize
from .raycast import RayCaster
from .tables import points_table, poses_table, positions_table

TABLES = {1: (4, 90.0, 90.0), 2: (5, 75.0, 56.25)}


@dataclass(frozen=True)
class Pub4Params:
    """table: 1 or 2 (N and the view of Pub4 Table I / II; n_cameras, hfov_deg, vfov_deg
    override them); radius_from: "full" or "half" extents for r; ring: "annulus" or
    "square"; point_spacing: metres (None: r / 12); validity: literal, drop or repair;
    offset: how far in front of the surface the camera sits (m); grid_theta, grid_phi,
    grid_h: the discrete baseline's steps (degrees, degrees, count of heights)."""

    table: int = 1
    n_cameras: int | None = None
    hfov_deg: float | None = None
    vfov_deg: float | None = None
    radius_from: str = "full"
    ring: str = "annulus"
    point_spacing: float | None = None
    validity: str = "literal"
    offset: float = 0.01
    grid_theta: float = 15.0
    grid_phi: float = 15.0
    grid_h: int = 5

    def __post_init__(self):
        if self.table not in TABLES:
            raise InputError(f"pub4 table must be 1 or 2, got {self.table}")
        if self.radius_from not in ("full", "half") or self.ring not in ("annulus", "square"):
            raise InputError("pub4: radius_from must be full or half, ring annulus or square")
        if self.validity not in ("literal", "drop", "repair"):
            raise InputError(f"pub4 validity must be literal, drop or repair, got {self.validity!r}")
        if self.point_spacing is not None and not self.point_spacing > 0:
            raise InputError(f"pub4 point_spacing must be positive, got {self.point_spacing}")

    @property
    def n(self) -> int:
        return self.n_cameras or TABLES[self.table][0]

    @property
    def fov(self) -> tuple[float, float]:
        return (self.hfov_deg or TABLES[self.table][1], self.vfov_deg or TABLES[self.table][2])


class Pub4Model:
    """The model of the module docstring on a mesh (vertices (V, 3), faces (F, 3))."""

    def __init__(self, vertices, faces, params: Pub4Params, caster=None):

        self.params = params
        self.vertices = np.asarray(vertices, dtype=np.float64)
        self.faces = np.asarray(faces, dtype=np.int64)
        ext = self.vertices.max(0) - self.vertices.min(0)
        b = ext if params.radius_from == "full" else ext / 2
        self.r = math.sqrt(2.0) * max(b[0], b[1])
        self.caster = caster or RayCaster(self.vertices, self.faces)
        self.th, self.tv = (math.tan(math.radians(f) / 2) for f in params.fov)
        self.points = self._points()

    def _points(self) -> np.ndarray:
        s = self.params.point_spacing or self.r / 12
        k = math.ceil(2 * self.r / s)
        g = (np.arange(-k, k + 1) * s).astype(np.float64)
        xx, yy = np.meshgrid(g, g, indexing="ij")
        x, y = xx.ravel(), yy.ravel()
        d = np.hypot(x, y) if self.params.ring == "annulus" else np.maximum(np.abs(x), np.abs(y))
        keep = (d >= self.r - 1e-9) & (d <= 2 * self.r + 1e-9)
        return np.stack([x[keep], y[keep], np.zeros(int(keep.sum()))], axis=1)

    @property
    def bounds(self) -> np.ndarray:
        """(3, 2): the box of (theta, phi, h)."""
        return np.array([[0.0, 2 * math.pi], [0.0, math.pi / 2 - 1e-6], [0.0, self.r]])

    def place(self, x: np.ndarray):
        """Cameras of variables x (K, 3) = (theta, phi, h): (positions (K, 3), views (K, 3),
        hit (K,)) where hit says the ray met the mesh."""
        x = np.atleast_2d(np.asarray(x, dtype=np.float64))
        th, ph, h = x[:, 0], np.clip(x[:, 1], 0, math.pi / 2), np.clip(x[:, 2], 0, self.r)
        a = self.r * np.stack([np.cos(th) * np.sin(ph), np.sin(th) * np.sin(ph), np.cos(ph)], axis=1)
        b = np.stack([np.zeros_like(h), np.zeros_like(h), h], axis=1)
        t = self.caster.first_hit(a, b - a)  # in units of |b - a|: < 1 before B
        hit = np.isfinite(t) & (t <= 1.0)
        view = a - b
        norm = np.linalg.norm(view, axis=1, keepdims=True)
        view = np.divide(view, norm, out=np.zeros_like(view), where=norm > 0)
        pos = a + np.where(hit, t, 1.0)[:, None] * (b - a) + self.params.offset * view
        return pos, view, hit

    def frames(self, views: np.ndarray):
        """(right, up) of level frames; zero where a view is vertical."""

        right = normalize(np.cross(views, Z_UP))
        up = np.cross(right, views)
        return right, up

    def valid(self, pos: np.ndarray, views: np.ndarray, hit: np.ndarray) -> np.ndarray:
        """(K,) the paper's validity: the ray hit the mesh, the frame exists, and no mesh
        vertex projects inside the view."""
        right, up = self.frames(views)
        ok = hit & (np.linalg.norm(right, axis=1) > 0)
        for k in np.flatnonzero(ok):
            rel = self.vertices - pos[k]
            w = rel @ views[k]
            inside = (w > 1e-9) & (np.abs(rel @ right[k]) <= self.th * w) & (np.abs(rel @ up[k]) <= self.tv * w)
            ok[k] = not inside.any()
        return ok

    def seen(self, pos: np.ndarray, views: np.ndarray) -> np.ndarray:
        """(K, J) bool: control points in each camera's view with a free line of sight."""
        right, up = self.frames(views)
        out = np.zeros((len(pos), len(self.points)), bool)
        for k in range(len(pos)):
            rel = self.points - pos[k]
            w = rel @ views[k]
            inside = (w > 0) & (np.abs(rel @ right[k]) <= self.th * w) & (np.abs(rel @ up[k]) <= self.tv * w)
            idx = np.flatnonzero(inside)
            if len(idx):
                free = ~self.caster.segment_blocked(np.repeat(pos[k][None], len(idx), axis=0), self.points[idx])
                out[k, idx[free]] = True
        return out

    def repair(self, x: np.ndarray, seed: int = 0, tries: int = 60) -> np.ndarray:
        """x (N, 3) with every invalid camera replaced by the first valid camera of a fixed,
        seeded sequence of ever wider perturbations (unchanged where none is found)."""
        x = np.array(x, dtype=np.float64).reshape(-1, 3)
        rng = np.random.default_rng(seed)
        steps = rng.standard_normal((tries, 3)) * np.array([0.5, 0.3, 0.3 * self.r])[None, :]
        scale = np.linspace(0.05, 1.0, tries)[:, None]
        pos, view, hit = self.place(x)
        bad = np.flatnonzero(~self.valid(pos, view, hit))
        for k in bad:
            cand = np.clip(x[k] + scale * steps, self.bounds[:, 0], self.bounds[:, 1])
            p, v, h = self.place(cand)
            ok = np.flatnonzero(self.valid(p, v, h))
            if len(ok):
                x[k] = cand[ok[0]]
        return x

    def score(self, x: np.ndarray, validity: str | None = None, seed: int = 0) -> float:
        """The number of control points a configuration x (3N,) covers under ``validity``."""
        validity = validity or self.params.validity
        x = np.asarray(x, dtype=np.float64).reshape(-1, 3)
        if validity == "repair":
            x = self.repair(x, seed)
        pos, view, hit = self.place(x)
        ok = self.valid(pos, view, hit)
        if validity == "literal" and not ok.all():
            return 0.0
        seen = self.seen(pos[ok], view[ok]) if ok.any() else np.zeros((0, len(self.points)), bool)
        return float(seen.any(axis=0).sum())

    def cameras(self, x: np.ndarray, validity: str | None = None, seed: int = 0) -> list:
        """The Cameras of a configuration (the valid ones, under "drop" and "repair")."""

        validity = validity or self.params.validity
        x = np.asarray(x, dtype=np.float64).reshape(-1, 3)
        if validity == "repair":
            x = self.repair(x, seed)
        pos, view, hit = self.place(x)
        ok = self.valid(pos, view, hit)
        right, up = self.frames(view)
        keep = range(len(x)) if validity == "literal" else np.flatnonzero(ok)
        return [
            Camera(
                position=pos[k],
                view=view[k],
                up=up[k],
                right=right[k],
                source=f"pub4 theta={math.degrees(x[k, 0]) % 360:.3f} phi={math.degrees(x[k, 1]):.3f} h={x[k, 2]:.3f}"
                + ("" if ok[k] else " (invalid)"),
            )
            for k in keep
        ]


def pub4_instance(mesh, params: Pub4Params = Pub4Params()):
    """The pub4-profile instance of a normalized vehicle mesh: the control-point ring, the
    mesh, the Pub4 camera as the coverage rule, and the discrete baseline's grid of valid
    cameras as candidate poses."""

    timer = StepTimer()
    verts, faces = np.asarray(mesh.vertices, dtype=np.float64), np.asarray(mesh.faces, dtype=np.int64)
    model = Pub4Model(verts, faces, params)
    timer.lap("model")
    th = np.deg2rad(np.arange(0.0, 360.0 - 1e-9, params.grid_theta))
    ph = np.deg2rad(np.arange(0.0, 90.0 - 1e-9, params.grid_phi))
    hs = np.linspace(0.0, model.r, params.grid_h)
    T, P, H = np.meshgrid(th, ph, hs, indexing="ij")
    x = np.stack([T.ravel(), P.ravel(), H.ravel()], axis=1)
    pos, view, hit = model.place(x)
    ok = model.valid(pos, view, hit)
    x, pos, view = x[ok], pos[ok], view[ok]
    seen = model.seen(pos, view)
    timer.lap("grid")
    import scipy.sparse as sp

    matrix = sp.csc_matrix(seen.T)
    right, up = model.frames(view)
    n = len(x)
    cols = {
        "candidate_id": np.arange(n),
        "position_id": np.arange(n),
        "orientation": np.zeros(n),
        "pos": pos,
        "view": view,
        "up": up,
        "right": right,
        "normal": view,
    }
    extra = {"theta_deg": np.degrees(x[:, 0]), "phi_deg": np.degrees(x[:, 1]), "h": x[:, 2]}
    hf, vf = params.fov
    camera = {"model": "pinhole", "hfov_deg": hf, "vfov_deg": vf, "near_m": 0.0, "far_m": 1e6, "intrinsics": None}
    from dataclasses import asdict

    meta = {
        "profile": "pub4",
        "variant": f"pub4-table{params.table}",
        "params": asdict(params) | {"r": model.r, "n": params.n, "fov": list(params.fov)},
        "rule": {"kind": "physical-raycast", "camera": camera, "occlusion": True, "ray_backend": model.caster.backend},
        "frame": {
            "units": "m",
            "up_axis": "z",
            "metres_per_unit": 1.0,
            "vehicle_extents_m": [float(e) for e in verts.max(0) - verts.min(0)],
        },
        "counts": {
            "n_positions": n,
            "n_orientations": 1,
            "n_candidate_poses": int(ok.size),
            "n_poses": n,
            "n_invalid_grid_cameras": int((~ok).sum()),
            "n_points": len(model.points),
            "nnz": int(matrix.nnz),
            "n_coverable_points": int((seen.any(axis=0)).sum()),
        },
        "timings_s": dict(timer.times),
    }
    return Instance(
        poses_table(cols, matrix, extra),
        points_table(model.points),
        matrix,
        positions_table(pos, view),
        meta,
        (verts, faces),
    )


def model_of(instance) -> Pub4Model:
    """The Pub4 model behind a pub4-profile instance."""

    if instance.meta.get("profile") != "pub4":
        raise InputError(
            f"the Pub4 optimizers need a pub4-profile instance, {instance.name!r} is "
            f"{instance.meta.get('profile')} (cpo instance NAME --profile pub4)"
        )
    params = dict(instance.meta["params"])
    for k in ("r", "n", "fov"):
        params.pop(k, None)
    if instance.vehicle is None:
        raise InputError(f"{instance.name}: the pub4 instance has no mesh (vehicle.ply)")
    return Pub4Model(*instance.vehicle, from_dict(Pub4Params, params), rule_of(instance).caster)
