"""A scene ParaView opens: the vehicle, the control points coloured covered / uncovered,
and the selected cameras' viewing volumes, in one legacy VTK polydata file.

Cell arrays: ``part`` (0 vehicle, 1 covered point, 2 uncovered point, 3 camera), ``camera``
(index of the camera in the result, -1 elsewhere) and ``weight`` (of the points). In
ParaView: open the file, colour by ``part``, or threshold on it to show one part.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

from cpo.core.atomic import atomic_write_bytes
from cpo.core.camera import camera_arrays
from cpo.generators.orientations import Y_UP
from cpo.generators.orientations import camera_frame as frame
from cpo.generators.rules import rule_of


def camera_frame(inst, cam) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(position, view, right, up) of a camera as the instance's rule sees it: the thesis's
    pyramid recomputes right and up from the world's up axis; the physical rule uses the
    camera's own axes (derived with z up when missing)."""

    p = np.array(cam.position)
    d = np.array(cam.view)
    if rule_of(inst).kind == "physical-raycast":
        arr = camera_arrays([cam])
        _, right, up = rule_of(inst).frames(arr)
        return p, d, right[0], up[0]
    r, u = frame(d[None, :], Y_UP)
    return p, d, r[0], u[0]


def frustum_mesh(inst, cam, far: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(vertices, triangles) of one camera's viewing volume (physical rule: cut at ``far``,
    default the camera's range, at most 12 m)."""
    p, d, r, u = camera_frame(inst, cam)
    params = inst.meta.get("params", {})
    if rule_of(inst).kind == "physical-raycast":
        model = rule_of(inst).camera
        far = min(model.far_m, 12.0) if far is None else far
        dn = d / max(np.linalg.norm(d), 1e-12)
        if model.model == "fisheye":
            half = math.radians(min(model.hfov_deg / 2, 80.0))
            ang = np.linspace(0, 2 * math.pi, 17)[:-1]
            rim = [p + far * (math.cos(half) * dn + math.sin(half) * (math.cos(a) * r + math.sin(a) * u)) for a in ang]
            verts = np.array([p, *rim])
            tris = np.array([[0, 1 + i, 1 + (i + 1) % 16] for i in range(16)])
            return verts, tris
        lft, rgt, dwn, upp = model.tangent_bounds()
        corners = [(-lft, upp), (-lft, -dwn), (rgt, -dwn), (rgt, upp)]
        depth = far / math.sqrt(1 + max(lft, rgt) ** 2 + max(dwn, upp) ** 2)
        far_pts = [p + depth * (dn + a * r + b * u) for a, b in corners]
    else:
        z_f, h_far, v_far = (float(v) for v in params.get("frustum", (54, 36, 27)))
        fc = p + d * z_f
        far_pts = [
            fc + u * v_far - r * h_far,
            fc - u * v_far - r * h_far,
            fc - u * v_far + r * h_far,
            fc + u * v_far + r * h_far,
        ]
    verts = np.array([p, *far_pts])
    tris = np.array([[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 1], [1, 2, 3], [1, 3, 4]])
    return verts, tris


def write_scene(instance, cameras, path: str | os.PathLike) -> Path:
    """Write the scene of some cameras (:class:`cpo.core.camera.Camera`, or pose ids)
    to ``path`` (legacy VTK, binary); points are coloured by the instance's rule applied to
    the cameras' own geometry."""
    cams = [instance.cameras([c])[0] if isinstance(c, int | np.integer) else c for c in cameras]
    pts = np.stack([instance.column("points", c) for c in "xyz"], axis=1).astype(np.float64)
    seen = rule_of(instance).evaluate(cams).views > 0 if cams else np.zeros(len(pts), bool)
    w = instance.weights
    vert_blocks, polys = [], []
    part, camera, weight = [], [], []
    n0 = 0
    if instance.vehicle is not None:
        v, f = instance.vehicle
        vert_blocks.append(v)
        polys += [tri for tri in f]
        part += [0] * len(f)
        camera += [-1] * len(f)
        weight += [0.0] * len(f)
        n0 += len(v)
    frusta = []
    for k, cam in enumerate(cams):
        fv, ft = frustum_mesh(instance, cam)
        frusta.append((fv, ft + n0, k))
        vert_blocks.append(fv)
        n0 += len(fv)
    base_pts = n0
    vert_blocks.append(pts)
    for _, ft, k in frusta:
        polys += list(ft)
        part += [3] * len(ft)
        camera += [k] * len(ft)
        weight += [0.0] * len(ft)
    all_v = np.concatenate(vert_blocks) if vert_blocks else np.zeros((0, 3))
    n_vert_cells = len(pts)
    # cell order in legacy VTK polydata: VERTICES first, then POLYGONS
    vpart = np.where(seen, 1, 2)
    cell_part = np.concatenate([vpart, np.asarray(part, dtype=np.int32)]).astype(">i4")
    cell_cam = np.concatenate([np.full(n_vert_cells, -1), np.asarray(camera, dtype=np.int32)]).astype(">i4")
    cell_w = np.concatenate([w, np.asarray(weight)]).astype(">f4")
    out = [
        b"# vtk DataFile Version 3.0\n",
        f"cpo scene {instance.name}\n".encode(),
        b"BINARY\n",
        b"DATASET POLYDATA\n",
        f"POINTS {len(all_v)} float\n".encode(),
        all_v.astype(">f4").tobytes(),
        b"\n",
    ]
    vc = np.stack([np.ones(n_vert_cells, np.int64), base_pts + np.arange(n_vert_cells)], axis=1)
    out += [f"VERTICES {n_vert_cells} {vc.size}\n".encode(), vc.astype(">i4").tobytes(), b"\n"]
    if polys:
        pc = np.concatenate([np.full((len(polys), 1), 3), np.asarray(polys, dtype=np.int64)], axis=1)
        out += [f"POLYGONS {len(polys)} {pc.size}\n".encode(), pc.astype(">i4").tobytes(), b"\n"]
    n_cells = n_vert_cells + len(polys)
    out += [
        f"CELL_DATA {n_cells}\n".encode(),
        b"SCALARS part int 1\nLOOKUP_TABLE default\n",
        cell_part.tobytes(),
        b"\n",
        b"SCALARS camera int 1\nLOOKUP_TABLE default\n",
        cell_cam.tobytes(),
        b"\n",
        b"SCALARS weight float 1\nLOOKUP_TABLE default\n",
        cell_w.tobytes(),
        b"\n",
    ]
    return atomic_write_bytes(path, b"".join(out))
