"""Vehicle meshes: loading (with their parts, :mod:`cpo.generators.mesh_parts`), normalizing to
cpo's vehicle frame, voxelizing, and turning a voxel grid into a surface mesh.

The vehicle frame is metric-free and z-up: the footprint is centred on the origin in x-y
and the lowest point lies on z = 0.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cpo.core.errors import InputError
from cpo.core.memory import check_memory, memory_budget

from .mesh_parts import PartMesh, decimate, merge_parts, read_parts
from .up_axis import choose_up, rotation

UP_AXES = ("x", "y", "z", "-x", "-y", "-z")
CUBE_SIZES = (32, 64, 128, 256)
# the up axis a format's files use by convention (glTF and COLLADA's default: y; OBJ as
# Blender and most DCC tools export it: y; CAD formats, URDF (ROS): z)
CONVENTIONAL_UP = {
    ".glb": "y",
    ".gltf": "y",
    ".obj": "y",
    ".dae": "y",
    ".urdf": "z",
    ".stl": "z",
    ".ply": "z",
    ".off": "z",
}


@dataclass(frozen=True)
class MeshReport:
    """What loading and normalization found and did: sizes, the closed-surface checks, the
    ground plane removed, the vehicle's extents (x, y, z) in its final units, the up axis
    and why, the scale from file units, the parts with triangle counts and extents, and the
    4x4 transform from file coordinates to the vehicle frame."""

    n_vertices: int
    n_faces: int
    watertight: bool
    winding_consistent: bool
    n_boundary_edges: int
    removed_ground_faces: int
    extents: tuple[float, float, float]
    notes: tuple[str, ...] = field(default_factory=tuple)
    up_axis: str = "z"
    up_reason: str = ""
    scale: float = 1.0
    parts: tuple[dict, ...] = ()
    to_vehicle: tuple[tuple[float, ...], ...] = ()

    def as_dict(self) -> dict:
        return {
            "n_vertices": self.n_vertices,
            "n_faces": self.n_faces,
            "watertight": self.watertight,
            "winding_consistent": self.winding_consistent,
            "n_boundary_edges": self.n_boundary_edges,
            "removed_ground_faces": self.removed_ground_faces,
            "extents": list(self.extents),
            "notes": list(self.notes),
            "up_axis": self.up_axis,
            "up_reason": self.up_reason,
            "scale": self.scale,
            "parts": [dict(p) for p in self.parts],
            "to_vehicle": [list(r) for r in self.to_vehicle],
        }


def load_mesh(path: str | os.PathLike, max_faces: int | None = None):
    """Load a vehicle model (a file or a folder of part files, see
    :func:`cpo.generators.mesh_parts.read_parts`) as one welded triangle mesh whose
    ``metadata`` keeps its parts: "face_part" (F,) part index of each face, "part_names",
    "part_materials", the "source_path" and "load_notes". max_faces: decimate a larger
    model to about this many triangles (each part to its share)."""
    import trimesh

    pm = merge_parts(read_parts(path), str(path))
    notes = []
    if max_faces is not None and len(pm.faces) > max_faces:
        pm, note = decimate(pm, max_faces)
        notes.append(note)
    mesh = trimesh.Trimesh(pm.vertices, pm.faces, process=False, validate=False)
    mesh.metadata.update(
        source_path=str(path),
        face_part=pm.face_part,
        part_names=pm.names,
        part_materials=pm.materials,
        load_notes=notes,
    )
    return mesh


def part_mesh(mesh) -> PartMesh:
    """The parts of a mesh from :func:`load_mesh` (one part for any other mesh)."""
    md = getattr(mesh, "metadata", {}) or {}
    f = np.asarray(mesh.faces, np.int64)
    if "face_part" in md and len(md["face_part"]) == len(f):
        return PartMesh(np.asarray(mesh.vertices), f, md["face_part"], md["part_names"], md["part_materials"])
    return PartMesh(np.asarray(mesh.vertices), f, np.zeros(len(f), np.int64), ("vehicle",), (None,))


def _ground_plane(m, remove_ground: str, ground_tol: float, notes: list[str]) -> np.ndarray:
    """(F,) bool: the faces to keep after removing (or reporting) the faces on the lowest
    height that reach beyond the rest of the footprint, as remove_ground says. Notes go to
    ``notes``."""
    zmin = m.vertices[:, 2].min()
    height = np.ptp(m.vertices[:, 2])
    tol = max(ground_tol * max(height, 1e-12), 1e-9)
    on_floor = np.all(m.vertices[m.faces][:, :, 2] <= zmin + tol, axis=1)
    keep = np.ones(len(m.faces), bool)
    if not on_floor.any() or on_floor.all():
        return keep
    rest = m.vertices[np.unique(m.faces[~on_floor])]
    floor = m.vertices[np.unique(m.faces[on_floor])]
    lo, hi = rest[:, :2].min(0), rest[:, :2].max(0)
    span = np.maximum(hi - lo, 1e-12)
    beyond = np.any(floor[:, :2] < lo - 0.05 * span) or np.any(floor[:, :2] > hi + 0.05 * span)
    if remove_ground == "yes" or (remove_ground == "auto" and beyond):
        notes.append(f"removed a ground plane of {int(on_floor.sum())} faces")
        return ~on_floor
    if remove_ground == "no" and beyond:
        f_ext = np.ptp(floor[:, :2], axis=0)
        notes.append(
            f"a ground plane of {int(on_floor.sum())} faces ({f_ext[0]:.3g} x {f_ext[1]:.3g} units) reaches beyond "
            f"the rest of the mesh ({span[0]:.3g} x {span[1]:.3g}) and dominates its extents; it is kept because "
            "ground removal is off (--remove-ground auto removes it)"
        )
    return keep


def resolve_up(mesh, up_axis: str) -> tuple[str, str]:
    """(axis, why): ``up_axis`` itself, or for "auto" the choice of
    :func:`cpo.generators.up_axis.choose_up` with the file format's convention."""
    if up_axis != "auto":
        rotation(up_axis)  # refuses an unknown axis
        return up_axis, "given"
    suffix = Path(str((mesh.metadata or {}).get("source_path", ""))).suffix.lower()
    return choose_up(
        np.asarray(mesh.vertices, np.float64), np.asarray(mesh.faces, np.int64), CONVENTIONAL_UP.get(suffix)
    )


