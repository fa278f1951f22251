"""Instance files: parquet round trip, immutability, atomic writes, the cache."""

import json

import numpy as np
import pyarrow.parquet as pq
import pytest

from cpo.core.errors import InputError
from cpo.core.instance import load_instance_folder, save_instance
from cpo.instances.build import build_instance


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    out = tmp_path_factory.mktemp("inst")
    return build_instance("car-S", profile="thesis", out_dir=out)


def test_files_and_meta(small):
    folder = small.folder
    for f in ("poses.parquet", "points.parquet", "visibility.parquet", "positions.parquet", "meta.json"):
        assert (folder / f).is_file()
    meta = json.loads((folder / "meta.json").read_text())
    for k in ("n_positions", "n_candidate_poses", "n_poses", "n_points", "nnz"):
        assert isinstance(meta["counts"][k], int)
    assert meta["profile"] == "thesis" and meta["name"] == "car-S-thesis"
    assert meta["params"]["cov_min"] == 45 and "numpy" in meta["versions"]
    assert "visibility" in meta["timings_s"] and meta["cache_key"]
    poses = pq.read_table(folder / "poses.parquet")
    for col in ("pose_id", "position_id", "x", "y", "z", "dx", "dy", "dz", "ux", "uy", "uz", "orientation"):
        assert col in poses.column_names
    vis = pq.read_table(folder / "visibility.parquet")
    assert vis.column_names == ["point_id", "pose_id"] and vis.num_rows == meta["counts"]["nnz"]


def test_round_trip(small, tmp_path):
    a = small.instance
    b = load_instance_folder(small.folder)
    assert a.n_poses == b.n_poses and a.n_points == b.n_points
    assert (a.visibility != b.visibility).nnz == 0
    assert a.poses.equals(b.poses) and a.points.equals(b.points)
    save_instance(b, tmp_path / "copy")
    c = load_instance_folder(tmp_path / "copy")
    assert (c.visibility != a.visibility).nnz == 0 and c.meta["counts"] == b.meta["counts"]


def test_immutable(small):
    inst = small.instance
    with pytest.raises(ValueError):
        inst.visibility.data[0] = False
    with pytest.raises(ValueError):
        inst.weights[0] = 5
    with pytest.raises(TypeError):
        inst.meta["name"] = "x"
    with pytest.raises(AttributeError):
        inst.poses = None
    assert inst.coverage([0, 1]) == float(np.asarray(inst.visibility[:, [0, 1]].sum(axis=1)).ravel().astype(bool).sum())


def test_cache_hit_and_regeneration(tmp_path):
    r1 = build_instance("car-S", profile="thesis", out_dir=tmp_path)
    r2 = build_instance("car-S", profile="thesis", out_dir=tmp_path)
    assert not r1.cache_hit and r2.cache_hit
    assert r2.instance.meta["cache_key"] == r1.instance.meta["cache_key"]
    r3 = build_instance("car-S", profile="thesis", out_dir=tmp_path, overrides={"cov_min": 60})
    assert not r3.cache_hit and r3.instance.meta["params"]["cov_min"] == 60
    assert r3.instance.n_poses < r1.instance.n_poses
    # other parameters never overwrite the default build: a folder per parameter digest
    assert r3.folder.name == f"car-S-thesis-{r3.instance.meta['cache_key'][:10]}" and r3.folder != r1.folder
    assert load_instance_folder(r1.folder).meta["cache_key"] == r1.instance.meta["cache_key"]
    r4 = build_instance("car-S", profile="thesis", out_dir=tmp_path, overrides={"cov_min": 60})
    assert r4.cache_hit and r4.folder == r3.folder
    again = build_instance("car-S", profile="thesis", out_dir=tmp_path, overrides={"cov_min": 60}, force=True)
    assert again.cache_hit is False
    leftovers = [p.name for p in tmp_path.iterdir() if p.name.startswith(".")]
    assert leftovers == [".locks"]


