"""A camera design being edited: cameras at the instance's mounts, each turned freely
(physical instances: yaw and pitch in the mount's box) or to one of the thesis's grid
orientations (thesis instances), locked or not; with undo and redo, live evaluation, saving
as a verified Result, and optimizing the unlocked cameras. The designer (:mod:`cpo.designer`)
is a view of this object; everything here works without a browser.

Evaluation: the points each camera sees are cached per camera (a physical camera's lines
of sight are cast once per mount, so turning it costs one field-of-view test over that
mount's points), and the coverage counts are updated from the cache.
"""

from __future__ import annotations

import dataclasses
import threading
import time

import numpy as np

from cpo.core.camera import Camera
from cpo.core.errors import InputError
from cpo.core.quality import parse
from cpo.generators.continuous import continuous_model
from cpo.generators.orientations import orientation_set
from cpo.generators.rules import rule_of
from cpo.models.specs import MaxCoverage
from cpo.solvers.result import Status
from cpo.solvers.settle import settle
from cpo.solvers.starts import nearest_pose

from .optimize import optimize
from .poses import DesignCamera


class Design:
    """The editable design of one instance (see the module docstring)."""

    def __init__(self, instance, view_values=None):
        """view_values: the k-coverage f(1), f(2), ... the stats report (default: a scene's
        own quality, else (1, 1.5))."""
        self.instance = instance
        self.rule = rule_of(instance)
        self.physical = self.rule.kind == "physical-raycast"
        pos = instance.positions
        self.mounts = np.stack([pos.column(c).to_numpy() for c in ("x", "y", "z")], axis=1).astype(np.float64)
        self.normals = np.stack([pos.column(c).to_numpy() for c in ("nx", "ny", "nz")], axis=1).astype(np.float64)
        has_pose = np.zeros(len(self.mounts), bool)
        has_pose[np.unique(instance.position_of_pose)] = True
        self.usable = np.flatnonzero(has_pose)  # mounts with at least one candidate pose
        if len(self.usable) == 0:
            raise InputError(f"{instance.name}: no candidate mount has a pose")
        from scipy.spatial import cKDTree

        self._tree = cKDTree(self.mounts[self.usable])
        self.model = None
        if self.physical:
            self.model = continuous_model(instance)
        else:
            self.orientations = orientation_set(self.rule.orientations)
        if view_values is None:
            scene = instance.meta.get("scene") or {}
            if scene.get("quality"):
                view_values = parse(scene["quality"]).values
            else:
                view_values = (1.0, 1.5)
        self.view_values = np.asarray(view_values, dtype=float)
        self.cameras: list[DesignCamera] = []
        self._undo: list[list[DesignCamera]] = []
        self._redo: list[list[DesignCamera]] = []
        self._seen: dict[DesignCamera, np.ndarray] = {}
        self.lock = threading.RLock()
        self.last_eval_ms = 0.0
        self.last_bound: float | None = None  # the last optimization's bound on the design's covered weight

    # -- geometry ------------------------------------------------------------------------
    def snap(self, point) -> int:
        """The usable mount nearest to a point (3,)."""
        _, i = self._tree.query(np.asarray(point, dtype=np.float64))
        return int(self.usable[int(i)])

    def best_start(self, mount: int) -> DesignCamera:
        """A mount's most seeing instance pose as the first orientation of a new camera."""
        ids = np.flatnonzero(self.instance.position_of_pose == mount)
        counts = np.diff(self.instance.visibility.indptr)[ids]
        p = int(ids[int(np.argmax(counts))])
        r = self.instance.pose(p)
        if self.physical:
            return DesignCamera(mount, float(r.get("yaw_offset_deg", 0.0)), float(r.get("pitch_deg", 30.0)))
        return DesignCamera(mount, orientation=int(r["orientation"]))

    def camera(self, c: DesignCamera):
        """The :class:`cpo.core.camera.Camera` of a design camera."""

        if self.physical:
            return self.model.camera_of(c.mount, c.yaw, c.pitch, source="design")
        view = self.orientations.pick(self.normals[[c.mount]], np.array([c.orientation]))[0]
        return Camera(
            position=self.mounts[c.mount], view=view, position_id=c.mount, orientation=c.orientation, source="design"
        )

    def seen(self, c: DesignCamera) -> np.ndarray:
        """The point ids a design camera sees (cached)."""
        got = self._seen.get(c)
        if got is None:
            if self.physical:
                m = self.model
                idx = m.los.indices[m.los.indptr[c.mount] : m.los.indptr[c.mount + 1]]
                got = idx[m.seen(c.mount, c.yaw, c.pitch)[0]] if len(idx) else idx
            else:
                ev = self.rule.evaluate([self.camera(c)])
                got = ev.seen.indices[ev.seen.indptr[0] : ev.seen.indptr[1]].copy()
            if len(self._seen) > 4096:
                self._seen.clear()
            self._seen[c] = got
        return got

    def valid(self, c: DesignCamera) -> bool:
        if self.physical:
            return bool(self.model.valid(np.array([c.mount]), np.array([c.yaw]), np.array([c.pitch]))[0])
        return bool(self.rule.evaluate([self.camera(c)]).valid[0])

    # -- evaluation ----------------------------------------------------------------------
    def views(self) -> np.ndarray:
        """(J,) cameras seeing each point."""
        v = np.zeros(self.instance.n_points, np.int64)
        for c in self.cameras:
            np.add.at(v, self.seen(c), 1)
        return v

    def stats(self) -> dict:
        """coverage %, points seen 0 / 1 / 2+ times, the k-coverage value, evaluation ms."""
        t = time.perf_counter()
        v = self.views()
        w = self.instance.weights
        f = np.concatenate([[0.0], self.view_values])
        k_value = float((w * f[np.minimum(v, len(f) - 1)]).sum())
        self.last_eval_ms = 1000 * (time.perf_counter() - t)
        total = float(w.sum())
        return {
            "coverage_pct": 100.0 * float(w[v > 0].sum()) / total if total else 0.0,
            "seen_0": int((v == 0).sum()),
            "seen_1": int((v == 1).sum()),
            "seen_2plus": int((v >= 2).sum()),
            "k_coverage": k_value,
            "cameras": len(self.cameras),
            "eval_ms": self.last_eval_ms,
            "views": v,
        }

    # -- editing (every change can be undone) --------------------------------------------
    def change(self, cameras: list[DesignCamera]) -> None:
        """Replace the cameras (one step of undo)."""
        with self.lock:
            self._undo.append(list(self.cameras))
            self._redo.clear()
            self.cameras = list(cameras)

    def add(self, point) -> int:
        """Add a camera at the mount nearest to ``point``; returns its index."""
        c = self.best_start(self.snap(point))
        self.change(self.cameras + [c])
        return len(self.cameras) - 1

    def move(self, i: int, point) -> None:
        """Move camera i to the mount nearest to ``point`` (keeping its angles)."""
        m = self.snap(point)
        self._replace(i, dataclasses.replace(self.cameras[i], mount=m))

    def turn(self, i: int, yaw: float | None = None, pitch: float | None = None, orientation: int | None = None):
        """Turn camera i (physical: yaw and pitch, clipped to the mount's box; thesis: a grid
        orientation index)."""
        c = self.cameras[i]
        if self.physical:
            m = self.model
            y = c.yaw if yaw is None else float(np.clip(yaw, -m.yaw_range, m.yaw_range))
            p = c.pitch if pitch is None else float(np.clip(pitch, m.pitch_min, m.pitch_max))
            self._replace(i, dataclasses.replace(c, yaw=y, pitch=p))
        elif orientation is not None:
            k = int(np.clip(orientation, 0, self.orientations.count - 1))
            self._replace(i, dataclasses.replace(c, orientation=k))

    def set_locked(self, i: int, locked: bool) -> None:
        self._replace(i, dataclasses.replace(self.cameras[i], locked=bool(locked)))

    def delete(self, i: int) -> None:
        self.change([c for k, c in enumerate(self.cameras) if k != i])

    def _replace(self, i: int, c: DesignCamera) -> None:
        cams = list(self.cameras)
        cams[i] = c
        self.change(cams)

    def undo(self) -> bool:
        with self.lock:
            if not self._undo:
                return False
            self._redo.append(list(self.cameras))
            self.cameras = self._undo.pop()
            return True

    def redo(self) -> bool:
        with self.lock:
            if not self._redo:
                return False
            self._undo.append(list(self.cameras))
            self.cameras = self._redo.pop()
            return True

    # -- results -------------------------------------------------------------------------
    def to_result(self):
        """The design as a settled, verified Result (method "design")."""

        cams = [self.camera(c) for c in self.cameras]
        cams = [dataclasses.replace(k, pose_id=self._pose_of(c)) for k, c in zip(cams, self.cameras, strict=True)]
        spec = MaxCoverage(n=max(len(cams), 1), exact_n=False, continuous=self.physical)
        # the thesis rule reports its own rejections; a physical camera turned outside its
        # mount's box is still seen by the rule, so the design reports it
        problems = [
            f"camera {k}: yaw {c.yaw:g} / pitch {c.pitch:g} deg is outside mount {c.mount}'s allowed box"
            for k, c in enumerate(self.cameras)
            if self.physical and not self.valid(c)
        ]
        return settle(
            self.instance,
            spec,
            method="design",
            cameras=cams,
            status=Status.FEASIBLE,
            solved=bool(cams),
            started=time.perf_counter(),
            problems=problems,
            extra={"design": [dataclasses.asdict(c) for c in self.cameras]},
        )

    def _pose_of(self, c: DesignCamera) -> int | None:
        """The instance pose a design camera is, if any (thesis: mount and grid index)."""
        if self.physical:
            return None
        ids = np.flatnonzero(
            (self.instance.position_of_pose == c.mount)
            & (self.instance.column("poses", "orientation") == c.orientation)
        )
        return int(ids[0]) if len(ids) else None

    def load(self, result) -> None:
        """Replace the design by a Result's cameras (snapped to their mounts)."""
        cams = []
        saved = (result.extra or {}).get("design")
        if saved:
            cams = [
                DesignCamera(**{k: v for k, v in c.items() if k in DesignCamera.__dataclass_fields__}) for c in saved
            ]
        else:
            for cam in result.cameras:
                m = cam.position_id if cam.position_id is not None else self.snap(cam.position)
                if self.physical:
                    y, p = cam.yaw_offset_deg, cam.pitch_deg
                    if y is None or p is None:
                        r = self.instance.pose(cam.pose_id) if cam.pose_id is not None else {}
                        y, p = r.get("yaw_offset_deg", 0.0), r.get("pitch_deg", 30.0)
                    cams.append(DesignCamera(int(m), float(y), float(p)))
                else:
                    cams.append(DesignCamera(int(m), orientation=int(cam.orientation or 0)))
        self.change(cams)

    def nearest_pose(self, c: DesignCamera) -> int | None:
        """The instance pose nearest to a design camera (:func:`cpo.solvers.starts.nearest_pose`)."""
        return nearest_pose(self.instance, c.mount, c.yaw, c.pitch, c.orientation)

    # -- optimizing ----------------------------------------------------------------------
    # Design.optimize(method, n, keep_locked, time_limit, stop, progress): the function of
    # cpo.designer.optimize as a method (its docstring says what it does)
    optimize = optimize
