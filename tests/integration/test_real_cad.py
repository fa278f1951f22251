"""Real CAD: a vehicle's parts kept through loading (cameras only where they may be
mounted, every part occluding), the up axis found on rotated copies, every format loaded
or refused with one line, guards before parsing. Every model is built here with trimesh
(or pycollada and a URDF text); nothing is downloaded."""

import numpy as np
import pytest
import trimesh

import cpo
from cpo.core.errors import InputError, ResourceError
from cpo.generators.mesh_io import load_mesh, normalize_mesh, part_mesh
from cpo.generators.rules import PhysicalRule, rule_of
from cpo.generators.up_axis import AXES, rotation

WHEELS = [(1.4, 1.15), (1.4, -1.15), (-1.4, 1.15), (-1.4, -1.15)]
SMALL = {"spacing": 0.35, "yaw_step": 30.0, "point_spacing": 0.6}  # a quick build


def machine() -> dict[str, trimesh.Trimesh]:
    """A z-up wheeled machine (metres): body, cab, four wheels, a boom and a bucket."""
    body = trimesh.creation.box((4.0, 2.0, 1.5))
    body.apply_translation((0, 0, 1.35))
    cab = trimesh.creation.box((1.2, 1.8, 1.0))
    cab.apply_translation((-1.0, 0, 2.6))
    parts = {"body": body, "cab": cab}
    for i, (x, y) in enumerate(WHEELS):
        w = trimesh.creation.cylinder(0.45, 0.35, sections=24)
        w.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, (1, 0, 0)))
        w.apply_translation((x, y, 0.45))
        parts[f"wheel_{i}"] = w
    boom = trimesh.creation.box((2.0, 0.3, 0.3))
    boom.apply_translation((2.9, 0, 2.4))
    bucket = trimesh.creation.box((0.6, 1.6, 0.6))
    bucket.apply_translation((4.1, 0, 1.8))
    return parts | {"boom": boom, "bucket": bucket}


def scene_of(parts: dict, up: str = "z", scale: float = 1.0) -> trimesh.Scene:
    """The parts as a scene whose ``up`` axis is up (a copy rotated from z-up), in units of
    1/scale metres."""
    T = np.eye(4)
    T[:3, :3] = rotation(up).T / scale  # the inverse of the rotation that takes up to +z
    sc = trimesh.Scene()
    for name, m in parts.items():
        m = m.copy()
        m.apply_transform(T)
        sc.add_geometry(m, node_name=name, geom_name=f"{name}_mesh")
    return sc


@pytest.fixture(scope="module")
def glb(tmp_path_factory):
    path = tmp_path_factory.mktemp("cad") / "machine.glb"
    scene_of(machine(), "y").export(path)  # the glTF convention
    return path


def test_cameras_only_on_the_parts_allowed_and_every_part_occludes(glb):
    inst = cpo.instance(mesh=glb, no_mount_parts="wheel*,boom*,bucket*", **SMALL)
    parts = [p["name"] for p in inst.meta["mount_parts"]["parts"]]
    assert sorted(parts) == sorted(machine())
    allowed = {p["name"] for p in inst.meta["mount_parts"]["parts"] if p["mountable"]}
    assert allowed == {"body", "cab"}
    assert inst.meta["counts"]["dropped_on_excluded_parts"] > 0
    on = np.asarray(inst.positions.column("part").to_pylist())
    assert {parts[k] for k in np.unique(on)} <= allowed  # no candidate mount on an excluded part
    r = cpo.solve(inst, cpo.MaxCoverage(n=4), method="highs", time_limit=120)
    assert r.verified and r.status == "optimal"
    assert {parts[on[c.position_id]] for c in r.cameras} <= allowed
    # the excluded parts are in the vehicle every line of sight is tested against
    m, _ = normalize_mesh(load_mesh(glb), up_axis="auto")
    pm = part_mesh(m)
    verts, faces = inst.vehicle
    assert len(faces) == len(pm.faces) and np.allclose(np.sort(verts, axis=0), np.sort(pm.vertices, axis=0), atol=1e-6)
    keep = np.isin(pm.face_part, [pm.names.index(n) for n in ("body", "cab")])
    rule = rule_of(inst)
    bare = PhysicalRule(rule.camera, rule.points, (pm.vertices, pm.faces[keep]))
    cams = inst.cameras(range(0, inst.n_poses, 7))
    with_parts, without = rule.evaluate(cams).views, bare.evaluate(cams).views
    assert (with_parts > without).sum() == 0 and (without > with_parts).sum() > 100  # the excluded parts hide points