def test_a_named_folder_is_not_overwritten_by_other_parameters(tmp_path):
    import cpo

    build_instance("car-S", profile="thesis", out_dir=tmp_path, instance_name="mine")
    with pytest.raises(cpo.InputError, match=r"other parameters.*--force"):
        build_instance("car-S", profile="thesis", out_dir=tmp_path, instance_name="mine", overrides={"cov_min": 60})
    r = build_instance(
        "car-S", profile="thesis", out_dir=tmp_path, instance_name="mine", overrides={"cov_min": 60}, force=True
    )
    assert r.instance.meta["params"]["cov_min"] == 60


def test_a_failed_build_leaves_nothing(tmp_path, monkeypatch):
    import cpo
    import cpo.core.instance as inst_mod

    good = build_instance("car-S", profile="thesis", out_dir=tmp_path)
    before = sorted(p.name for p in good.folder.iterdir())

    def boom(*a, **k):
        raise OSError("disk full")

    monkeypatch.setattr(inst_mod.pq, "write_table", boom)
    with pytest.raises(cpo.InputError, match="disk full"):
        build_instance("car-S", profile="thesis", out_dir=tmp_path, force=True)  # replacing the same folder
    assert sorted(p.name for p in good.folder.iterdir()) == before
    assert load_instance_folder(good.folder).meta["params"]["cov_min"] == 45  # the old instance is intact
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == [".locks"]


def test_incomplete_folder_is_refused(small, tmp_path):
    import shutil

    broken = tmp_path / "broken"
    shutil.copytree(small.folder, broken)
    (broken / "visibility.parquet").unlink()
    with pytest.raises(InputError, match=r"missing visibility\.parquet"):
        load_instance_folder(broken)
    (broken / "meta.json").write_text("{not json")
    with pytest.raises(InputError, match="not a valid instance metadata"):
        load_instance_folder(broken)


def test_unknown_names_and_parameters(tmp_path):
    with pytest.raises(InputError, match="unknown instance"):
        build_instance("bulldozer-999", out_dir=tmp_path)
    with pytest.raises(InputError, match="unknown parameter"):
        build_instance("car-S", profile="thesis", out_dir=tmp_path, overrides={"fov": 3})
    with pytest.raises(InputError, match="profile"):
        build_instance("car-S", profile="fancy", out_dir=tmp_path)
    with pytest.raises(InputError):
        build_instance("car-S", out_dir=tmp_path, overrides={"camera.hfov_deg": -5})
    assert list(tmp_path.iterdir()) == []


def test_written_files_have_the_usual_modes(small, tmp_path):
    """Atomic writes go through private temporary files; what they publish is not private."""
    import os
    import stat

    from cpo.core.atomic import _UMASK, atomic_write_text

    f = atomic_write_text(tmp_path / "x.json", "{}")
    assert stat.S_IMODE(os.stat(f).st_mode) == 0o666 & ~_UMASK
    assert stat.S_IMODE(os.stat(small.folder).st_mode) == 0o777 & ~_UMASK
    assert stat.S_IMODE(os.stat(small.folder / "meta.json").st_mode) == 0o666 & ~_UMASK


def test_the_visibility_loads_the_same_in_any_row_order(tmp_path):
    import scipy.sparse as sp

    from cpo.core.instance import Instance, write_meta

    rng = np.random.default_rng(0)
    A = sp.csc_matrix(rng.random((50, 30)) < 0.2)
    save_instance(Instance.from_matrix(A), tmp_path / "m")
    fast = load_instance_folder(tmp_path / "m").visibility  # pose-major, as written
    t = pq.read_table(tmp_path / "m" / "visibility.parquet")
    pq.write_table(t.take(rng.permutation(t.num_rows)), tmp_path / "m" / "visibility.parquet")
    with pytest.raises(InputError, match="differs from what meta"):  # not the file save_instance wrote
        load_instance_folder(tmp_path / "m")
    meta = json.loads((tmp_path / "m" / "meta.json").read_text())
    del meta["files"]  # a folder written by other means, without the data files' checksums
    write_meta(tmp_path / "m", meta)
    shuffled = load_instance_folder(tmp_path / "m").visibility  # through COO
    for v in (fast, shuffled):
        assert v.shape == A.shape and (v != A).nnz == 0 and v.has_canonical_format
