"""Property tests of cpo's readers: whatever a scene description, a benchmark grid, an
instance's meta.json, an OR-Library file or a voxel file holds after a random mutation, it
is read or refused with one of cpo's own errors (InputError, or ResourceError for a size
beyond the memory budget) -- never another exception. 200+ examples per reader."""

import json

import numpy as np
import pytest
from fuzzing import PATHS, SETTINGS, mutate, values
from hypothesis import given, settings
from hypothesis import strategies as st

import cpo
from cpo.core.errors import InputError, ResourceError

CLEAN = (InputError, ResourceError)


def read_or_refused(read, *args, kind):
    """What ``read(*args)`` returns, checked to be a ``kind``; None when it refused with one
    of cpo's clean errors (any other exception fails the test)."""
    try:
        out = read(*args)
    except CLEAN:
        return None
    assert isinstance(out, kind)
    return out


SCENE = {
    "name": "fuzz",
    "mesh": "room.ply",
    "mounts": [
        {"kind": "patch", "sampling": "random", "count": 50, "origin": [0.5, 0.5, 2.9], "u": [15, 0, 0], "v": [0, 9, 0]}
    ],
    "orientations": {"kind": "random", "count": 2, "pitch_range_deg": [10.0, 80.0]},
    "aoi": [{"lo": [0, 0, 0], "hi": [16, 10, 2], "spacing_m": 0.5}],
    "camera": {"hfov_deg": 90.0, "vfov_deg": 60.0, "far_m": 12.0},
    "n_cameras": 5,
    "quality": "at-least:2",
    "seed": 3,
}


def test_the_scene_template_is_valid(tmp_path):
    from cpo.generators.scene_spec import scene_from_dict

    assert scene_from_dict(SCENE, tmp_path).n_cameras == 5


@SETTINGS
@given(path=PATHS, value=values())
def test_scene_descriptions(tmp_path, path, value):
    from cpo.generators.scene_spec import SceneSpec, scene_from_dict

    read_or_refused(scene_from_dict, mutate(SCENE, path, value), tmp_path, kind=SceneSpec)


GRID = {
    "name": "fuzz",
    "instances": ["car-S"],
    "profile": "thesis",
    "methods": ["greedy", "local-search"],
    "seeds": [0, 1],
    "time_limits": [10],
    "n": 5,
    "params": {"local-search": {"max_rounds": 5}},
}


@SETTINGS
@given(path=PATHS, value=values())
def test_benchmark_grids(tmp_path, path, value):
    from cpo.analysis.harness import Grid, load_grid

    f = tmp_path / "g.json"
    f.write_text(json.dumps(mutate(GRID, path, value), allow_nan=True))
    read_or_refused(load_grid, f, kind=Grid)


@pytest.fixture(scope="module")
def dozer_folder(tmp_path_factory):
    from cpo.instances.build import build_instance

    return build_instance("dozer", out_dir=tmp_path_factory.mktemp("inst")).folder


@SETTINGS
@given(path=PATHS, value=values())
def test_instance_metadata(dozer_folder, tmp_path, path, value):
    import shutil

    from cpo.core.instance import Instance, load_instance_folder, write_meta

    folder = tmp_path / "dozer"
    if folder.exists():
        shutil.rmtree(folder)
    shutil.copytree(dozer_folder, folder)
    meta = json.loads((folder / "meta.json").read_text())
    changed = mutate(meta, path, value)
    if isinstance(changed, dict):
        write_meta(folder, changed)  # signed: the mutation reaches the field checks
    else:
        (folder / "meta.json").write_text(json.dumps(changed, allow_nan=True))
    read_or_refused(load_instance_folder, folder, kind=Instance)


ORLIB = "3 4\n1 2 1 3\n2\n1 2\n2\n2 3\n1\n1\n"  # m = 3 rows, n = 4 columns: costs, then per row


def _byte_edits():
    """(position, operation, byte) edits of a file: replace, insert or delete."""
    return st.lists(
        st.tuples(st.integers(0, 10_000), st.sampled_from(["set", "insert", "delete"]), st.integers(0, 255)),
        min_size=1,
        max_size=6,
    )


def _edited(data: bytes, edits) -> bytes:
    b = bytearray(data)
    for pos, op, byte in edits:
        i = pos % (len(b) + 1)
        if op == "insert" or not b:
            b.insert(i, byte)
        elif op == "set":
            b[min(i, len(b) - 1)] = byte
        else:
            del b[min(i, len(b) - 1)]
    return bytes(b)