MAX_COORDINATE = 1e9  # units from the origin (a 6 m vehicle in micrometres is 6e6)


def _rotated(vertices: np.ndarray, axis: str, scale: float) -> np.ndarray:
    """(V, 3) vertices turned so that ``axis`` is up (+z) and scaled to metres; refused when
    the coordinates are beyond what the vertex merge can hash."""
    v = (vertices.astype(np.float64) @ rotation(axis).T) * float(scale)
    reach = float(np.abs(v).max(initial=0.0))
    if reach > MAX_COORDINATE:  # trimesh's vertex merge hashes coordinates as int64 (1e-8 steps)
        raise InputError(
            f"the mesh's coordinates reach {reach:.3g} units, beyond the {MAX_COORDINATE:.0e} cpo reads "
            "(its vertex merge would overflow): rescale the model, e.g. export it in metres"
        )
    return v


def _tall(extents, axis: str) -> list[str]:
    """A note when the vehicle is taller than it is long (a wrong up axis, most likely)."""
    if extents[2] <= max(extents[0], extents[1]):
        return []
    return [
        f"the vehicle is taller ({extents[2]:.3g}) than it is long ({max(extents[:2]):.3g}) with {axis} up: "
        "check the up axis (-s up=...)"
    ]


def _to_length(m, length_m: float) -> float:
    """Scale mesh ``m`` (in place) so that its longest horizontal side is ``length_m``; the factor."""
    ext = m.extents
    longest = max(ext[0], ext[1])
    if longest <= 0:
        raise InputError("the mesh has no horizontal extent")
    m.apply_scale(length_m / longest)
    return length_m / longest


