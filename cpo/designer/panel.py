"""The designer's panel: the summary pinned on top, the selected camera's controls, the
optimization with its progress and stop, undo and redo, the design's files."""

from __future__ import annotations

import math
import threading
import time
from pathlib import Path

import numpy as np

from cpo.analysis.pictures import result_picture
from cpo.analysis.scene import camera_frame
from cpo.core.errors import InputError
from cpo.core.progress import SolveProgress
from cpo.solvers.result import load_result

MAX_N = 50  # cameras the panel may ask an optimization for
MAX_LIMIT_S = 3600.0
LEGEND = "grey: no view · green: 1 · blue: 2+ · orange: selected"


class Panel:
    """The panel part of :class:`cpo.designer.app.Designer`."""

    def _build_gui(self) -> None:
        """The panel, laid out to fit a 1400 x 900 window: the summary pinned on top (coverage,
        cameras, the last optimization's bound and gap, a colour legend), each action's
        confirmation beside its buttons, the developer numbers in a closed Details folder."""
        g = self.server.gui
        g.configure_theme(control_width="large", show_share_button=False)
        d = self.design
        g.add_markdown(f"**{self.inst.name}** ({self.inst.meta.get('profile')}): click the vehicle to add a camera")
        self.stats = g.add_markdown("")
        g.add_markdown(LEGEND)
        self.note = g.add_markdown("")
        with g.add_folder("Camera"):
            self.which = g.add_dropdown("selected", options=("none",), initial_value="none")
            if d.physical:
                m = d.model
                self.yaw = g.add_slider("yaw (deg)", -m.yaw_range, m.yaw_range, 0.5, 0.0, disabled=True)
                self.pitch = g.add_slider("pitch (deg)", m.pitch_min, m.pitch_max, 0.5, m.pitch_min, disabled=True)
                self.orient = self.axis = None
            else:
                o = d.orientations  # the grid's orientations as a turn in degrees about one of two axes
                axes = o.turn_axes
                self.axis = g.add_dropdown("turn about", options=axes, initial_value=axes[0], disabled=True)
                reach = o.max_step * o.angle_step_deg
                self.orient = g.add_slider("turn (deg)", -reach, reach, o.angle_step_deg, 0.0, disabled=True)
                self.yaw = self.pitch = None
            self.angles = g.add_markdown("")
            self.locked = g.add_checkbox("locked", False, disabled=True)
            self.delete = g.add_button("Delete camera", disabled=True)
            self.ranges = g.add_checkbox(
                "all view ranges", False, hint="every camera's field of view to its real range"
            )
        with g.add_folder("Optimize"):
            methods = ("local-search", "highs", "refine") if d.physical else ("local-search", "highs")
            self.method = g.add_dropdown("method", options=methods, initial_value="local-search")
            self.n = g.add_number("cameras n", initial_value=5, min=1, max=MAX_N, step=1)
            self.limit = g.add_number("time limit (s)", initial_value=60.0, min=1.0, max=MAX_LIMIT_S, step=1.0)
            self.optimize = g.add_button_group("optimize", ("the rest", "all", "stop"))
            self.progress_md = g.add_markdown("")
        with g.add_folder("Design"):
            self.history = g.add_button_group("edits", ("undo", "redo"))
            self.path = g.add_text("file", initial_value="design.json", hint=f"a file name in {self.out_dir}")
            self.files = g.add_button_group("design file", ("save", "load", "picture"))
            self.status = g.add_markdown(f"files go to `{_short(self.out_dir)}`")
        with g.add_folder("Details", expand_by_default=False):
            self.details = g.add_markdown("")

        self._wire()

    def _wire(self) -> None:
        d = self.design

        @self.which.on_update
        def _(_e):
            if self._syncing:
                return
            v = self.which.value
            self.selected = None if v == "none" else int(v.split()[1]) - 1
            self.refresh(scene=True)

        def turned(_e):
            if self.selected is None or self._syncing:
                return
            self.received = time.time()
            try:  # the page's numbers are checked here, not trusted
                if d.physical:
                    m = d.model
                    yaw = _number(self.yaw.value, -m.yaw_range, m.yaw_range, "yaw")
                    d.turn(self.selected, yaw=yaw, pitch=_number(self.pitch.value, m.pitch_min, m.pitch_max, "pitch"))
                else:
                    o = d.orientations
                    reach = o.max_step * o.angle_step_deg
                    angle = _number(self.orient.value, -reach, reach, "turn")
                    if self.axis.value not in o.turn_axes:
                        raise InputError(f"turn about: expected one of {o.turn_axes}, got {self.axis.value!r}")
                    step = round(angle / o.angle_step_deg)
                    d.turn(self.selected, orientation=o.index_of(o.turn_axes.index(self.axis.value), step))
            except InputError as e:
                self.note.content = f"ignored: {e}"
                return
            self.note.content = ""
            self.refresh(scene="move")

        for h in (self.yaw, self.pitch, self.orient, self.axis):
            if h is not None:
                h.on_update(turned)

        @self.locked.on_update
        def _(_e):
            if self.selected is not None and not self._syncing:
                d.set_locked(self.selected, self.locked.value)
                self.refresh()

        @self.delete.on_click
        def _(_e):
            if self.selected is not None:
                d.delete(self.selected)
                self.selected = None
                self.refresh()

        @self.history.on_click
        def _(_e):
            (d.undo if self.history.value == "undo" else d.redo)()
            self.selected = None
            self.refresh()

        @self.files.on_click
        def _(_e):
            {"save": self._save, "load": self._load, "picture": self._picture}[self.files.value]()

        @self.optimize.on_click
        def _(_e):
            if self.optimize.value == "stop":
                self._stop.set()
            else:
                self.start_optimize(keep_locked=self.optimize.value == "the rest")

        @self.ranges.on_update
        def _(_e):
            for k, h in enumerate(self._ranges):
                h.visible = bool(self.ranges.value) or k == self.selected

    def _save(self) -> None:
        try:
            self.save_to(self.file(".json"))
        except InputError as e:
            self.status.content = f"not saved: {e}"

    def _load(self) -> None:
        try:
            path = self.file(".json")
            self.design.load(load_result(path))
            self.status.content = f"loaded {path.name}"
        except Exception as e:  # shown to the user, the app goes on
            self.status.content = f"cannot load: {e}"
        self.selected = None
        self.refresh()

    def _picture(self) -> None:
        try:
            out = self.file(".png")
            out.parent.mkdir(parents=True, exist_ok=True)
            result_picture(self.inst, self.design.to_result(), out)
            self.status.content = f"picture written: {out.name}"
        except InputError as e:
            self.status.content = f"no picture: {e}"

    _syncing = False
    _saved = None  # (the save's confirmation, the cameras it saved, the file and its coverage)
    revision = 0  # counts the refreshes; shown with the update time
    received = 0.0  # epoch time the last turn arrived from the page

    def save_to(self, path: Path) -> Path:
        r = self.design.to_result()
        path.parent.mkdir(parents=True, exist_ok=True)
        r.to_json(path)
        checked = "verified" if r.verified else "NOT verified"
        self.status.content = f"saved {path.name}: {r.coverage_pct:.2f} %, {checked}"
        self._saved = (self.status.content, tuple(self.design.cameras), f"{path.name}: {r.coverage_pct:.2f} %")
        return path

    def start_optimize(self, keep_locked: bool) -> None:
        if self._busy:
            return
        try:  # the page's numbers are checked here, not trusted
            _number(self.n.value, 1, min(MAX_N, self.inst.n_poses), "cameras n")
            _number(self.limit.value, 1.0, MAX_LIMIT_S, "time limit")
            if self.method.value not in self.method.options:
                raise InputError(f"method: expected one of {', '.join(self.method.options)}, got {self.method.value!r}")
        except InputError as e:
            self.progress_md.content = f"not started: {e}"
            return
        self._busy = True
        self._stop.clear()
        threading.Thread(target=self._optimize, args=(keep_locked,), daemon=True).start()

    def _optimize(self, keep_locked: bool) -> None:

        designer = self

        class Shown(SolveProgress):
            def _print(self, elapsed):
                inc = "-" if self.incumbent is None else f"{self.incumbent:.6g}"
                bnd = "-" if self.bound is None else f"{self.bound:.6g}"
                designer.progress_md.content = f"{elapsed:.1f} s — incumbent {inc}, bound {bnd} {self.note}"

        self.progress_md.content = f"optimizing with {self.method.value} ..."
        try:
            r = self.design.optimize(
                self.method.value,
                int(self.n.value),
                keep_locked,
                float(self.limit.value),
                stop=self._stop,
                progress=Shown("", show=True, every=0.5),
            )
            # the bound holds for this design (and, with locked cameras kept, for designs that keep
            # them): shown while the design is the one the optimization returned
            b = self.design.last_bound
            self.bound = (tuple(self.design.cameras), b) if b is not None else None
            # the design's own coverage (the locked cameras as they are), not the method's sub-problem's
            pct = self.design.stats()["coverage_pct"]
            self.progress_md.content = f"done in {r.time_s:.1f} s: {pct:.2f} % ({r.method}, {r.status.value})"
        except Exception as e:  # shown to the user, the app goes on
            self.progress_md.content = f"optimization failed: {e}"
        finally:
            self._busy = False
            self.selected = None
            self.refresh()

    # -- refresh -------------------------------------------------------------------------
    bound: tuple[tuple, float] | None = None  # (the design, the bound on its covered weight) of the last optimization

    def _summary(self, st: dict) -> str:
        """The pinned lines: coverage and cameras, then the last optimization's bound and the
        design's gap to it, in % of the points' weight (while the design is the one it returned)."""
        line = f"**coverage {st['coverage_pct']:.2f} %** with {st['cameras']} cameras"
        total = float(self.inst.weights.sum())
        if self.bound is not None and self.bound[0] == tuple(self.design.cameras) and total > 0:
            b = 100.0 * self.bound[1] / total
            gap = (b - st["coverage_pct"]) / st["coverage_pct"] * 100 if st["coverage_pct"] > 0 else float("inf")
            line += f"  \nbound {b:.2f} % (the optimization's): gap {max(gap, 0.0):.2f} %"
        return line

    def _angles(self, k: int) -> str:
        """Where camera ``k`` looks, in degrees (heading from +x about the up axis, and down
        from the horizontal), with its mount."""
        _, d, _, _ = camera_frame(self.inst, self.design.camera(self.design.cameras[k]))
        d = np.asarray(d, np.float64) / np.linalg.norm(d)
        up = (self.inst.meta.get("frame") or {}).get("up_axis", "z")
        h, v = ((d[0], d[2]), d[1]) if up == "y" else ((d[0], d[1]), d[2])
        heading = math.degrees(math.atan2(h[1], h[0]))
        down = -math.degrees(math.asin(max(-1.0, min(1.0, v))))
        return f"heading {heading:.0f}°, {down:.0f}° down (mount {self.design.cameras[k].mount})"


def _short(folder: Path) -> str:
    """A folder as the panel shows it: relative to the working folder when inside it, else
    its last two parts."""
    try:
        return str(folder.resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(Path("…", *folder.parts[-2:]))


def _number(value, lo: float, hi: float, what: str) -> float:
    """A number from the page, checked: finite and within [lo, hi]."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise InputError(f"{what}: expected a number, got {value!r}")
    if not lo <= value <= hi:
        raise InputError(f"{what}: expected {lo:g}..{hi:g}, got {value:g}")
    return float(value)