def test_the_orlib_template_is_valid(tmp_path):
    from cpo.instances.orlib import read_set_cover

    f = tmp_path / "scp.txt"
    f.write_text(ORLIB)
    assert read_set_cover(f, fmt="orlib").n_poses == 4


@SETTINGS
@given(edits=_byte_edits(), digits=st.sampled_from(["", "9" * 12, "-1", "1e9", "nan"]))
def test_orlib_files(tmp_path, edits, digits):
    from cpo.instances.orlib import read_set_cover

    text = ORLIB.replace("3 4", f"3 4{digits}", 1) if digits else ORLIB
    f = tmp_path / "scp.txt"
    f.write_bytes(_edited(text.encode(), edits))
    read_or_refused(lambda f: read_set_cover(f, fmt="orlib"), f, kind=cpo.Instance)


@pytest.fixture(scope="module")
def voxel_files(tmp_path_factory):
    from cpo.generators.voxel_io import read_voxels, write_vtk

    d = tmp_path_factory.mktemp("vox")
    occ = np.zeros((6, 5, 4), bool)
    occ[1:5, 1:4, 1:3] = True
    write_vtk(d / "g.vtk", occ, binary=False)
    write_vtk(d / "b.vtk", occ, binary=True)
    flat = occ.transpose(2, 0, 1).ravel()  # any order: the file only has to be a binvox
    runs, i = [], 0
    while i < len(flat):
        j = i
        while j < len(flat) and flat[j] == flat[i] and j - i < 255:
            j += 1
        runs += [int(flat[i]), j - i]
        i = j
    (d / "m.binvox").write_bytes(b"#binvox 1\ndim 4 6 5\ntranslate 0 0 0\nscale 1\ndata\n" + bytes(runs))
    for name in ("g.vtk", "b.vtk", "m.binvox"):  # the templates read
        assert read_voxels(d / name).occupancy.sum() == occ.sum()
    return {name: (d / name).read_bytes() for name in ("g.vtk", "b.vtk", "m.binvox")}


@SETTINGS
@given(name=st.sampled_from(["g.vtk", "b.vtk", "m.binvox"]), edits=_byte_edits())
def test_voxel_files(voxel_files, tmp_path, name, edits):
    from cpo.generators.voxel_io import VoxelGrid, read_voxels

    f = tmp_path / name
    f.write_bytes(_edited(voxel_files[name], edits))
    read_or_refused(read_voxels, f, kind=VoxelGrid)


@pytest.fixture(scope="module")
def tiny_folder(tmp_path_factory):
    """A saved 20-point, 12-pose instance (6 mounts): every solve of it takes milliseconds."""
    import scipy.sparse as sp

    from cpo.core.instance import save_instance

    a = sp.random(20, 12, density=0.3, random_state=np.random.default_rng(0), format="csc") > 0
    inst = cpo.Instance.from_matrix(a, positions=np.repeat(np.arange(6), 2), name="tiny")
    return save_instance(inst, tmp_path_factory.mktemp("tiny") / "tiny")


NUMBER_TEXT = st.one_of(
    st.sampled_from(["nan", "inf", "-inf", "-1", "0", "1e18", "1e-9", "abc", "", "5", "0.5", "1,2", "1_000", "0x10"]),
    st.text(alphabet="0123456789.-+eE,_ xn", max_size=8),
)


@settings(SETTINGS, max_examples=200)
@given(
    flag=st.sampled_from(["--time-limit", "--gap", "--seed", "--threads", "-p n=", "-o max_rounds=", "-s cov_min="]),
    text=NUMBER_TEXT,
)
def test_command_line_numbers(tiny_folder, tmp_path, capsys, flag, text):
    """Any text given as a number to `cpo solve`: a result or a one-line error (exit 2),
    never a traceback."""
    from cpo.cli import main

    dozer_folder = tiny_folder
    args = [flag, text] if not flag.endswith("=") else [flag.split()[0], flag.split()[-1] + text]
    method = "local-search" if "max_rounds" in flag else "greedy"
    argv = ["solve", str(dozer_folder), "--method", method, "--out", str(tmp_path), "--no-picture", "--no-scene"]
    try:
        code = main([*argv, "--quiet", *args])
    except SystemExit as e:  # argparse's own refusal of a value of the wrong type: usage + one line
        code = e.code
    assert code in (0, 2), (args, code)
    if code == 2:
        err = capsys.readouterr().err.strip().splitlines()
        assert err and "error:" in err[-1] and "Traceback" not in "\n".join(err), err
