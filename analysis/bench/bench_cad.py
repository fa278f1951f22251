"""Benchmark (not a test): real-CAD handling on multi-part vehicle models made here with
trimesh (nothing downloaded): every format loaded (or refused) with its parts and up axis,
and a wheeled machine solved with cameras only on its body and cab.

    python analysis/bench/bench_cad.py [--out DIR] [--picture PNG]

Writes DIR/cad.md (the format table and the solve) and the solve's picture (--picture,
default DIR/cad-machine.png).
"""

from __future__ import annotations

import argparse
import platform
import tempfile
import time
from pathlib import Path

import numpy as np
import trimesh

import cpo
from cpo.analysis.pictures import result_picture
from cpo.core.errors import Error
from cpo.generators.mesh_io import load_mesh, normalize_mesh
from cpo.generators.up_axis import rotation

WHEELS = [(1.4, 1.15), (1.4, -1.15), (-1.4, 1.15), (-1.4, -1.15)]


def machine() -> dict[str, trimesh.Trimesh]:
    """A z-up wheeled loader (metres): body, cab, four wheels, a boom and a bucket."""
    parts = {"body": _box((4.0, 2.0, 1.5), (0, 0, 1.35)), "cab": _box((1.2, 1.8, 1.0), (-1.0, 0, 2.6))}
    for i, (x, y) in enumerate(WHEELS):
        w = trimesh.creation.cylinder(0.45, 0.35, sections=24)
        w.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, (1, 0, 0)))
        w.apply_translation((x, y, 0.45))
        parts[f"wheel_{i}"] = w
    return parts | {"boom": _box((2.0, 0.3, 0.3), (2.9, 0, 2.4)), "bucket": _box((0.6, 1.6, 0.6), (4.1, 0, 1.8))}


def _box(size, at) -> trimesh.Trimesh:
    b = trimesh.creation.box(size)
    b.apply_translation(at)
    return b


def _scene(up: str) -> trimesh.Scene:
    T = np.eye(4)
    T[:3, :3] = rotation(up).T
    sc = trimesh.Scene()
    for name, m in machine().items():
        m = m.copy()
        m.apply_transform(T)
        sc.add_geometry(m, node_name=name, geom_name=f"{name}_mesh")
    return sc


def _files(folder: Path) -> list[tuple[str, Path]]:
    """(what, file) for every format and failure mode."""
    out = []
    _scene("y").export(folder / "machine.glb")
    out.append(("GLB, y up (glTF convention), 8 nodes", folder / "machine.glb"))
    _scene("y").export(folder / "draco.glb", extension_draco=True)
    out.append(("GLB, Draco-compressed", folder / "draco.glb"))
    _scene("z").export(folder / "z_up.glb")
    out.append(("GLB, z up (against the convention)", folder / "z_up.glb"))
    _scene("z").to_mesh().export(folder / "machine.stl")
    out.append(("STL, z up, one solid", folder / "machine.stl"))
    _scene("-x").export(folder / "machine.obj")
    out.append(("OBJ, -x up, 8 objects", folder / "machine.obj"))
    _scene("z").to_mesh().export(folder / "machine.ply")
    out.append(("PLY, z up", folder / "machine.ply"))
    _scene("z").to_mesh().export(folder / "machine.off")
    out.append(("OFF, z up", folder / "machine.off"))
    asm = folder / "assembly"
    asm.mkdir()
    for name, m in machine().items():
        m.export(asm / f"{name}.stl")
    out.append(("a folder of 8 STL parts", asm))
    (folder / "old.gltf").write_text('{"asset": {"version": "1.0"}}')
    out.append(("glTF 1.0", folder / "old.gltf"))
    (folder / "m.urdf.xacro").write_text("<robot/>")
    out.append(("URDF as xacro", folder / "m.urdf.xacro"))
    trimesh.Trimesh(np.zeros((6, 3)), [[0, 1, 2], [3, 4, 5]], process=False).export(folder / "flat.ply")
    out.append(("6 points, no area", folder / "flat.ply"))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, default=Path("results/bench-cad"))
    ap.add_argument("--picture", type=Path)
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    lines = [f"# real CAD ({platform.machine()}, {platform.python_version()})", ""]
    lines += ["| model | parts | triangles | up axis | extents (m) | what cpo says |", "|---|---|---|---|---|---|"]
    with tempfile.TemporaryDirectory() as tmp:
        for what, path in _files(Path(tmp)):
            try:
                t = time.perf_counter()
                _, rep = normalize_mesh(load_mesh(path), up_axis="auto")
                ext = " x ".join(f"{e:.3g}" for e in rep.extents)
                said = f"loaded in {time.perf_counter() - t:.2f} s; {rep.up_reason.split(':')[0]}"
                lines.append(f"| {what} | {len(rep.parts)} | {rep.n_faces} | {rep.up_axis} | {ext} | {said} |")
            except Error as e:
                lines.append(f"| {what} | - | - | - | - | refused: {str(e).split(': ', 1)[-1]} |")
            print(lines[-1], flush=True)
        glb = Path(tmp) / "machine.glb"
        inst = cpo.instance(mesh=glb, no_mount_parts="wheel*,boom*,bucket*", folder="bench-cad-machine", force=True)
        r = cpo.solve(inst, cpo.MaxCoverage(n=5), method="highs", time_limit=300, progress=False)
    names = [p["name"] for p in inst.meta["mount_parts"]["parts"]]
    part_of = inst.positions.column("part").to_pylist()
    on = [names[part_of[c.position_id]] for c in r.cameras]
    lines += [
        "",
        f"machine.glb, -s no_mount_parts='wheel*,boom*,bucket*': {inst.n_poses} poses, "
        f"{inst.meta['counts']['dropped_on_excluded_parts']} shell cells dropped on excluded parts; "
        f"highs n = 5: {r.status.value}, objective {r.objective:g} (bound {r.bound:g}), "
        f"{r.coverage_pct:.2f} % covered in {r.time_s:.1f} s; cameras on {', '.join(on)}",
    ]
    print(lines[-1])
    picture = args.picture or args.out / "cad-machine.png"
    print(result_picture(inst, r, picture))
    (args.out / "cad.md").write_text("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