def test_wheels_are_excluded_by_default_and_can_be_asked_for(glb):
    rows = cpo.parts(glb)
    mount = {r["name"]: r["mountable"] for r in rows}
    assert not any(v for k, v in mount.items() if k.startswith("wheel")) and mount["body"] and mount["boom"]
    rows = cpo.parts(glb, mount_parts="wheel_0,body")
    assert {r["name"] for r in rows if r["mountable"]} == {"wheel_0", "body"}
    with pytest.raises(InputError, match="no part is left"):
        cpo.parts(glb, mount_parts="chassis*")
    body = next(r for r in rows if r["name"] == "body")
    assert body["triangles"] == 12 and np.allclose(body["extents"], (4.0, 2.0, 1.5))


def test_a_mountable_surface_mesh_limits_the_mounts(tmp_path, glb):
    surface = scene_of({k: v for k, v in machine().items() if k == "bucket"}, "y").to_mesh()  # the file's frame
    surface.export(tmp_path / "bucket-surface.stl")
    inst = cpo.instance(mesh=glb, mount_surface=str(tmp_path / "bucket-surface.stl"), **SMALL)
    names = [p["name"] for p in inst.meta["mount_parts"]["parts"]]
    on = {names[k] for k in inst.positions.column("part").to_pylist()}
    assert on == {"bucket"} and inst.meta["source"]["mount_surface_sha256"]
    with pytest.raises(InputError, match="no face of the vehicle lies within"):
        far = trimesh.creation.box((1, 1, 1))
        far.apply_translation((50, 50, 50))
        far.export(tmp_path / "far.stl")
        cpo.instance(mesh=glb, mount_surface=str(tmp_path / "far.stl"), **SMALL)


def test_keep_out_regions_drop_mounts(glb):
    inst = cpo.instance(mesh=glb, keep_out="box:-5,-5,2.0,5,5,9;sphere:0,0,0,0.5", **SMALL)
    z = np.asarray(inst.positions.column("z").to_pylist())
    assert inst.meta["counts"]["dropped_in_keep_out"] > 0 and z.max() < 2.0
    with pytest.raises(InputError, match="keep-out region"):
        cpo.instance(mesh=glb, keep_out="cube:1,2,3", **SMALL)


@pytest.mark.parametrize("up", AXES)
@pytest.mark.parametrize("fmt", ["glb", "stl", "obj"])
def test_up_auto_finds_the_axis_of_rotated_copies(tmp_path, up, fmt):
    reference, _ = normalize_mesh(load_mesh(_export(tmp_path / "z", "z", "glb")), up_axis="z")
    m, rep = normalize_mesh(load_mesh(_export(tmp_path / up.replace("-", "m"), up, fmt)), up_axis="auto")
    assert rep.up_axis == up, rep.up_reason
    assert "mirror-symmetric width" in rep.up_reason and any("up axis" in n for n in rep.notes)
    assert np.allclose(np.sort(m.vertices, axis=0), np.sort(reference.vertices, axis=0), atol=1e-6)


def _export(stem, up: str, fmt: str, scale: float = 1.0):
    path = stem.with_suffix(f".{fmt}")
    sc = scene_of(machine(), up, scale)
    (sc if fmt != "stl" else sc.to_mesh()).export(path)
    return path


def test_a_rotated_scaled_copy_gives_the_same_instance(tmp_path):
    a = cpo.instance(mesh=_export(tmp_path / "m", "z", "glb"), **SMALL)
    b = cpo.instance(mesh=_export(tmp_path / "cm", "x", "obj", scale=0.01), unit="cm", **SMALL)
    assert b.meta["source"]["mesh_report"]["up_axis"] == "x"
    assert a.n_poses == b.n_poses and (a.visibility != b.visibility).nnz == 0


def test_the_same_geometry_in_two_formats_gives_the_same_instance(tmp_path):
    from cpo.generators.synthetic import vehicle_mesh

    car = vehicle_mesh("car")
    car.export(tmp_path / "car.off")  # text, 10 decimals
    car.export(tmp_path / "car.ply")  # binary float32: vertices differ by up to 1e-7
    a = cpo.instance(mesh=tmp_path / "car.off", up="z", **SMALL)
    b = cpo.instance(mesh=tmp_path / "car.ply", up="z", **SMALL)
    assert a.n_poses == b.n_poses and (a.visibility != b.visibility).nnz == 0
    pa, pb = (np.stack([i.column("poses", c) for c in ("x", "y", "z")], axis=1) for i in (a, b))
    assert np.array_equal(pa, pb)  # the same camera positions, to the last bit


