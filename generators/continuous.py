"""Continuous camera orientation on a physical instance: the instance's mounts, camera and
lines of sight, with each camera's yaw and pitch free within its mount's allowed range.

A camera at mount m looks along yaw psi (the azimuth offset from the mount's heading, in
[-yaw_range, yaw_range]) and pitch theta (below the horizon, in [pitch_min, pitch_max]), roll
level with the horizon, and must not look into its mount (angle between view and mount
normal at most max_view_to_normal): the same box the instance's orientation grid samples.
It sees point j if j is in its field of view and range and the segment from the mount to j
is free (the line of sight, which does not depend on the orientation).

Cells: a rectangle [psi0, psi1] x [theta0, theta1] of orientations of one mount. Every
orientation of a cell is within a rotation of delta = (psi1 - psi0) / 2 + (theta1 - theta0) / 2
of the cell's centre orientation (yaw and pitch rotations compose to at most the sum of
their angles), so growing every face of the centre's pyramid by sin(delta) * sqrt(1 + t^2)
(t the face's tangent; a unit direction d satisfies n' . d >= 0 for the rotated unit face
normal n' only if n . d >= -sin(delta)) gives a view that holds everything any orientation
of the cell sees: the *inflated* cell, the relaxation behind the certified upper bounds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from cpo.core.camera import Camera
from cpo.core.errors import InputError
from cpo.generators.rules import rule_of

from .camera_model import CameraModel
from .mounts import mount_headings
from .occlusion import mount_point_visibility, self_occlusion_fraction
from .orientations import view_from_yaw_pitch


@dataclass(frozen=True)
class ContinuousModel:
    """positions, normals: (N, 3) mounts; headings: (N,) radians; yaw_range, pitch_min,
    pitch_max, max_view_to_normal: degrees; camera: the CameraModel; points: (J, 3);
    weights: (J,); los: (N, J) CSR bool, point j in range of mount m and in its line of
    sight."""

    positions: np.ndarray
    normals: np.ndarray
    headings: np.ndarray
    yaw_range: float
    pitch_min: float
    pitch_max: float
    max_view_to_normal: float
    camera: CameraModel
    points: np.ndarray
    weights: np.ndarray
    los: sp.csr_matrix
    cov_min: int = 0
    self_max_fraction: float = 1.0
    self_samples: tuple[int, int] = (8, 6)
    caster: object = field(default=None, compare=False, repr=False)
    _admitted: dict = field(default_factory=dict, compare=False, repr=False)

    def __getstate__(self) -> dict:  # to a child process: without the ray caster (not picklable)
        return self.__dict__ | {"caster": None, "_admitted": {}}

    def __setstate__(self, state: dict) -> None:
        for k, v in state.items():
            object.__setattr__(self, k, v)

    @property
    def n_mounts(self) -> int:
        return len(self.positions)

    def filters(self) -> dict:
        """The grid's pose filters that the continuous cameras obey too (the instance's
        cov_min and self-occlusion limit, with the same image samples)."""
        return {
            "cov_min": self.cov_min,
            "self_max_fraction": self.self_max_fraction,
            "self_samples": list(self.self_samples),
        }

    def admissible(self, m, yaw_deg, pitch_deg) -> np.ndarray:
        """(K,) bool: :meth:`valid`, and the camera passes the filters the instance's grid
        poses passed: it sees at least ``cov_min`` points and the vehicle fills at most
        ``self_max_fraction`` of its image (the same ray samples as the generator). Results
        are cached per (mount, yaw, pitch)."""
        m, y, p = (
            np.atleast_1d(a).ravel()
            for a in np.broadcast_arrays(np.asarray(m), np.asarray(yaw_deg, float), np.asarray(pitch_deg, float))
        )
        out = self.valid(m, y, p)
        keys = list(zip(m.tolist(), y.tolist(), p.tolist(), strict=True))
        todo = [k for k in np.flatnonzero(out) if keys[k] not in self._admitted]
        if todo:
            todo = np.asarray(todo)
            ok = np.ones(len(todo), bool)
            if self.cov_min > 0:
                ok &= np.array([self.seen(int(m[k]), y[k], p[k])[0].sum() >= self.cov_min for k in todo], bool)
            if self.self_max_fraction < 1.0 and self.caster is not None and ok.any():
                at = todo[ok]
                view, right, up = self.frames(m[at], y[at], p[at])
                frac = self_occlusion_fraction(
                    self.positions[m[at]], view, right, up, self.camera, tuple(self.self_samples), self.caster, False
                )
                ok[np.flatnonzero(ok)] = frac <= self.self_max_fraction + 1e-12
            for k, good in zip(todo.tolist(), ok.tolist(), strict=True):
                self._admitted[keys[k]] = good
        return out & np.array([self._admitted.get(k, False) for k in keys], bool)

    def frames(self, m: np.ndarray, yaw_deg: np.ndarray, pitch_deg: np.ndarray):
        """Unit (view, right, up), each (K, 3), of orientations (yaw offset, pitch) at mounts m (K,)."""
        heading = self.headings[np.asarray(m)] + np.deg2rad(np.asarray(yaw_deg, dtype=np.float64))
        return view_from_yaw_pitch(heading, np.deg2rad(np.asarray(pitch_deg, dtype=np.float64)))

    def valid(self, m, yaw_deg, pitch_deg) -> np.ndarray:
        """(K,) bool: the orientation is in its mount's box and does not look into the mount."""
        m, y, p = np.broadcast_arrays(np.asarray(m), np.asarray(yaw_deg, float), np.asarray(pitch_deg, float))
        view, _, _ = self.frames(m, y, p)
        cos_max = math.cos(math.radians(self.max_view_to_normal))
        in_box = (np.abs(y) <= self.yaw_range + 1e-9) & (p >= self.pitch_min - 1e-9) & (p <= self.pitch_max + 1e-9)
        return in_box & (np.einsum("kj,kj->k", view, self.normals[m]) >= cos_max - 1e-12)

    def seen(self, m: int, yaw_deg, pitch_deg, slack=0.0) -> np.ndarray:
        """(K, L) bool over mount m's line-of-sight points (its row of ``los``, in order):
        seen by orientations (yaw_deg, pitch_deg) (K,) with every face grown by ``slack``
        (sin of the cell's delta, (K,) or scalar; 0: the exact view)."""
        idx = self.los.indices[self.los.indptr[m] : self.los.indptr[m + 1]]
        yaw = np.atleast_1d(np.asarray(yaw_deg, dtype=np.float64))
        pitch = np.atleast_1d(np.asarray(pitch_deg, dtype=np.float64))
        if len(idx) == 0:
            return np.zeros((len(yaw), 0), bool)
        view, right, up = self.frames(np.full(len(yaw), m), yaw, pitch)
        rel = self.points[idx] - self.positions[m]
        dist = np.linalg.norm(rel, axis=1)
        d = rel / np.maximum(dist, 1e-12)[:, None]
        w, u, v = view @ d.T, right @ d.T, up @ d.T  # (K, L)
        s = np.broadcast_to(np.asarray(slack, dtype=np.float64).reshape(-1, 1), w.shape)
        cam = self.camera
        if cam.model == "pinhole":
            tl, tr, td, tu = cam.tangent_bounds()
            ok = (w > 0) if np.all(s == 0) else (w >= -s)
            ok &= tr * w - u >= -s * math.sqrt(1 + tr * tr)
            ok &= tl * w + u >= -s * math.sqrt(1 + tl * tl)
            ok &= tu * w - v >= -s * math.sqrt(1 + tu * tu)
            ok &= td * w + v >= -s * math.sqrt(1 + td * td)
        else:
            half = math.radians(cam.hfov_deg / 2)
            delta = np.arcsin(np.clip(s, 0, 1))
            ok = np.arccos(np.clip(w, -1, 1)) <= half + delta
        return ok

    def cell_slack(self, yaw_size, pitch_size) -> np.ndarray:
        """sin(delta) of cells of the given sizes (degrees)."""
        delta = np.deg2rad(0.5 * np.asarray(yaw_size, float) + 0.5 * np.asarray(pitch_size, float))
        return np.where(delta >= math.pi / 2, 1.0, np.sin(np.minimum(delta, math.pi / 2)))

    def camera_of(self, m: int, yaw_deg: float, pitch_deg: float, source: str = "continuous"):

        view, right, up = self.frames(np.array([m]), np.array([yaw_deg]), np.array([pitch_deg]))
        return Camera(
            position=self.positions[m],
            view=view[0],
            up=up[0],
            right=right[0],
            position_id=int(m),
            source=source,
            yaw_deg=float((math.degrees(self.headings[m]) + yaw_deg) % 360.0),
            pitch_deg=float(pitch_deg),
            yaw_offset_deg=float(yaw_deg),
        )

    def coverage(self, cams: list[tuple[int, float, float]]) -> float:
        """Weight seen by cameras (mount, yaw, pitch)."""
        seen = np.zeros(len(self.points), bool)
        for m, y, p in cams:
            idx = self.los.indices[self.los.indptr[m] : self.los.indptr[m + 1]]
            seen[idx[self.seen(m, y, p)[0]]] = True
        return float(self.weights[seen].sum())


