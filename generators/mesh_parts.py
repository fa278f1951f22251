"""The parts of a vehicle model, kept through loading: glTF/GLB, COLLADA and URDF nodes
(their names and hierarchy), OBJ objects and groups, the materials of each, the solids of
an STL file, or the files of an assembly given as a folder. A user chooses the parts
cameras may be mounted on (:class:`cpo.generators.mounts.MountSpec` ``parts`` and
``exclude_parts``); every part still occludes.

Loading is deterministic: the vertices are snapped to a grid of 1e-6 of the model's size
(a power of ten) and welded, so the same geometry in two formats gives the same mesh.
"""

from __future__ import annotations

import fnmatch
import functools
import json
import math
import os
import stat
import struct
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cpo.core.errors import InputError

MESH_SUFFIXES = (".obj", ".ply", ".stl", ".glb", ".gltf", ".off", ".dae", ".urdf")
WHEEL_PATTERNS = ("*wheel*", "*tyre*", "*tire*", "*track*")


@dataclass(frozen=True)
class Part:
    """One named part in file coordinates: name (node path, object/group or file stem),
    material (or None), vertices (V, 3) float64, faces (F, 3) int64."""

    name: str
    material: str | None
    vertices: np.ndarray
    faces: np.ndarray


@dataclass(frozen=True)
class PartMesh:
    """A model's parts merged into one welded mesh: vertices (V, 3), faces (F, 3),
    face_part (F,) int64 index into ``names``/``materials`` (one entry per part)."""

    vertices: np.ndarray
    faces: np.ndarray
    face_part: np.ndarray
    names: tuple[str, ...]
    materials: tuple[str | None, ...]

    def table(self) -> list[dict]:
        """One row per part: name, material, triangles, extents."""
        v = self.vertices
        rows = []
        for k, (name, mat) in enumerate(zip(self.names, self.materials, strict=True)):
            f = self.faces[self.face_part == k]
            ext = np.ptp(v[np.unique(f)], axis=0) if len(f) else np.zeros(3)
            rows.append({"name": name, "material": mat, "triangles": len(f), "extents": [float(e) for e in ext]})
        return rows


def matches(name: str, material: str | None, patterns) -> bool:
    """Whether a part's name (any component of its node path) or material matches one of
    the comma-free glob ``patterns`` (case-insensitive)."""
    keys = [name.lower(), *name.lower().split("/"), (material or "").lower()]
    return any(fnmatch.fnmatchcase(k, p.lower()) for p in patterns for k in keys if k)


def mountable_parts(mesh: PartMesh, parts=(), exclude=WHEEL_PATTERNS) -> tuple[np.ndarray, list[str]]:
    """((n_parts,) bool: the parts cameras may be mounted on, notes). ``parts``: include
    patterns (empty: every part); ``exclude``: patterns of parts excluded unless an include
    pattern names them explicitly."""
    ok = np.ones(len(mesh.names), bool)
    notes = []
    for k, (name, mat) in enumerate(zip(mesh.names, mesh.materials, strict=True)):
        included = matches(name, mat, parts) if parts else True
        excluded = bool(exclude) and matches(name, mat, exclude) and not (parts and matches(name, mat, parts))
        ok[k] = included and not excluded
    dropped = [n for n, o in zip(mesh.names, ok, strict=True) if not o]
    if dropped and len(mesh.names) > 1:
        shown = ", ".join(dropped[:6]) + (f" and {len(dropped) - 6} more" if len(dropped) > 6 else "")
        notes.append(f"no cameras on {len(dropped)} of {len(mesh.names)} parts ({shown}); they still occlude")
    if not ok.any():
        raise InputError(
            f"no part is left to mount cameras on (parts {list(parts) or 'all'}, excluded {list(exclude)}); "
            f"the parts are: {', '.join(mesh.names[:12])}"
        )
    return ok, notes


# -- reading ----------------------------------------------------------------------------


def gltf_header(path: Path) -> dict:
    """The JSON of a .gltf file or of a .glb file's first chunk ({} when unreadable),
    parsed once per file version: estimating, checking, reading and hashing a model all
    ask for it."""
    path = Path(path)
    try:
        st = path.stat()
    except OSError:
        return {}
    return _gltf_json(str(path), st.st_mtime_ns, st.st_size)


