"""The designer's web app (:class:`Designer`): one design served on 127.0.0.1 by viser,
its scene (:mod:`.scene`) and panel (:mod:`.panel`), refreshed after every change."""

from __future__ import annotations

import secrets
import threading
import time
from pathlib import Path

import numpy as np

from cpo.core.errors import InputError
from cpo.core.paths import inside, safe_name

from .design import Design
from .panel import Panel
from .scene import COLOURS, SceneView
from .server import _free_port, _guarded_serve


class Designer(SceneView, Panel):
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
        return inside(self.out_dir / Path(name).with_suffix(suffix).name, self.out_dir, "file")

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