def scene_orientation_box(o: dict) -> dict:
    """The orientation box of a scene's mounts (a scene's OrientationSampling as a dict):
    any yaw, the pitches the sampling draws from (random: its pitch range; grid: its lowest
    to its highest pitch, 90 with nadir), and no cone around the mount normal (a ceiling
    camera may look sideways)."""
    if o.get("kind") == "random":
        lo, hi = (float(x) for x in o["pitch_range_deg"])
    else:
        pitches = [float(x) for x in o.get("pitches_deg", ())] + ([90.0] if o.get("nadir") else [])
        lo, hi = min(pitches), max(pitches)
    return {"yaw_range_deg": 180.0, "pitch_min_deg": lo, "pitch_max_deg": hi, "max_view_to_normal_deg": 180.0}


def continuous_model(instance) -> ContinuousModel:
    """The continuous-orientation model of a physical-profile (or scene) instance (its mounts,
    camera, orientation box and lines of sight; the lines of sight are cast here)."""

    meta = instance.meta
    if (meta.get("rule") or {}).get("kind") != "physical-raycast":
        raise InputError(
            f"continuous orientation needs a physical-profile instance (a camera model and a mesh); "
            f"{instance.name!r} is {meta.get('profile')}"
        )
    rule = rule_of(instance)
    pos = instance.positions
    positions = np.stack([pos.column(c).to_numpy() for c in ("x", "y", "z")], axis=1).astype(np.float64)
    normals = np.stack([pos.column(c).to_numpy() for c in ("nx", "ny", "nz")], axis=1).astype(np.float64)
    o = (
        scene_orientation_box(meta["params"]["orientations"])
        if meta.get("profile") == "scene"
        else meta["params"]["orientations"]
    )
    los, _ = mount_point_visibility(
        positions,
        normals,
        rule.points,
        rule.camera,
        float(o["max_view_to_normal_deg"]),
        rule.caster if rule.occlusion else None,
    )
    return ContinuousModel(
        positions,
        normals,
        mount_headings(positions, normals),
        float(o["yaw_range_deg"]),
        float(o["pitch_min_deg"]),
        float(o["pitch_max_deg"]),
        float(o["max_view_to_normal_deg"]),
        rule.camera,
        rule.points,
        instance.weights,
        los,
        # a cut of an instance keeps its grid poses, filtered by the whole instance's points: its
        # cov_min counts points it no longer has, so only the self-occlusion filter applies there
        cov_min=0 if meta.get("cut_from") else int(meta["params"].get("cov_min") or 0),
        self_max_fraction=float(meta["params"].get("self_max_fraction", 1.0)),
        self_samples=tuple(int(v) for v in meta["params"].get("self_samples", (8, 6))),
        caster=rule.caster if rule.occlusion else None,
    )