def test_multi_part_formats_keep_their_parts(tmp_path):
    parts = machine()
    # OBJ with objects and materials
    lines, off = [], 1
    for name, m in parts.items():
        lines += [f"o {name}", f"usemtl {'rubber' if name.startswith('wheel') else 'paint'}"]
        lines += [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in m.vertices]
        lines += [f"f {a + off} {b + off} {c + off}" for a, b, c in m.faces]
        off += len(m.vertices)
    (tmp_path / "m.obj").write_text("\n".join(lines) + "\n")
    rows = cpo.parts(tmp_path / "m.obj", up="z")
    assert sorted(r["name"] for r in rows) == sorted(parts)
    assert {r["material"] for r in rows} == {"rubber", "paint"}
    # a folder of STL parts (an assembly)
    folder = tmp_path / "assembly"
    folder.mkdir()
    for name, m in parts.items():
        m.export(folder / f"{name}.stl")
    rows = cpo.parts(folder, up="z")
    assert sorted(r["name"] for r in rows) == sorted(parts)
    # COLLADA through pycollada
    _write_dae(parts, tmp_path / "m.dae")
    rows = cpo.parts(tmp_path / "m.dae", up="z")
    assert len(rows) == len(parts) and sum(r["triangles"] for r in rows) == sum(len(m.faces) for m in parts.values())
    # URDF: links placed by their joints at the zero configuration
    rows = cpo.parts(_write_urdf(tmp_path / "urdf"), up="z")
    wheels = [r for r in rows if r["name"].startswith("wheel_")]
    assert len(rows) == 5 and len(wheels) == 4 and not any(r["mountable"] for r in wheels)
    m, _ = normalize_mesh(load_mesh(tmp_path / "urdf" / "machine.urdf"), up_axis="z")
    assert np.allclose(m.extents, (4.0, 2.65, 2.1), atol=1e-6)  # the wheels under the body, not at its centre


def _write_dae(parts, path):
    import collada
    from collada import geometry, material, scene, source

    doc = collada.Collada()
    effect = material.Effect("effect0", [], "phong", diffuse=(0.5, 0.5, 0.5))
    mat = material.Material("material0", "paint", effect)
    doc.effects.append(effect)
    doc.materials.append(mat)
    nodes = []
    for name, m in parts.items():
        vs = source.FloatSource(f"{name}-verts", np.asarray(m.vertices, np.float32).ravel(), ("X", "Y", "Z"))
        geom = geometry.Geometry(doc, f"{name}-geom", name, [vs])
        inputs = source.InputList()
        inputs.addInput(0, "VERTEX", f"#{name}-verts")
        geom.primitives.append(geom.createTriangleSet(np.asarray(m.faces).ravel(), inputs, "materialref"))
        doc.geometries.append(geom)
        node = scene.GeometryNode(geom, [scene.MaterialNode("materialref", mat, inputs=[])])
        nodes.append(scene.Node(name, children=[node]))
    doc.scenes.append(scene.Scene("machine", nodes))
    doc.scene = doc.scenes[0]
    doc.write(str(path))


def _write_urdf(folder):
    folder.mkdir()
    machine()["body"].export(folder / "body.stl")
    trimesh.creation.cylinder(0.45, 0.35, sections=24).export(folder / "wheel.stl")
    links = "".join(
        f'<link name="wheel_{i}"><visual><geometry><mesh filename="wheel.stl"/></geometry></visual></link>'
        f'<joint name="axle_{i}" type="continuous"><parent link="body"/><child link="wheel_{i}"/>'
        f'<origin xyz="{x} {y} 0.45" rpy="1.5707963267948966 0 0"/><axis xyz="0 0 1"/></joint>'
        for i, (x, y) in enumerate(WHEELS)
    )
    body = '<link name="body"><visual><geometry><mesh filename="body.stl"/></geometry></visual></link>'
    (folder / "machine.urdf").write_text(f'<robot name="machine">{body}{links}</robot>')
    return folder / "machine.urdf"