def _watertight(m, notes: list[str]) -> tuple[int, bool]:
    """(boundary edges, watertight) of mesh ``m``; a note on what keeps it from being closed."""
    import trimesh

    boundary_edges = len(trimesh.grouping.group_rows(m.edges_sorted, require_count=1))
    watertight = bool(m.is_watertight)
    if not watertight:
        _, uses = np.unique(m.edges_sorted, axis=0, return_counts=True)
        what = [f"{boundary_edges} boundary edges"] if boundary_edges else []
        what += [f"{int((uses > 2).sum())} edges shared by more than two faces"] if (uses > 2).any() else []
        notes.append(
            f"the mesh is not watertight ({', '.join(what) or 'inconsistent winding'}): interior fill follows the "
            "voxelized surface and may leak where the surface has gaps"
        )
    return boundary_edges, watertight


def normalize_mesh(
    mesh,
    up_axis: str = "z",
    length_m: float | None = None,
    centre: bool = True,
    remove_ground: str = "auto",
    ground_tol: float = 1e-3,
    scale: float = 1.0,
):
    """Rotate ``up_axis`` ("auto": see :func:`resolve_up`) to +z, scale by ``scale`` (the
    file's unit in metres), optionally remove a ground plane baked into the mesh, centre
    the footprint on the origin, put the lowest point on z = 0 and scale the longest
    horizontal side to ``length_m``. The parts of a mesh from :func:`load_mesh` are kept.
    Returns (new mesh, MeshReport).

    remove_ground: "auto" removes near-horizontal faces at the lowest height when they
    reach beyond the rest of the mesh's footprint (a ground plate); "yes" removes all faces
    lying on the lowest height; "no" keeps everything (and says so when a ground plate
    dominates the extents).
    """
    import trimesh

    if remove_ground not in ("auto", "yes", "no"):
        raise InputError(f"remove_ground must be auto, yes or no, got {remove_ground!r}")
    if length_m is not None and not length_m > 0:
        raise InputError(f"vehicle length must be positive, got {length_m}")
    if not scale > 0:
        raise InputError(f"unit scale must be positive, got {scale}")
    pm = part_mesh(mesh)
    axis, why = resolve_up(mesh, up_axis)
    v = _rotated(pm.vertices, axis, scale)
    m = trimesh.Trimesh(v, pm.faces, process=True, validate=False)  # merges vertices; the faces keep their order
    if len(m.faces) == 0:
        raise InputError("the mesh has no non-degenerate faces")
    notes: list[str] = list((mesh.metadata or {}).get("load_notes", []))
    notes += [f"up axis {axis} (auto): {why}"] if up_axis == "auto" else []
    keep = _ground_plane(m, remove_ground, ground_tol, notes)
    face_part = pm.face_part[keep]
    if not keep.all():
        m = trimesh.Trimesh(m.vertices, m.faces[keep], process=False, validate=False)
        m.remove_unreferenced_vertices()
    lo, hi = m.bounds
    shift = np.array([-(lo[0] + hi[0]) / 2 if centre else 0.0, -(lo[1] + hi[1]) / 2 if centre else 0.0, -lo[2]])
    m.apply_translation(shift)
    total = float(scale)
    to_vehicle = np.eye(4)  # file coordinates -> the vehicle frame
    to_vehicle[:3, :3] = rotation(axis) * float(scale)
    to_vehicle[:3, 3] = shift
    if length_m is not None:
        factor = _to_length(m, length_m)
        total *= factor
        to_vehicle = np.diag([factor] * 3 + [1.0]) @ to_vehicle
    notes += _tall(m.extents, axis)
    m.metadata.update(
        source_path=(mesh.metadata or {}).get("source_path"),
        to_vehicle=to_vehicle,
        face_part=face_part,
        part_names=pm.names,
        part_materials=pm.materials,
    )
    boundary_edges, watertight = _watertight(m, notes)
    parts = PartMesh(np.asarray(m.vertices), np.asarray(m.faces), face_part, pm.names, pm.materials)
    report = MeshReport(
        n_vertices=len(m.vertices),
        n_faces=len(m.faces),
        watertight=watertight,
        winding_consistent=bool(m.is_winding_consistent),
        n_boundary_edges=boundary_edges,
        removed_ground_faces=int((~keep).sum()),
        extents=tuple(float(e) for e in m.extents),
        notes=tuple(notes),
        up_axis=axis,
        up_reason=why,
        scale=total,
        parts=tuple(parts.table()),
        to_vehicle=tuple(tuple(float(x) for x in row) for row in to_vehicle),
    )
    return m, report