@dataclass
class Cells:
    """Orientation cells: mount (C,), yaw0, yaw1, pitch0, pitch1 (C,) degrees."""

    mount: np.ndarray
    yaw0: np.ndarray
    yaw1: np.ndarray
    pitch0: np.ndarray
    pitch1: np.ndarray

    def __len__(self) -> int:
        return len(self.mount)

    @classmethod
    def grid(cls, model: ContinuousModel, yaw_step: float, pitch_step: float, mounts=None) -> Cells:
        """Cells tiling every mount's box with sizes of at most (yaw_step, pitch_step)."""
        mounts = np.arange(model.n_mounts) if mounts is None else np.asarray(mounts)
        ny = max(1, math.ceil(2 * model.yaw_range / yaw_step - 1e-9)) if model.yaw_range > 0 else 1
        npch = max(1, math.ceil((model.pitch_max - model.pitch_min) / pitch_step - 1e-9))
        ye = np.linspace(-model.yaw_range, model.yaw_range, ny + 1)
        pe = np.linspace(model.pitch_min, model.pitch_max, npch + 1)
        yi, pi = np.meshgrid(np.arange(ny), np.arange(npch), indexing="ij")
        yi, pi = yi.ravel(), pi.ravel()
        m = np.repeat(mounts, len(yi))
        return cls(
            m,
            np.tile(ye[yi], len(mounts)),
            np.tile(ye[yi + 1], len(mounts)),
            np.tile(pe[pi], len(mounts)),
            np.tile(pe[pi + 1], len(mounts)),
        )

    def take(self, idx) -> Cells:
        idx = np.asarray(idx, dtype=np.int64)
        return Cells(self.mount[idx], self.yaw0[idx], self.yaw1[idx], self.pitch0[idx], self.pitch1[idx])

    def split(self) -> Cells:
        """Each cell into four by halving both sides."""
        ym, pm = (self.yaw0 + self.yaw1) / 2, (self.pitch0 + self.pitch1) / 2
        parts = [
            (self.yaw0, ym, self.pitch0, pm),
            (ym, self.yaw1, self.pitch0, pm),
            (self.yaw0, ym, pm, self.pitch1),
            (ym, self.yaw1, pm, self.pitch1),
        ]
        return Cells(np.concatenate([self.mount] * 4), *(np.concatenate([p[k] for p in parts]) for k in range(4)))

    @property
    def centre(self) -> tuple[np.ndarray, np.ndarray]:
        return (self.yaw0 + self.yaw1) / 2, (self.pitch0 + self.pitch1) / 2

    @property
    def size(self) -> tuple[np.ndarray, np.ndarray]:
        return self.yaw1 - self.yaw0, self.pitch1 - self.pitch0

    @staticmethod
    def concat(parts: list[Cells]) -> Cells:
        return Cells(
            *(np.concatenate([getattr(c, f) for c in parts]) for f in ("mount", "yaw0", "yaw1", "pitch0", "pitch1"))
        )