@functools.lru_cache(maxsize=16)
def _gltf_json(path: str, mtime_ns: int, size: int) -> dict:
    del mtime_ns, size  # the cache key: a changed file is read again
    try:
        with open(path, "rb") as fh:
            head = fh.read(20)
            if path.lower().endswith(".glb"):
                if len(head) < 20 or head[:4] != b"glTF":
                    return {}
                n = struct.unpack("<I", head[12:16])[0]
                if n > 64 << 20:
                    return {}
                return json.loads(fh.read(n))
            fh.seek(0)
            return json.loads(fh.read(64 << 20))
    except (OSError, ValueError, UnicodeDecodeError):
        return {}


def _check_gltf(path: Path) -> None:
    """Refuse what trimesh cannot read with the reason and the way out."""
    tree = gltf_header(path)
    if path.suffix.lower() == ".glb":
        with open(path, "rb") as fh:
            head = fh.read(8)
        if head[:4] == b"glTF" and len(head) == 8 and struct.unpack("<I", head[4:8])[0] == 1:
            tree = {"asset": {"version": "1.0"}}
    version = str(tree.get("asset", {}).get("version", "2.0"))
    if version.startswith("1"):
        raise InputError(
            f"{path}: glTF {version} is not supported (only glTF 2.0); convert it to 2.0, e.g. by importing it "
            "in Blender and exporting glTF 2.0, or with Cesium's gltf-pipeline"
        )
    used = set(tree.get("extensionsUsed", [])) | set(tree.get("extensionsRequired", []))
    if "KHR_draco_mesh_compression" in used:
        try:
            import DracoPy  # noqa: F401
        except ImportError:
            raise InputError(
                f"{path}: the meshes are Draco-compressed and the decoder is missing: pip install DracoPy"
            ) from None


def _node_paths(scene) -> dict[str, str]:
    """{node: "root/.../node"} of a trimesh scene graph (the base frame left out)."""
    parents = scene.graph.transforms.parents
    base = scene.graph.base_frame
    out = {}
    for node in scene.graph.nodes_geometry:
        chain, n = [], node
        while n is not None and n != base and len(chain) < 64:
            chain.append(str(n))
            n = parents.get(n)
        out[node] = "/".join(reversed(chain))
    return out


def _scene_parts(scene) -> list[Part]:
    import trimesh

    paths = _node_paths(scene)
    parts = []
    for node in sorted(scene.graph.nodes_geometry, key=lambda s: paths[s]):
        T, gname = scene.graph[node]
        g = scene.geometry.get(gname)
        if not isinstance(g, trimesh.Trimesh) or len(g.faces) == 0:
            continue
        v = trimesh.transform_points(np.asarray(g.vertices, np.float64), T)
        mat = getattr(getattr(g.visual, "material", None), "name", None)
        parts.append(Part(paths[node], str(mat) if mat else None, v, np.asarray(g.faces, np.int64)))
    return parts


def _obj_parts(path: Path) -> list[Part] | None:
    """The parts of an OBJ file by object, group and material (None when it has one label:
    trimesh reads it then). Polygons are triangulated as fans; v/vt/vn references and
    negative indices as the format defines them."""
    labels: set[tuple] = set()
    with open(path, errors="replace") as fh:
        for line in fh:
            if line[:2] in ("o ", "g ") or line.startswith("usemtl"):
                labels.add((line[0], line.split(maxsplit=1)[1].strip() if len(line.split()) > 1 else ""))
                if len(labels) > 1:
                    break
    if len(labels) <= 1:
        return None
    verts: list = []
    tris: dict[tuple, list] = {}
    obj = grp = mat = ""
    order: list[tuple] = []
    with open(path, errors="replace") as fh:
        for line in fh:
            tok = line.split()
            if not tok:
                continue
            head = tok[0]
            if head == "v":
                verts.append(tok[1:4])
            elif head == "f":
                idx = [int(t.split("/")[0]) for t in tok[1:]]
                idx = [i - 1 if i > 0 else len(verts) + i for i in idx]
                key = (obj, grp, mat)
                if key not in tris:
                    tris[key] = []
                    order.append(key)
                tris[key].extend((idx[0], idx[k], idx[k + 1]) for k in range(1, len(idx) - 1))
            elif head == "o":
                obj, grp = " ".join(tok[1:]), ""
            elif head == "g":
                grp = " ".join(tok[1:])
            elif head == "usemtl":
                mat = " ".join(tok[1:])
    try:
        v = np.asarray(verts, dtype=np.float64).reshape(-1, 3)
    except ValueError:
        raise InputError(f"{path}: a vertex line does not have three coordinates") from None
    parts = []
    for key in order:
        f = np.asarray(tris[key], dtype=np.int64).reshape(-1, 3)
        if f.min() < 0 or f.max() >= len(v):
            raise InputError(f"{path}: a face refers to a vertex that does not exist")
        name = "/".join(x for x in key[:2] if x) or path.stem
        parts.append(Part(name, key[2] or None, v, f))
    return parts


