"""``cpo design``: the camera designer in the browser, a view of :class:`cpo.design.Design`.

A local web app served on 127.0.0.1 by viser (its prebuilt three.js client is in the wheel:
nothing is loaded from the internet). The vehicle in 3-D, the control points coloured by
how many cameras see them (grey 0, green 1, blue 2+), every camera as a small numbered
frustum (the selected one orange, locked ones dark) and the selected camera's field of view
to its real range (every camera's with "all view ranges"); orbit and zoom with the mouse.

* Click the vehicle to add a camera at the nearest candidate mount; drag the selected
  camera's gizmo to move it along the surface (it snaps to the nearest mount on release);
  turn it with the yaw and pitch sliders (physical instances: continuous angles in the
  mount's range) or a turn in degrees about one of the grid's two axes (thesis instances:
  the rotation cross's yaw or pitch, in its steps; the heading and angle down shown beside); delete or lock it.
* The summary pinned on top: coverage % and cameras, and after an optimization its bound
  and the design's gap to it; points seen 0 / 1 / 2+ times, the k-coverage value (f(1) = 1,
  f(2) = 1.5) and the update's time in the closed Details folder.
* "optimize: the rest" keeps the locked cameras and lets a method (swap local search, the
  exact MIP warm-started from the design, or the certified continuous refinement) fill or
  improve the others, with progress and "stop"; "all" frees every camera.
* Undo and redo; save the design as a verified Result JSON (``cpo solve --start`` and
  ``cpo design --result`` open it), load one, write the picture of ``cpo show``.
"""

from __future__ import annotations

import contextlib
import math
import secrets
import threading
import time
from pathlib import Path

import numpy as np

from cpo.analysis.pictures import result_picture
from cpo.analysis.scene import camera_frame
from cpo.core.errors import InputError
from cpo.core.progress import SolveProgress
from cpo.core.timing import Deadline
from cpo.design import Design
from cpo.generators.raycast import RayCaster
from cpo.generators.rules import rule_of
from cpo.instances.build import safe_name
from cpo.solvers.result import load_result

COLOURS = np.array([[190, 190, 190], [26, 158, 58], [31, 95, 209]], dtype=np.uint8)
LEGEND = "grey: no view · green: 1 · blue: 2+ · orange: selected"


def _wxyz(right: np.ndarray, up: np.ndarray, view: np.ndarray) -> tuple[float, float, float, float]:
    """The quaternion of a camera frame in viser's OpenCV convention (+x right, +y down, +z forward)."""
    R = np.stack([right, -up, view], axis=1)
    w = math.sqrt(max(0.0, 1.0 + R[0, 0] + R[1, 1] + R[2, 2])) / 2
    if w > 1e-6:
        return (w, (R[2, 1] - R[1, 2]) / (4 * w), (R[0, 2] - R[2, 0]) / (4 * w), (R[1, 0] - R[0, 1]) / (4 * w))
    i = int(np.argmax(np.diag(R)))
    j, k = (i + 1) % 3, (i + 2) % 3
    s = math.sqrt(max(0.0, 1.0 + R[i, i] - R[j, j] - R[k, k])) * 2
    q = [0.0, 0.0, 0.0, 0.0]
    q[0] = (R[k, j] - R[j, k]) / s
    q[1 + i] = s / 4
    q[1 + j] = (R[j, i] + R[i, j]) / s
    q[1 + k] = (R[k, i] + R[i, k]) / s
    return tuple(q)


MAX_DISPLAY_FACES = 6_000


