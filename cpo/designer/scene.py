"""The designer's 3-D scene: the vehicle (decimated for drawing), the control points
coloured by their views, each camera as a numbered frustum with its view range, the gizmo
that moves the selected one; a click on the vehicle adds a camera."""

from __future__ import annotations

import math

import numpy as np

from cpo.analysis.scene import camera_frame
from cpo.generators.raycast import RayCaster
from cpo.generators.rules import rule_of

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


class SceneView:
    """The scene part of :class:`cpo.designer.app.Designer` (its server, design and panel
    handles are the app's)."""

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