def _urdf_scene(path: Path):
    try:
        import yourdfpy
    except ImportError:
        raise InputError(f"{path}: reading URDF needs yourdfpy: pip install yourdfpy") from None
    try:
        robot = yourdfpy.URDF.load(str(path), build_scene_graph=True, load_meshes=True)
    except Exception as e:
        raise InputError(f"{path}: cannot read the URDF ({type(e).__name__}: {e})") from None
    if robot.scene is None or not robot.scene.geometry:
        raise InputError(f"{path}: the URDF has no visual meshes that could be loaded (check the mesh file names)")
    return robot.scene  # the links placed by their joints at the zero configuration


def read_parts(path: str | os.PathLike) -> list[Part]:
    """The parts of a mesh file or of a folder of mesh files (an assembly: one part per
    file). Formats: OBJ, PLY, STL, OFF, GLB/glTF 2.0 (Draco with DracoPy), COLLADA (.dae,
    with pycollada), URDF (with yourdfpy; links at the zero configuration)."""
    import trimesh

    path = Path(path)
    if path.is_dir():
        files = sorted(p for p in path.iterdir() if p.suffix.lower() in MESH_SUFFIXES and p.is_file())
        if not files:
            raise InputError(f"{path}: the folder has no mesh files ({', '.join(MESH_SUFFIXES)})")
        return [
            Part(f"{f.stem}/{p.name}" if p.name != f.stem else f.stem, p.material, p.vertices, p.faces)
            for f in files
            for p in read_parts(f)
        ]
    suffix = path.suffix.lower()
    if suffix == ".xacro" or path.name.endswith(".urdf.xacro"):
        raise InputError(f"{path}: expand the xacro file first (xacro {path.name} -o model.urdf) and give the .urdf")
    if not path.is_file():
        raise InputError(f"{path}: no such mesh file")
    if suffix not in MESH_SUFFIXES:
        raise InputError(f"{path}: unknown mesh format {path.suffix!r}; expected one of {', '.join(MESH_SUFFIXES)}")
    if path.stat().st_size == 0:
        raise InputError(f"{path}: the file is empty")
    if suffix in (".glb", ".gltf"):
        _check_gltf(path)
    if suffix == ".obj":
        parts = _obj_parts(path)
        if parts is not None:
            return parts
    if suffix == ".dae":
        try:
            import collada  # noqa: F401
        except ImportError:
            raise InputError(f"{path}: reading COLLADA needs pycollada: pip install pycollada") from None
    try:
        scene = _urdf_scene(path) if suffix == ".urdf" else trimesh.load(str(path), force="scene", process=False)
    except InputError:
        raise
    except Exception as e:  # trimesh raises many kinds on corrupt input
        raise InputError(f"{path}: cannot read the mesh ({type(e).__name__}: {e})") from None
    parts = _scene_parts(scene)
    if not parts:
        raise InputError(f"{path}: the file has no faces (no triangle mesh in it)")
    if len(parts) == 1 and parts[0].name in ("", "geometry_0", path.name):
        parts = [Part(path.stem, parts[0].material, parts[0].vertices, parts[0].faces)]
    return parts