def display_mesh(vertices: np.ndarray, faces: np.ndarray, max_faces: int = MAX_DISPLAY_FACES):
    """The vehicle as the browser draws it: (V, 3) vertices and (F, 3) faces with shared
    vertices, quadric-decimated (open3d) to at most ``max_faces`` faces. A voxel surface at
    128³ has 75,000 faces, most of them coplanar; drawing them all makes every update of the
    page wait for the frame. Clicks are still cast against the full surface."""
    import trimesh

    m = trimesh.Trimesh(np.asarray(vertices, np.float64), np.asarray(faces, np.int64), process=True)
    v, f = np.asarray(m.vertices), np.asarray(m.faces)
    if len(f) <= max_faces:
        return v, f
    import open3d as o3d

    om = o3d.geometry.TriangleMesh(o3d.utility.Vector3dVector(v), o3d.utility.Vector3iVector(f))
    om = om.simplify_quadric_decimation(target_number_of_triangles=int(max_faces))
    return np.asarray(om.vertices), np.asarray(om.triangles)


MAX_N = 50  # cameras the panel may ask an optimization for
MAX_LIMIT_S = 3600.0


class Designer:
    """The web app of one design (see the module docstring)."""

    def __init__(self, design: Design, port: int = 8080, out_dir: Path | None = None):
        import viser

        self.design = design
        self.inst = design.instance
        self.out_dir = Path(out_dir) if out_dir else Path.cwd() / "results" / safe_name(self.inst.name, "design")
        port = _free_port(port)
        self.token = secrets.token_urlsafe(24)
        with _guarded_serve(self.token):
            self.server = viser.ViserServer(host="127.0.0.1", port=port, verbose=False)
        if self.server.get_port() != port:  # viser moves on to the next port when one is taken
            got = self.server.get_port()
            self.server.stop()
            raise InputError(f"port {port} on 127.0.0.1 was taken as the designer started (viser took {got})")
        self.selected: int | None = None
        self._busy = False
        self._stop = threading.Event()
        self._handles: list = []  # per camera: its solid frustum, its view range, its number
        self._ranges: list = []
        self._labels: list = []
        self._lock = threading.RLock()
        self.timeline: dict[int, tuple[float, float]] = {}  # revision -> (turn received, refresh sent), epoch s
        self._build_scene()
        self._build_gui()
        self.refresh()

    @property
    def url(self) -> str:
        """The page's address with this run's token (the page and its websocket are refused
        without it)."""
        return f"http://127.0.0.1:{self.server.get_port()}/?token={self.token}"

    def file(self, suffix: str) -> Path:
        """The file the panel's box names, inside the run's folder (``out_dir``): a plain
        file name, never a path typed into the page; ``suffix`` replaces its own."""
        name = str(self.path.value).strip()
        if not name or len(name) > 200 or any(c in name for c in "/\\\0") or name in (".", ".."):
            raise InputError(f"file: expected a plain file name (no folders) in {self.out_dir}, got {name[:60]!r}")
        return self.out_dir / Path(name).with_suffix(suffix).name

    # -- the scene -----------------------------------------------------------------------
    def _build_scene(self) -> None:
        s = self.server.scene
        up = (self.inst.meta.get("frame") or {}).get("up_axis", "z")
        s.set_up_direction("+y" if up == "y" else "+z")
        pts = np.stack([self.inst.column("points", c) for c in "xyz"], axis=1).astype(np.float32)
        self.points = pts
        span = float(np.ptp(pts, axis=0).max()) if len(pts) else 10.0
        self.span = span
        if self.inst.vehicle is not None:
            v, f = self.inst.vehicle
            dv, df = display_mesh(v, f)
            self.vehicle = s.add_mesh_simple(
                "/vehicle",
                vertices=dv.astype(np.float32),
                faces=df.astype(np.uint32),
                color=(140, 140, 150),
                flat_shading=True,
            )
            centre = (v.min(axis=0) + v.max(axis=0)) / 2

            self.caster = RayCaster(v, f)
        else:
            centre = pts.mean(axis=0)
            self.caster = None
        self.centre = centre
        self.cloud = s.add_point_cloud(
            "/points", points=pts, colors=COLOURS[0], point_size=span / 250, point_shape="circle"
        )
        cam = self.server.initial_camera
        offset = np.array([0.9, -1.1, 0.8]) if up == "z" else np.array([0.9, 0.8, 1.1])
        cam.position = tuple(centre + offset * span * 0.55)
        cam.look_at = tuple(centre)
        self.gizmo = None

        @s.on_click()
        def _(event):
            self.on_click(np.asarray(event.ray_origin), np.asarray(event.ray_direction))

    def on_click(self, origin: np.ndarray, direction: np.ndarray) -> None:
        """A click on the scene: add a camera where the ray meets the vehicle."""
        if self.caster is None or self._busy:
            return
        t = self.caster.first_hit(origin[None], direction[None])[0]
        if not np.isfinite(t):
            self.note.content = "click the vehicle to add a camera there"
            return
        with self._lock:
            self.selected = self.design.add(origin + t * direction)
        self.note.content = ""
        self.refresh()

    def _frustum_shape(self) -> tuple[float, float, float]:
        """(vertical fov in radians, aspect, range in the instance's units) of its camera."""
        rule = rule_of(self.inst)
        if rule.kind == "physical-raycast":
            cm = rule.camera
            lft, rgt, dwn, upp = cm.tangent_bounds() if cm.model == "pinhole" else (1.0, 1.0, 1.0, 1.0)
            return 2 * math.atan((dwn + upp) / 2), (lft + rgt) / (dwn + upp), float(cm.far_m)
        z_f, h_far, v_far = rule.frustum
        return 2 * math.atan(v_far / z_f), h_far / v_far, float(z_f)

    def _pose_of(self, k: int):

        p, d, r, u = camera_frame(self.inst, self.design.camera(self.design.cameras[k]))
        return _wxyz(r, u, d / np.linalg.norm(d)), tuple(p)

    def _colour(self, k: int) -> tuple[int, int, int]:
        if k == self.selected:
            return (255, 140, 0)
        return (60, 60, 60) if self.design.cameras[k].locked else (214, 39, 40)

    def _draw_cameras(self, full: bool = True) -> None:
        """Redraw the cameras (``full``), or only move the ones that exist to their poses: a
        small solid frustum per camera (click it to select), its number as in the pictures,
        and its field of view as a wireframe to the camera's real range (the selected one's,
        or every one's with "all view ranges")."""
        s = self.server.scene
        cams = self.design.cameras
        if not full and len(self._handles) == len(cams):
            for k, h in enumerate(self._handles):
                h.wxyz, h.position = self._pose_of(k)
                self._ranges[k].wxyz, self._ranges[k].position = h.wxyz, h.position
                self._labels[k].position = h.position
            return
        for h in (*self._handles, *self._ranges, *self._labels):
            h.remove()
        self._handles, self._ranges, self._labels = [], [], []
        fov, aspect, reach = self._frustum_shape()
        # viser scales a frustum to unit volume: these scales make its depth the camera's range
        unit = math.cbrt(math.tan(fov / 2) ** 2 * aspect / 3.0)
        for k in range(len(cams)):
            wxyz, pos = self._pose_of(k)
            colour = self._colour(k)
            h = s.add_camera_frustum(
                f"/cameras/{k}",
                fov=fov,
                aspect=aspect,
                scale=self.span / 30,
                color=colour,
                wxyz=wxyz,
                position=pos,
                variant="filled",
            )
            h.on_click(lambda _e, k=k: self.select(k))
            self._handles.append(h)
            self._ranges.append(
                s.add_camera_frustum(
                    f"/ranges/{k}",
                    fov=fov,
                    aspect=aspect,
                    scale=reach * unit,
                    color=colour,
                    wxyz=wxyz,
                    position=pos,
                    thickness=1.0,
                    thickness_units="screen",
                    visible=bool(self.ranges.value) or k == self.selected,
                )
            )
            self._labels.append(s.add_label(f"/labels/{k}", str(k + 1), position=pos, anchor="bottom-center"))
        if self.gizmo is not None:
            self.gizmo.remove()
            self.gizmo = None
        if self.selected is not None and self.selected < len(cams):
            m = cams[self.selected].mount
            self.gizmo = s.add_transform_controls(
                "/move", scale=self.span / 10, position=tuple(self.design.mounts[m]), disable_rotations=True
            )

            @self.gizmo.on_update
            def _(event, gizmo=self.gizmo):
                if event.phase == "end" and self.selected is not None:
                    self.design.move(self.selected, np.asarray(gizmo.position))
                    self.refresh()

    def select(self, k: int) -> None:
        self.selected = k
        self.refresh()

    # -- the panel -----------------------------------------------------------------------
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

        class Panel(SolveProgress):
            def _print(self, elapsed):
                inc = "-" if self.incumbent is None else f"{self.incumbent:.6g}"
                bnd = "-" if self.bound is None else f"{self.bound:.6g}"
                designer.progress_md.content = f"{elapsed:.1f} s — incumbent {inc}, bound {bnd} {self.note}"

        deadline = Deadline(float(self.limit.value), stop=self._stop)
        self.progress_md.content = f"optimizing with {self.method.value} ..."
        try:
            r = self.design.optimize(
                self.method.value,
                int(self.n.value),
                keep_locked,
                float(self.limit.value),
                deadline=deadline,
                progress=Panel("", show=True, every=0.5),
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

    def refresh(self, scene: bool | str = True) -> dict:
        """Update the numbers, the points' colours and the cameras (``scene``: True redraws
        the frusta, "move" only turns them, False leaves them)."""
        with self._lock:
            t = time.perf_counter()
            self.revision += 1
            st = self.design.stats()
            self.cloud.colors = COLOURS[np.minimum(st["views"], 2)]
            self.stats.content = self._summary(st)
            saved = self._saved
            if saved is not None and self.status.content == saved[0] and tuple(self.design.cameras) != saved[1]:
                self.status.content = f"{saved[2]}, an earlier design"  # the confirmation is of the design before
                self._saved = None
            self.details.content = (
                f"points seen 0 / 1 / 2+ times: {st['seen_0']} / {st['seen_1']} / {st['seen_2plus']}  \n"
                f"k-coverage value (f(1) = 1, f(2) = 1.5): {st['k_coverage']:.1f}  \n"
                f"update {self.revision}: {st['eval_ms']:.1f} ms evaluation, "
                f"{1000 * (time.perf_counter() - t):.1f} ms with colours"
            )
            options = ["none"] + [
                f"camera {k + 1}" + (" (locked)" if c.locked else "") for k, c in enumerate(self.design.cameras)
            ]
            if self.selected is not None and self.selected >= len(self.design.cameras):
                self.selected = None
            self._syncing = True
            try:
                self.which.options = tuple(options)
                self.which.value = options[0] if self.selected is None else options[self.selected + 1]
                none = self.selected is None
                for h in (self.yaw, self.pitch, self.orient, self.axis, self.locked, self.delete):
                    if h is not None:
                        h.disabled = none
                if none:  # nothing selected: the controls show nothing of the last camera
                    self.angles.content = "select a camera (or click the vehicle) to turn it"
                    self.locked.value = False
                    if self.design.physical:  # the box's neutral corner, not the last camera's angles
                        self.yaw.value, self.pitch.value = 0.0, float(self.design.model.pitch_min)
                    else:
                        self.axis.value, self.orient.value = self.design.orientations.turn_axes[0], 0.0
                else:
                    c = self.design.cameras[self.selected]
                    if self.design.physical:
                        self.yaw.value, self.pitch.value = round(c.yaw, 3), round(c.pitch, 3)
                    else:  # the camera's grid orientation as the turn it is
                        o = self.design.orientations
                        axis, step = o.turn_of(c.orientation)
                        if step:
                            self.axis.value = o.turn_axes[axis]
                        self.orient.value = step * o.angle_step_deg
                    self.angles.content = self._angles(self.selected)
                    self.locked.value = c.locked
            finally:
                self._syncing = False
            if scene:
                self._draw_cameras(full=scene is True)
            self.timeline[self.revision] = (self.received, time.time())
            if len(self.timeline) > 1000:
                self.timeline.pop(min(self.timeline))
            return st

    def serve_forever(self) -> None:
        self.server.sleep_forever()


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


COOKIE = "cpo_designer"


def _admitted(request, token: str, port: int) -> str | None:
    """Why a request to the designer is refused (None: admitted). The page needs the run's
    token in its URL (?token=) or in the cookie set with the page; the websocket needs the
    cookie and an Origin of the designer's own address."""
    from http.cookies import SimpleCookie
    from urllib.parse import parse_qs, urlsplit

    cookie = SimpleCookie()
    with contextlib.suppress(Exception):
        cookie.load(request.headers.get("Cookie", ""))
    has_cookie = COOKIE in cookie and secrets.compare_digest(cookie[COOKIE].value, token)
    if request.headers.get("Upgrade", "").lower() == "websocket":
        origin = request.headers.get("Origin", "")
        if origin not in (f"http://127.0.0.1:{port}", f"http://localhost:{port}"):
            return f"websocket from origin {origin or '(none)'!r}"
        return None if has_cookie else "websocket without the run's token"
    given = parse_qs(urlsplit(request.path).query).get("token", [""])[0]
    if has_cookie or (given and secrets.compare_digest(given, token)):
        return None
    return "page without the run's token"


@contextlib.contextmanager
def _guarded_serve(token: str):
    """While viser starts its server, wrap its request hook with :func:`_admitted` (viser
    1.1 has no hook of its own for this): refused requests get 403, admitted pages set the
    token's cookie (HttpOnly, SameSite=Strict) for the websocket that follows."""
    import http

    import websockets.asyncio.server as wss
    from websockets.datastructures import Headers
    from websockets.http11 import Response

    original = wss.serve

    def serve(handler, host, port, *args, process_request=None, **kwargs):
        def guard(connection, request):
            why = _admitted(request, token, connection.local_address[1])
            if why is not None:
                body = f"cpo designer: refused ({why}); open the address cpo design printed\n".encode()
                return Response(http.HTTPStatus.FORBIDDEN, "Forbidden", Headers({"Content-Type": "text/plain"}), body)
            response = process_request(connection, request) if process_request is not None else None
            if response is not None and request.headers.get("Upgrade", "").lower() != "websocket":
                response.headers["Set-Cookie"] = f"{COOKIE}={token}; HttpOnly; SameSite=Strict; Path=/"
                response.headers["Cache-Control"] = "no-store"
            return response

        return original(handler, host, port, *args, process_request=guard, **kwargs)

    wss.serve = serve
    try:
        yield
    finally:
        wss.serve = original


def _free_port(port: int) -> int:
    """The port to serve on: ``port`` when it is free on 127.0.0.1 (a taken one is an
    error, not silently the next), any free one for 0."""
    import socket

    if isinstance(port, bool) or not isinstance(port, int) or not 0 <= port <= 65535:
        raise InputError(f"--port: expected a port number 0..65535 (0: any free port), got {port!r}")
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        try:
            sock.bind(("127.0.0.1", port))
        except OSError as e:
            raise InputError(
                f"--port {port}: 127.0.0.1:{port} is in use ({e.strerror or e}); give another port, or --port 0 for "
                "any free one"
            ) from None
        return int(sock.getsockname()[1])


def run(instance, result=None, port: int = 8080, open_browser: bool = True, out_dir=None) -> Designer:
    """Start the designer on an instance (optionally opening a Result) and return it."""
    design = Design(instance)
    if result is not None:
        design.load(result)
    app = Designer(design, port, out_dir)
    if open_browser:
        import webbrowser

        webbrowser.open(app.url)
    return app