def test_draco_gltf_loads_with_its_decoder_and_says_what_is_missing(tmp_path, hide_package):
    path = tmp_path / "draco.glb"
    scene_of(machine(), "y").export(path, extension_draco=True)
    plain, _ = normalize_mesh(load_mesh(tmp_path / _plain(tmp_path)), up_axis="auto")
    m, _ = normalize_mesh(load_mesh(path), up_axis="auto")
    assert len(m.faces) == len(plain.faces) and np.allclose(m.extents, plain.extents, atol=1e-3)
    hide_package("DracoPy")
    with pytest.raises(InputError, match=r"Draco-compressed.*pip install DracoPy"):
        load_mesh(path)


def _plain(tmp_path):
    scene_of(machine(), "y").export(tmp_path / "plain.glb")
    return "plain.glb"


def test_unreadable_formats_are_refused_in_one_line(tmp_path, hide_package):
    old = tmp_path / "old.gltf"
    old.write_text('{"asset": {"version": "1.0"}, "meshes": {}}')
    with pytest.raises(InputError, match=r"glTF 1.0 is not supported \(only glTF 2.0\); convert it"):
        load_mesh(old)
    xacro = tmp_path / "machine.urdf.xacro"
    xacro.write_text("<robot/>")
    with pytest.raises(InputError, match="expand the xacro file first"):
        load_mesh(xacro)
    _write_dae(machine(), tmp_path / "m.dae")
    hide_package("collada")
    with pytest.raises(InputError, match="COLLADA needs pycollada"):
        load_mesh(tmp_path / "m.dae")
    hide_package("yourdfpy")
    with pytest.raises(InputError, match="URDF needs yourdfpy"):
        load_mesh(_write_urdf(tmp_path / "u"))


def test_a_gltf_1_binary_is_refused_with_the_way_out_by_every_command(tmp_path, capsys):
    """A glTF 1.0 GLB (its meshes and accessors are tables keyed by name) is refused in one
    line by cpo info and the build, before any estimate reads its tables as glTF 2.0's lists."""
    import json
    import struct

    from cpo.cli import main
    from cpo.generators.mesh_parts import face_estimate

    doc = {"asset": {"version": "1.0"}, "meshes": {"body": {"primitives": [{"indices": "a"}]}}, "accessors": {"a": {}}}
    body = json.dumps(doc).encode()
    body += b" " * (-len(body) % 4)
    glb = tmp_path / "old.glb"
    glb.write_bytes(b"glTF" + struct.pack("<IIII", 1, 20 + len(body), len(body), 0) + body)
    assert main(["info", str(glb)]) == 2
    assert "glTF 1.0 is not supported (only glTF 2.0); convert it" in capsys.readouterr().err
    with pytest.raises(InputError, match=r"glTF 1.0 is not supported"):
        cpo.instance(mesh=glb)
    odd = tmp_path / "odd.gltf"  # says 2.0 but keeps 1.0's tables: the size estimate, no crash
    odd.write_text(json.dumps({**doc, "asset": {"version": "2.0"}}))
    assert face_estimate(odd)[1] == "the file's size"


def test_a_degenerate_model_is_refused_before_any_work(tmp_path):
    flat = trimesh.Trimesh(np.zeros((6, 3)), [[0, 1, 2], [3, 4, 5]], process=False)  # 6 points, no area
    flat.export(tmp_path / "flat.ply")
    with pytest.raises(InputError, match=r"no usable faces.*Draco-compressed glTF read without its decoder"):
        cpo.instance(mesh=tmp_path / "flat.ply")


def test_reading_is_guarded_before_parsing_and_max_faces_decimates(tmp_path, glb):
    with pytest.raises(ResourceError, match=r"reading machine.glb would need about .* triangles, from the glTF"):
        cpo.instance(mesh=glb, max_memory="100K", **SMALL)
    ball = trimesh.creation.icosphere(subdivisions=5, radius=2.0)  # 20480 triangles
    ball.apply_translation((0, 0, 2.0))
    ball.export(tmp_path / "ball.stl")
    m = load_mesh(tmp_path / "ball.stl", max_faces=2000)
    assert 1500 <= len(m.faces) <= 2000 and "decimated from 20,480" in m.metadata["load_notes"][0]


