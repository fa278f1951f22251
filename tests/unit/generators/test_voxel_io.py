import numpy as np
import pytest

from cpo.core.errors import InputError
from cpo.generators.voxel_io import read_binvox, read_voxels, read_vtk, write_vtk


def _grid(seed=0, shape=(5, 4, 3)):
    rng = np.random.default_rng(seed)
    g = rng.random(shape) < 0.4
    g[0, 0, 0] = True
    return g


@pytest.mark.parametrize("binary", [True, False])
def test_vtk_round_trip(tmp_path, binary):
    g = _grid()
    p = write_vtk(tmp_path / "g.vtk", g, binary=binary)
    back = read_vtk(p)
    assert back.occupancy.shape == g.shape
    assert np.array_equal(back.occupancy, g)
    assert read_voxels(p).n_occupied == int(g.sum())


def test_vtk_x_index_fastest(tmp_path):
    g = np.zeros((2, 3, 4), bool)  # nz=2, ny=3, nx=4
    g[1, 2, 3] = True
    p = write_vtk(tmp_path / "g.vtk", g)
    text = p.read_bytes()
    assert b"DIMENSIONS 4 3 2" in text
    assert read_vtk(p).shape_xyz == (4, 3, 2)
    assert read_vtk(p).occupancy[1, 2, 3]


def _binvox_bytes(occ_zyx, dims=None):
    occ_xzy = np.asarray(occ_zyx).transpose(2, 0, 1)  # [z, y, x] -> [x, z, y]
    flat = occ_xzy.ravel().astype(np.uint8)
    runs = []
    i = 0
    while i < len(flat):
        j = i
        while j < len(flat) and flat[j] == flat[i] and j - i < 255:
            j += 1
        runs += [flat[i], j - i]
        i = j
    d = dims or occ_zyx.shape[::-1]
    header = f"#binvox 1\ndim {d[0]} {d[1]} {d[2]}\ntranslate 0 0 0\nscale 1\ndata\n".encode()
    return header + bytes(runs)


def test_binvox_index_order(tmp_path):
    occ = np.zeros((4, 4, 4), bool)
    occ[1, 2, 3] = True  # z=1, y=2, x=3
    p = tmp_path / "m.binvox"
    p.write_bytes(_binvox_bytes(occ))
    g = read_binvox(p)
    assert np.array_equal(g.occupancy, occ)


def test_binvox_flat_index_rule(tmp_path):
    """flat index i -> x = i / d^2, z = (i / d) mod d, y = i mod d."""
    d = 4
    i = 2 * d * d + 3 * d + 1  # x=2, z=3, y=1
    flat = np.zeros(d**3, np.uint8)
    flat[i] = 1
    runs = []
    for v in flat:
        runs += [int(v), 1]
    p = tmp_path / "m.binvox"
    p.write_bytes(b"#binvox 1\ndim 4 4 4\ntranslate 0 0 0\nscale 1\ndata\n" + bytes(runs))
    g = read_binvox(p)
    assert g.occupancy[3, 1, 2]  # [z, y, x]
    assert g.n_occupied == 1


def test_real_files(data_file):
    g = read_voxels(data_file("voxels/bulldoser_32.vtk"))
    assert g.occupancy.shape == (32, 32, 32) and g.n_occupied == 2093
    b = read_voxels(data_file("voxels/bulldoser_32.binvox"))
    assert b.occupancy.shape == (32, 32, 32) and b.n_occupied > 0


