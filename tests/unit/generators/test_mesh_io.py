"""Meshes: formats, normalization, voxelization, and bad input."""

import numpy as np
import pytest
import trimesh

from cpo.core.errors import InputError
from cpo.generators.mesh_io import load_mesh, normalize_mesh, voxel_surface_mesh, voxelize, voxelize_to_cube


@pytest.mark.parametrize("suffix", [".obj", ".ply", ".stl", ".glb", ".off"])
def test_formats(tmp_path, suffix):
    box = trimesh.creation.box(extents=(4.0, 2.0, 1.0))
    p = tmp_path / f"box{suffix}"
    box.export(p)
    m = load_mesh(p)
    assert len(m.faces) == 12
    n, rep = normalize_mesh(m, up_axis="z")
    assert np.allclose(n.bounds, [[-2, -1, 0], [2, 1, 1]])
    assert rep.watertight and rep.n_boundary_edges == 0 and not rep.notes


def test_up_axis_and_length(tmp_path):
    box = trimesh.creation.box(extents=(4.0, 1.0, 2.0))  # y is up: 1 tall
    n, _ = normalize_mesh(box, up_axis="y", length_m=8.0)
    assert np.allclose(n.extents, [8.0, 4.0, 2.0])  # x=4 -> 8, z=2 -> horizontal 4, y=1 -> up 2
    assert np.isclose(n.bounds[0, 2], 0.0)
    with pytest.raises(InputError, match="up axis"):
        normalize_mesh(box, up_axis="w")


def test_ground_plane_is_removed():
    body = trimesh.creation.box(extents=(2.0, 1.0, 1.0))
    body.apply_translation([0, 0, 0.8])
    ground = trimesh.Trimesh([[-10, -10, 0], [10, -10, 0], [10, 10, 0], [-10, 10, 0]], [[0, 1, 2], [0, 2, 3]])
    m = trimesh.util.concatenate([body, ground])
    n, rep = normalize_mesh(m, up_axis="z", remove_ground="auto")
    assert rep.removed_ground_faces == 2
    assert np.allclose(n.extents, [2.0, 1.0, 1.0]) and np.isclose(n.bounds[0, 2], 0.0)
    kept, rep2 = normalize_mesh(m, up_axis="z", remove_ground="no")
    assert rep2.removed_ground_faces == 0 and np.allclose(kept.extents[:2], [20, 20])
    # a vehicle standing on its own flat bottom keeps it
    _, rep3 = normalize_mesh(trimesh.creation.box(extents=(2, 1, 1)), up_axis="z")
    assert rep3.removed_ground_faces == 0


def test_not_watertight_is_reported(data_file):
    m = load_mesh(data_file("meshes/bulldoser.obj"))
    n, rep = normalize_mesh(m, up_axis="y")
    assert not rep.watertight and rep.n_boundary_edges > 0
    assert any("not watertight" in s for s in rep.notes)
    cube = voxelize_to_cube(n, 32)
    z, y, _x = np.nonzero(cube)
    assert cube.shape == (32, 32, 32) and z.max() == 31 and y.min() == 0  # long axis fitted to the cube, y up


def test_voxelize_fills_the_interior():
    box = trimesh.creation.box(extents=(2.0, 2.0, 2.0))
    occ, _origin = voxelize(box, 0.25, fill=True)
    shell, _ = voxelize(box, 0.25, fill=False)
    assert occ.sum() > shell.sum()
    assert occ[occ.shape[0] // 2, occ.shape[1] // 2, occ.shape[2] // 2]


def test_voxel_surface_mesh_is_closed():
    occ = np.zeros((3, 4, 5), bool)
    occ[1, 1:3, 1:4] = True
    v, f = voxel_surface_mesh(occ, pitch=0.5)
    m = trimesh.Trimesh(v, f)
    assert m.is_watertight and np.isclose(m.volume, occ.sum() * 0.125)


@pytest.mark.parametrize(
    "name, content, message",
    [
        ("empty.obj", b"", "empty"),
        ("points.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\n", "no faces"),
        ("junk.stl", b"\x00\x01garbage" * 3, "no faces"),
        ("dangling.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n", "cannot read"),
        ("model.fbx", b"data", "unknown mesh format"),
    ],
)
def test_bad_meshes(tmp_path, name, content, message):
    p = tmp_path / name
    p.write_bytes(content)
    with pytest.raises(InputError) as e:
        load_mesh(p)
    assert str(p) in str(e.value) and message in str(e.value)