def voxelize(mesh, pitch: float, fill: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Voxelize a z-up mesh. Returns (occupancy [z, y, x] bool, origin (3,) = centre of voxel
    (0, 0, 0) in mesh coordinates). The surface voxels are those trimesh's subdivision
    touches; ``fill`` adds the interior (scipy's binary_fill_holes on the grid)."""
    from scipy import ndimage

    if not pitch > 0:
        raise InputError(f"voxel pitch must be positive, got {pitch}")
    vg = mesh.voxelized(pitch=pitch)
    mat = np.asarray(vg.matrix, dtype=bool)  # indexed [x, y, z]
    if fill:
        mat = ndimage.binary_fill_holes(np.pad(mat, 1))[1:-1, 1:-1, 1:-1]
    origin = np.asarray(vg.translation, dtype=np.float64)  # centre of voxel [0, 0, 0]
    return np.ascontiguousarray(mat.transpose(2, 1, 0)), origin


def voxelize_to_cube(mesh, size: int, fill: bool = True) -> np.ndarray:
    """The thesis convention: a z-up mesh voxelized into a size^3 cube, longest side
    fitted to the cube, y up (grid index axes [z, y, x]), ground at y = 0, model at index 0
    along its other axes (as binvox files are)."""
    if size not in CUBE_SIZES:
        raise InputError(f"cube size must be one of {', '.join(map(str, CUBE_SIZES))}, got {size}")
    ext = np.asarray(mesh.extents, dtype=np.float64)
    pitch = float(ext.max()) / (size - 0.5)
    occ_zyx, _ = voxelize(mesh, pitch, fill)
    # mesh frame (x, y, z) with z up -> thesis frame (x, y_up, z) = (x, z, -y)
    mat_xyz = occ_zyx.transpose(2, 1, 0)
    thesis_xyz = np.flip(mat_xyz.transpose(0, 2, 1), axis=2)  # [x, z_mesh, y_mesh] then flip y -> -y
    nx, ny, nz = thesis_xyz.shape
    if max(nx, ny, nz) > size:
        thesis_xyz = thesis_xyz[:size, :size, :size]
    cube = np.zeros((size, size, size), dtype=bool)
    cube[:nx, :ny, :nz] = thesis_xyz[:size, :size, :size]
    return np.ascontiguousarray(cube.transpose(2, 1, 0))


# the surface mesh's working memory: two padded copies and a neighbour per voxel, and per
# exposed face 4 vertices and 2 triangles, trimesh's merge and normals (about 4x)
SURFACE_BYTES_PER_VOXEL = 4
SURFACE_BYTES_PER_QUAD = 700


def exposed_faces(occupancy: np.ndarray) -> int:
    """How many voxel faces of a [z, y, x] occupancy grid touch empty space (the quads of
    :func:`voxel_surface_mesh`), counted one axis at a time."""
    occ = np.asarray(occupancy, dtype=bool)
    total = int(np.count_nonzero(occ))
    n = 0
    for a in range(3):
        lo = [slice(None)] * 3
        hi = [slice(None)] * 3
        lo[a], hi[a] = slice(None, -1), slice(1, None)
        inner = int(np.count_nonzero(occ[tuple(lo)] & occ[tuple(hi)]))  # faces between two full voxels
        n += 2 * (total - inner)
    return n


def voxel_surface_mesh(occupancy: np.ndarray, pitch: float = 1.0, origin=(0.0, 0.0, 0.0)):
    """The exposed faces of a [z, y, x] occupancy grid as a triangle mesh, voxel (i, j, k)
    being the cube of side ``pitch`` centred at origin + pitch * (x, y, z). Returns
    (vertices (V, 3), faces (F, 3)) with outward winding."""
    occ = np.asarray(occupancy, dtype=bool)
    padded = np.pad(occ, 1)
    verts: list[np.ndarray] = []
    faces: list[np.ndarray] = []
    n_v = 0
    # for each axis (array axis a: 0=z, 1=y, 2=x) and direction
    for a, coord in ((2, 0), (1, 1), (0, 2)):
        for sign in (1, -1):
            nb = np.roll(padded, -sign, axis=a)
            exposed = (padded & ~nb)[1:-1, 1:-1, 1:-1]
            zz, yy, xx = np.nonzero(exposed)
            if len(xx) == 0:
                continue
            c = np.stack([xx, yy, zz], axis=1).astype(np.float64)
            c[:, coord] += 0.5 * sign
            u = (coord + 1) % 3
            w = (coord + 2) % 3
            du = np.zeros(3)
            dw = np.zeros(3)
            du[u] = 0.5
            dw[w] = 0.5
            quad = np.stack([c - du - dw, c + du - dw, c + du + dw, c - du + dw], axis=1)  # (n, 4, 3)
            base = n_v + 4 * np.arange(len(c))[:, None]
            if sign > 0:
                tri = np.concatenate([base + [0, 1, 2], base + [0, 2, 3]])
            else:
                tri = np.concatenate([base + [0, 2, 1], base + [0, 3, 2]])
            verts.append(quad.reshape(-1, 3))
            faces.append(tri)
            n_v += 4 * len(c)
    if not verts:
        raise InputError("the voxel grid is empty")
    v = np.concatenate(verts) * pitch + np.asarray(origin, dtype=np.float64)
    return v, np.concatenate(faces).astype(np.int64)


def grid_to_vehicle_mesh(occupancy_yup: np.ndarray, length_m: float):
    """A y-up [z, y, x] voxel grid (thesis convention) as a z-up trimesh in metres whose
    longest horizontal side is ``length_m`` (footprint centred, ground z = 0)."""
    import trimesh

    t = np.asarray(occupancy_yup, dtype=bool)
    m = np.flip(t.transpose(1, 0, 2), axis=1)  # [z_up, y, x]: x = X, y = -Z, z = Y
    if not length_m > 0:
        raise InputError(f"vehicle length must be positive, got {length_m}")
    # the occupied box from the grid's projections (never a list of every voxel)
    spans = []
    for axis in range(3):
        on = np.flatnonzero(m.any(axis=tuple(a for a in range(3) if a != axis)))
        if len(on) == 0:
            raise InputError("the voxel grid is empty")
        spans.append((int(on[0]), int(on[-1])))
    (z0, _), (y0, y1), (x0, x1) = spans
    quads = exposed_faces(m)
    check_memory(
        m.size * SURFACE_BYTES_PER_VOXEL + quads * SURFACE_BYTES_PER_QUAD,
        "the voxel grid's surface mesh",
        f"a {' x '.join(map(str, t.shape))} grid with {quads:,} exposed voxel faces",
        memory_budget(),
        "give a coarser voxel grid, or raise --max-memory",
    )
    pitch = length_m / max(x1 - x0 + 1, y1 - y0 + 1)
    origin = -pitch * np.array([(x0 + x1) / 2, (y0 + y1) / 2, z0 - 0.5])
    v, f = voxel_surface_mesh(m, pitch, origin)
    mesh = trimesh.Trimesh(v, f, process=True)
    return mesh, pitch