@pytest.mark.parametrize(
    "content, message",
    [
        (b"", "unknown voxel format"),
        (b"solid cube\n", "unknown voxel format"),
        (b"# vtk DataFile Version 3.0\ntitle\nBINARY\nDATASET POLYDATA\n", "STRUCTURED_POINTS"),
        (b"# vtk DataFile Version 3.0\ntitle\nHEX\n", "ASCII or BINARY"),
        (
            b"# vtk DataFile Version 3.0\ntitle\nBINARY\nDATASET STRUCTURED_POINTS\nDIMENSIONS 2 2\n"
            b"POINT_DATA 4\nSCALARS v unsigned_char\nLOOKUP_TABLE default\n\x01\x01\x01\x01",
            "DIMENSIONS",
        ),
        (
            b"# vtk DataFile Version 3.0\ntitle\nBINARY\nDATASET STRUCTURED_POINTS\nDIMENSIONS 2 2 2\n"
            b"POINT_DATA 8\nSCALARS v unsigned_char\nLOOKUP_TABLE default\n\x01\x01",
            "truncated",
        ),
        (
            b"# vtk DataFile Version 3.0\ntitle\nBINARY\nDATASET STRUCTURED_POINTS\nDIMENSIONS 2 2 2\n"
            b"POINT_DATA 8\nSCALARS v unsigned_char\nLOOKUP_TABLE default\n" + bytes(8),
            "empty",
        ),
        (
            b"# vtk DataFile Version 3.0\ntitle\nBINARY\nDATASET STRUCTURED_POINTS\nDIMENSIONS 2 2 2\n"
            b"POINT_DATA 9\nSCALARS v unsigned_char\nLOOKUP_TABLE default\n" + bytes(9),
            "dimensions give 8",
        ),
        (
            b"# vtk DataFile Version 3.0\ntitle\nASCII\nDATASET STRUCTURED_POINTS\nDIMENSIONS 2 2 2\n"
            b"POINT_DATA 8\nSCALARS v float\nLOOKUP_TABLE default\n1 0 0 1 x 0 0 0\n",
            "non-number",
        ),
        (b"# vtk DataFile Version 3.0\ntitle\nBINARY\nDATASET STRUCTURED_POINTS\nDIMENSIONS 2 2 2\n", "truncated"),
        (b"#binvox 1\ndim 2 2 2\ntranslate 0 0 0\nscale 1\ndata\n\x01\x05", "holds 5 voxels"),
        (b"#binvox 1\ndim 2 2 2\ntranslate 0 0 0\nscale 1\ndata\n\x01", "odd number"),
        (b"#binvox 1\ndim 2 2\nscale 1\ndata\n\x01\x04", "dim"),
        (b"#binvox 1\ndim 2 2 2\n", "no 'data' line"),
        (b"#binvox 1\ndim 2 2 2\ntranslate 0 0 0\nscale 1\ndata\n\x00\x08", "empty"),
        (b"#binvox 1\ndim 2 2 2\ntranslate nan 0 0\nscale 1\ndata\n\x01\x08", "origin must be finite"),
        (b"#binvox 1\ndim 2 2 2\ntranslate 0 0 0\nscale nan\ndata\n\x01\x08", "voxel size must be a finite"),
        (b"#binvox 1\ndim 2 2 2\ntranslate 0 0 0\nscale 0\ndata\n\x01\x08", "voxel size must be a finite"),
    ],
)
def test_bad_voxel_files(tmp_path, content, message):
    p = tmp_path / "bad.vtk"
    p.write_bytes(content)
    with pytest.raises(InputError) as e:
        read_voxels(p)
    assert str(p) in str(e.value)
    assert message in str(e.value)


def test_missing_file(tmp_path):
    with pytest.raises(InputError, match="no such voxel file"):
        read_voxels(tmp_path / "nope.vtk")


def test_grid_is_read_only(tmp_path):
    p = write_vtk(tmp_path / "g.vtk", _grid())
    g = read_vtk(p)
    with pytest.raises(ValueError):
        g.occupancy[0, 0, 0] = False


def test_the_voxel_surface_mesh_is_guarded_before_it_is_made(tmp_path, monkeypatch):
    """A solid 200^3 binvox read in the physical profile: the surface's memory (8 M voxels,
    240,000 exposed faces) is checked before the mesh is made."""
    import cpo
    import cpo.generators.mesh_io as mesh_io

    n = 200**3
    path = tmp_path / "solid.binvox"
    full, rest = divmod(n, 255)
    path.write_bytes(
        b"#binvox 1\ndim 200 200 200\ntranslate 0 0 0\nscale 1\ndata\n" + bytes([1, 255]) * full + bytes([1, rest])
    )
    grid = np.ones((20, 30, 40), bool)
    assert mesh_io.exposed_faces(grid) == 2 * (20 * 30 + 30 * 40 + 20 * 40)

    def never(*_a, **_k):
        raise AssertionError("the surface was made before the memory check")

    monkeypatch.setattr(mesh_io, "voxel_surface_mesh", never)
    monkeypatch.setenv("CPO_INSTANCE_DIR", str(tmp_path / "inst"))
    with pytest.raises(cpo.ResourceError, match=r"surface mesh would need .* 240,000 exposed voxel faces"):
        cpo.instance(voxels=path, profile="physical", length=6.0, max_memory="150M")