def weld_tolerance(vertices: np.ndarray) -> float:
    """1e-6 of the model's size, rounded down to a power of ten (the same for the same
    model in two formats)."""
    diag = float(np.linalg.norm(np.ptp(vertices, axis=0))) if len(vertices) else 0.0
    return 10.0 ** (math.floor(math.log10(diag)) - 6) if diag > 0 else 1e-9


def merge_parts(parts: list[Part], source: str) -> PartMesh:
    """One welded mesh of ``parts``; refuses a model without area before any other work."""
    if not parts:
        raise InputError(f"{source}: the model has no parts with triangles")
    v = np.concatenate([p.vertices for p in parts])
    if not np.all(np.isfinite(v)):
        raise InputError(f"{source}: the mesh has NaN or infinite vertex coordinates")
    offs = np.cumsum([0] + [len(p.vertices) for p in parts[:-1]])
    f = np.concatenate([p.faces + o for p, o in zip(parts, offs, strict=True)])
    part = np.concatenate([np.full(len(p.faces), k, np.int64) for k, p in enumerate(parts)])
    tol = weld_tolerance(v)
    key = np.round(v / tol).astype(np.int64)
    uniq, inverse = np.unique(key, axis=0, return_inverse=True)
    v, f = uniq.astype(np.float64) * tol, inverse.reshape(-1)[f]
    tri = v[f]
    area2 = np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    good = (f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 0] != f[:, 2]) & (area2 > 0)
    size = float(np.ptp(v, axis=0).max()) if len(v) else 0.0
    if good.sum() < 4 or size <= 0 or area2[good].sum() / 2 <= 1e-12 * size**2:
        raise InputError(
            f"{source}: the model has no usable faces ({int(good.sum())} of {len(f)} triangles have area, "
            f"{len(uniq)} distinct vertices, size {size:.3g} units); a Draco-compressed glTF read without its "
            "decoder, or a file of points or lines, looks like this"
        )
    f, part = f[good], part[good]
    used = np.unique(f)
    remap = np.full(len(v), -1, np.int64)
    remap[used] = np.arange(len(used))
    return PartMesh(v[used], remap[f], part, tuple(p.name for p in parts), tuple(p.material for p in parts))


def model_files(path: str | os.PathLike) -> list[Path]:
    """The files a model reads: the file itself, a .gltf's buffers and images, the mesh
    files under a .urdf's folder, an .obj's material libraries, or a folder's mesh files."""
    path = Path(path)
    if path.is_dir():
        return sorted(p for p in path.iterdir() if p.is_file() and p.suffix.lower() in MESH_SUFFIXES)
    files = [path]
    suffix = path.suffix.lower()
    if suffix == ".gltf":
        tree = gltf_header(path)
        uris = [b.get("uri", "") for key in ("buffers", "images") for b in tree.get(key, [])]
        files += [path.parent / u for u in uris if u and not u.startswith("data:") and (path.parent / u).is_file()]
    elif suffix == ".urdf":
        files += sorted(
            p for p in path.parent.rglob("*") if p.is_file() and p != path and p.suffix.lower() in MESH_SUFFIXES
        )[:10_000]
    elif suffix == ".obj":
        libs = _obj_material_libraries(path)
        files += [path.parent / lib for lib in libs if (path.parent / lib).is_file()]
    return files


def _obj_material_libraries(path: Path) -> list[str]:
    """The ``mtllib`` names of an OBJ, read line by line in pieces of at most 4 KB (a file
    without line breaks is never held whole)."""
    names: list[str] = []
    at_start = True
    with open(path, "rb") as fh:
        while line := fh.readline(4096):
            if at_start and line.startswith(b"mtllib "):
                name = line[7:].decode("utf-8", "replace").strip()
                if name and len(names) < 1000:
                    names.append(name)
            at_start = line.endswith(b"\n")
    return list(dict.fromkeys(names))