def test_units_and_size_messages(tmp_path):
    dm = _export(tmp_path / "dm", "z", "glb", scale=0.1)  # 64 units long
    with pytest.raises(InputError, match=r"it would be in dm 6.4 m \(-s unit=dm\), in feet 19.5 m") as e:
        cpo.instance(mesh=dm, up="z", **SMALL)
    assert "in inches 1.63 m (-s unit=in), in cm 0.64 m" in str(e.value)  # every fitting unit, likeliest first
    fire = _export(tmp_path / "fire", "z", "glb", scale=6.4 / 124)  # 124 units: a 12.4 m fire truck in dm
    with pytest.raises(InputError, match=r"it would be in inches 3.15 m \(-s unit=in\), in dm 12.4 m \(-s unit=dm\)"):
        cpo.instance(mesh=fire, up="z", **SMALL)
    inst = cpo.instance(mesh=dm, up="z", unit="dm", **SMALL)
    rep = inst.meta["source"]["mesh_report"]
    assert rep["scale"] == pytest.approx(0.1) and np.allclose(rep["extents"], (6.4, 2.65, 3.1), atol=1e-6)
    toy = _export(tmp_path / "toy", "z", "glb", scale=6.4)  # plausible in metres, but a 1 m "vehicle"
    inst = cpo.instance(mesh=toy, up="z", **SMALL)
    assert any("1 m long, unusual for a vehicle" in n for n in inst.meta["source"]["mesh_report"]["notes"])
    assert any(n.startswith("only ") and "candidate mounts" in n for n in inst.meta["mount_parts"]["notes"])


def test_cpo_info_lists_the_parts_of_a_file(glb, capsys):
    from cpo.cli import main

    assert main(["info", str(glb), "-s", "no_mount_parts=boom*"]) == 0
    out = capsys.readouterr().out
    assert "8 parts" in out and "up axis y" in out
    line = next(ln for ln in out.splitlines() if ln.strip().startswith("boom "))
    assert line.split()[-2] == "no" and "wheel_0" in out


def test_a_large_sparse_obj_is_refused_from_its_size_without_being_held(tmp_path):
    """An OBJ of 400 MB with a single line (zeros after one triangle): its face lines say 2
    triangles, but a text reader holds the whole file decoded -- refused from the size, in a
    fresh process whose peak memory stays far below the file (the material-library scan
    reads it in 4 KB pieces)."""
    import os
    import subprocess
    import sys

    big = tmp_path / "sparse.obj"
    with open(big, "wb") as f:
        f.write(b"mtllib parts.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
        f.truncate(400 * 2**20)  # a hole: no disk, no line breaks
    code = (
        "import sys, cpo\n"
        "from cpo.generators.mesh_parts import _obj_material_libraries\n"
        "assert _obj_material_libraries(sys.argv[1]) == ['parts.mtl']\n"
        "try:\n    cpo.instance(mesh=sys.argv[1], max_memory='1G')\n"
        "except cpo.ResourceError as e:\n    print('REFUSED', e)\n"
        # VmHWM: this process's own peak (ru_maxrss would also count the parent's pages at fork)
        "print('PEAK_KB', next(ln.split()[1] for ln in open('/proc/self/status') if ln.startswith('VmHWM')))\n"
    )
    env = dict(os.environ, CPO_INSTANCE_DIR=str(tmp_path / "inst"))
    out = subprocess.run([sys.executable, "-c", code, str(big)], capture_output=True, text=True, env=env).stdout
    assert "REFUSED reading sparse.obj would need about 1.2 GiB" in out and "file read whole" in out, out
    peak_kb = int(out.split("PEAK_KB")[1])
    assert peak_kb < 400 * 1024  # KB; measured 247 MB (the interpreter with open3d and trimesh)


def test_info_lists_the_parts_of_a_model_whose_unit_is_not_yet_given(tmp_path, capsys):
    """`cpo info` lists a model's parts before its size is settled: the refusal a build
    would give (naming the units that fit) is its first note, not an error."""
    from cpo.cli import main

    box = trimesh.creation.box(extents=(400, 200, 150))  # a car in cm
    box.apply_translation((0, 0, 75))
    box.export(tmp_path / "car_cm.obj")
    assert main(["info", str(tmp_path / "car_cm.obj"), "-s", "up=z"]) == 0
    out = capsys.readouterr().out
    assert "1 parts" in out and "a build is refused until the size is given" in out and "in cm 4 m (-s unit=cm)" in out
    assert "unusual for a vehicle" not in out
    with pytest.raises(InputError, match="outside the plausible"):
        cpo.instance(mesh=tmp_path / "car_cm.obj", up="z")