def cells_by_mount(model: ContinuousModel, cells: Cells):
    """(mount, the cells' indices at it, the points in its line of sight) for every mount
    with cells and with points in sight."""
    order = np.argsort(cells.mount, kind="stable")
    bounds = np.searchsorted(cells.mount[order], np.arange(model.n_mounts + 1))
    for m in np.flatnonzero(np.diff(bounds)):
        idx = model.los.indices[model.los.indptr[m] : model.los.indptr[m + 1]]
        if len(idx):
            yield int(m), order[bounds[m] : bounds[m + 1]], idx


def cell_matrix(model: ContinuousModel, cells: Cells, inflated: bool, deadline=None):
    """(J, C) CSC bool: the points each cell's centre orientation sees (exact), or that any
    orientation of the cell can see (inflated); and (C,) whether the cell can hold a valid
    orientation (its centre is valid; inflated: the view-to-normal limit grown by delta).
    (None, None) when ``deadline`` (a cpo.core.timing.Deadline) passes on the way."""
    yc, pc = cells.centre
    rows, cols = [], []
    slack = model.cell_slack(*cells.size) if inflated else np.zeros(len(cells))
    for m, ids, idx in cells_by_mount(model, cells):
        if deadline is not None and deadline.expired():
            return None, None
        ok = model.seen(int(m), yc[ids], pc[ids], slack[ids])
        k, l_ = np.nonzero(ok)
        rows.append(idx[l_])
        cols.append(ids[k])
    r = np.concatenate(rows) if rows else np.zeros(0, np.int64)
    c = np.concatenate(cols) if cols else np.zeros(0, np.int64)
    A = sp.csc_matrix((np.ones(len(r), bool), (r, c)), shape=(len(model.points), len(cells)))
    if inflated:
        view, _, _ = model.frames(cells.mount, yc, pc)
        ang = np.degrees(np.arccos(np.clip(np.einsum("kj,kj->k", view, model.normals[cells.mount]), -1, 1)))
        delta = 0.5 * (cells.yaw1 - cells.yaw0) + 0.5 * (cells.pitch1 - cells.pitch0)
        ok = ang <= model.max_view_to_normal + delta + 1e-9
    else:
        ok = model.valid(cells.mount, yc, pc)
    return A, ok