def check_model_path(path: str | os.PathLike, what: str = "mesh", folder: bool = True) -> Path:
    """``path`` when it is a model cpo can read: a regular, non-empty, readable file (or,
    with ``folder``, a folder of part files); else an InputError that says what arrived (no
    such file, a folder, a device or a pipe, an empty file, a read error). Every model path
    a user gives (the vehicle, its mountable surface) passes here before it is read."""
    p = Path(path)
    try:
        st = p.stat()
    except FileNotFoundError:
        raise InputError(f"{p}: no such file; expected a {what} file") from None
    except OSError as e:
        raise InputError(f"{p}: cannot read it ({e.strerror or e}); expected a {what} file") from None
    if stat.S_ISDIR(st.st_mode) and folder:
        return p
    if not stat.S_ISREG(st.st_mode):
        kind = "a folder" if stat.S_ISDIR(st.st_mode) else "not a regular file (a device, a pipe or a socket)"
        raise InputError(f"{p}: {kind}; expected a {what} file")
    try:
        with open(p, "rb") as fh:
            first = fh.read(1)
    except OSError as e:
        raise InputError(f"{p}: cannot read it ({e.strerror or e}); expected a {what} file") from None
    if not first:
        raise InputError(f"{p}: an empty file; expected a {what} file")
    return p


def model_digest(path: str | os.PathLike) -> str:
    """sha256 over the files a model reads (:func:`model_files`; names relative to the
    model, and each file's own sha256): the same digest as the file's for one file."""
    import hashlib

    check_model_path(path)
    files = model_files(path)
    if len(files) == 1 and files[0] == Path(path):
        return _sha256(files[0])
    base = Path(path) if Path(path).is_dir() else Path(path).parent
    h = hashlib.sha256()
    for f in files:
        h.update(f"{f.relative_to(base)}\0{_sha256(f)}\n".encode())
    return h.hexdigest()


def _sha256(path: Path) -> str:
    import hashlib

    h = hashlib.sha256()
    try:
        with open(path, "rb") as fh:
            for block in iter(lambda: fh.read(1 << 20), b""):
                h.update(block)
    except OSError as e:
        raise InputError(f"{path}: cannot read it ({e.strerror or e})") from None
    return h.hexdigest()


# bytes per triangle that reading, welding and normalizing a model holds at its peak
# (trimesh's arrays, the weld's sort, the edges; Python lists for a multi-part OBJ), measured
# on three spheres of 327,680 triangles each (983,040 in all; peak RSS less the interpreter's):
# binary STL 710 (three unshared vertices per face before the weld), GLB 500, multi-part OBJ
# 470 per face (its face-line count is doubled for polygons, so 500 per counted triangle is
# about twice the need of an all-triangle OBJ and right for quads)
LOAD_BYTES_PER_FACE = {"stl": 800, "text": 500, "binary": 600}
# at least this many bytes per byte of the file: text readers hold it whole and decoded
LOAD_BYTES_PER_FILE_BYTE = {"stl": 2.0, "text": 3.0, "binary": 1.5}


def face_estimate(path: str | os.PathLike) -> tuple[int, str]:
    """(about how many triangles the model has, how that was found), from headers (binary
    STL, PLY, OFF, glTF accessors) or a scan of an OBJ's face lines, before any parsing;
    other formats from the file size."""
    path = Path(path)
    if path.is_dir():
        files = model_files(path)
        return sum(face_estimate(f)[0] for f in files), f"the headers of {len(files)} part files"
    size = path.stat().st_size if path.is_file() else 0
    suffix = path.suffix.lower()
    try:
        with open(path, "rb") as fh:
            if suffix == ".stl":
                head = fh.read(84)
                if len(head) == 84 and 84 + 50 * struct.unpack("<I", head[80:84])[0] == size:
                    return struct.unpack("<I", head[80:84])[0], "the binary STL header"
                return size // 250, "the ASCII STL file's size"
            if suffix in (".ply", ".off"):
                head = fh.read(4096).decode("latin-1")
                if suffix == ".ply":
                    for line in head.splitlines():
                        tok = line.split()
                        if tok[:2] == ["element", "face"] and len(tok) == 3:
                            return int(tok[2]) * 2, "the PLY header (polygons as up to 2 triangles)"
                        if line.strip() == "end_header":
                            break
                else:
                    tok = " ".join(ln.split("#")[0] for ln in head.splitlines()).split()
                    tok = tok[1:] if tok and tok[0].endswith("OFF") else tok
                    if len(tok) >= 2 and tok[1].isdigit():
                        return int(tok[1]) * 2, "the OFF header (polygons as up to 2 triangles)"
            if suffix == ".obj":
                n, tail = 0, b"\n"
                for block in iter(lambda: fh.read(1 << 24), b""):
                    n += (tail + block).count(b"\nf ")
                    tail = block[-1:]
                return n * 2, "a scan of its face lines (polygons as up to 2 triangles)"
    except (OSError, ValueError, struct.error):
        pass
    if suffix in (".glb", ".gltf"):
        _check_gltf(path)  # glTF 1.0 (its tables are keyed by name) is refused with the way out first
        n = _gltf_triangles(gltf_header(path))
        if n:
            return n, "the glTF accessors (meshes instanced once)"
    return max(size // 40, 1), "the file's size"


def _gltf_triangles(tree: dict) -> int:
    """About how many triangles a glTF 2.0 document's meshes have (0 when its accessors or
    meshes are not the lists glTF 2.0 writes: the caller falls back to the file's size)."""
    acc, meshes = tree.get("accessors", []), tree.get("meshes", [])
    if not isinstance(acc, list) or not isinstance(meshes, list):
        return 0
    n = 0
    for mesh in meshes:
        prims = mesh.get("primitives", []) if isinstance(mesh, dict) else []
        for prim in prims if isinstance(prims, list) else []:
            if not isinstance(prim, dict):
                continue
            i = prim.get("indices")
            if not (isinstance(i, int) and 0 <= i < len(acc)):
                attrs = prim.get("attributes", {})
                i = attrs.get("POSITION") if isinstance(attrs, dict) else None
            if isinstance(i, int) and 0 <= i < len(acc) and isinstance(acc[i], dict):
                count = acc[i].get("count", 0)
                n += int(count) // 3 if isinstance(count, int) and count > 0 else 0
    return n


def load_bytes(path: str | os.PathLike) -> tuple[float, str]:
    """(bytes reading the model will need at its peak, what that is)."""
    n, how = face_estimate(path)
    suffix = Path(path).suffix.lower()
    kind = (
        "stl"
        if suffix == ".stl" or Path(path).is_dir()
        else "text"
        if suffix in (".obj", ".dae", ".urdf")
        else "binary"
    )
    size = model_size(path)
    by_faces = float(n) * LOAD_BYTES_PER_FACE[kind]
    by_size = float(size) * LOAD_BYTES_PER_FILE_BYTE[kind]  # the reader holds the file, decoded
    if by_size > by_faces:
        return by_size, f"a {size / 1e6:,.1f} MB file read whole ({LOAD_BYTES_PER_FILE_BYTE[kind]:g} x its size)"
    return by_faces, f"about {n:,} triangles, from {how}"


def model_size(path: str | os.PathLike) -> int:
    """Bytes of a model file, or of all part files of a model folder."""
    p = Path(path)
    try:
        if p.is_dir():
            return sum(f.stat().st_size for f in model_files(p))
        return p.stat().st_size
    except OSError:
        return 0


def decimate(pm: PartMesh, max_faces: int) -> tuple[PartMesh, str]:
    """``pm`` with at most about ``max_faces`` triangles, each part simplified by quadric
    decimation (open3d) to its share; (mesh, note)."""
    import open3d as o3d

    if max_faces < 4:
        raise InputError(f"max_faces must be >= 4, got {max_faces}")
    if len(pm.faces) <= max_faces:
        return pm, ""
    parts = []
    for k, (name, mat) in enumerate(zip(pm.names, pm.materials, strict=True)):
        f = pm.faces[pm.face_part == k]
        if len(f) == 0:
            continue
        target = max(4, int(max_faces * len(f) / len(pm.faces)))
        used = np.unique(f)
        v = pm.vertices[used]
        f = np.searchsorted(used, f)
        if len(f) > target:
            m = o3d.geometry.TriangleMesh(o3d.utility.Vector3dVector(v), o3d.utility.Vector3iVector(f.astype(np.int32)))
            m = m.simplify_quadric_decimation(target_number_of_triangles=target)
            v, f = np.asarray(m.vertices, np.float64), np.asarray(m.triangles, np.int64)
        parts.append(Part(name, mat, v, f))
    out = merge_parts(parts, "the decimated model")
    return out, f"decimated from {len(pm.faces):,} to {len(out.faces):,} triangles (max_faces={max_faces:,})"
