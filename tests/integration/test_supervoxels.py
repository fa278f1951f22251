"""Pub3's supervoxel method (cpo.supervoxels) on coloured point clouds: boundaries of
coloured boxes recovered, the re-seeding rule, the labelled RGB-D scans, VCCS from PCL,
and the `cpo supervoxels` command."""

import itertools

import numpy as np
import pytest

import cpo
from cpo.analysis.supervoxel_baselines import vccs
from cpo.analysis.supervoxel_metrics import metrics_2d
from cpo.core.errors import InputError
from cpo.generators import rgbd_scans
from cpo.generators.supervoxels import fibonacci_spiral, supervoxels


def _boxes_scan(size=(200, 150)):
    """Three coloured boxes on a floor in front of a wall, seen from 3 m."""
    from cpo.generators.scenes import box

    parts = [
        box((-3, -1, -0.1), (3, 5, 0.0)),  # floor
        box((-3, 5, 0.0), (3, 5.1, 3.0)),  # wall
        box((-1.4, 1.5, 0.0), (-0.6, 2.3, 0.8)),
        box((-0.3, 2.0, 0.0), (0.5, 2.6, 1.2)),
        box((0.8, 1.2, 0.0), (1.6, 2.0, 0.5)),
    ]
    palette = np.array([[150, 150, 150], [200, 190, 170], [200, 40, 40], [40, 160, 60], [50, 70, 200]], float)
    return rgbd_scans.render(parts, (0.0, -1.0, 1.6), (0.0, 3.0, 0.4), size=size, seed=3, palette=palette)


def test_pub3_recovers_the_boundaries_of_coloured_boxes():
    scan = _boxes_scan()
    xyz, col, lab, _ = scan.cloud()
    assert len(np.unique(lab)) == 5
    sv = cpo.supervoxels(xyz, col, k=60, seed=0)
    m = metrics_2d(scan.labels, scan.image(sv.labels), scan.valid)
    assert m["ue"] < 0.03 and m["recall"] > 0.9, m  # measured: UE 0.0192, recall 0.989 (27,111 points, 57 sv)
    assert 30 <= sv.n_clusters <= 90 and sv.n_outliers < 0.05 * len(xyz)
    again = cpo.supervoxels(xyz, col, k=60, seed=0)
    assert np.array_equal(sv.labels, again.labels)  # deterministic with a seed
    # without colour the boxes' edges still show in the normals
    plain = cpo.supervoxels(xyz, None, k=60, seed=0)
    assert metrics_2d(scan.labels, scan.image(plain.labels), scan.valid)["ue"] < 0.04  # measured 0.0265


def test_the_reseeding_rule_on_a_dense_and_a_sparse_region():
    rng = np.random.default_rng(1)
    dense = np.c_[rng.random((10_000, 2)), np.zeros(10_000)]  # 1 m2 at 10,000 points
    sparse = np.c_[2.0 + 20.0 * rng.random((2_000, 2)), np.zeros(2_000)]  # 400 m2 at 2,000 points
    pts = np.concatenate([dense, sparse])
    normals = np.tile([0.0, 0.0, 1.0], (len(pts), 1))
    sv = supervoxels(pts, None, normals, k=100, radius=0.1)
    c_size = len(pts) // 100
    assert sv.c_size == c_size
    h = sv.history
    assert h[0]["removed"] > 0  # centres seeded among the sparse points hold fewer than 0.1 c_size
    for prev, cur in itertools.pairwise(h):
        assert 1 <= prev["added"] <= prev["outliers"] // c_size  # N_ol // c_size new seeds (at most)
        assert (prev["outliers"] - cur["outliers"]) / prev["outliers"] >= 0.1 or cur is h[-1]
    last = h[-1]
    fell = len(h) > 1 and (h[-2]["outliers"] - last["outliers"]) / h[-2]["outliers"]
    stopped = last["added"] == 0 and (len(h) == 1 or fell < 0.1 or last["outliers"] < c_size)
    assert stopped or sv.iterations == 20
    assert sv.sizes.min() >= 0.1 * c_size  # no kept supervoxel below the threshold
    out = sv.labels < 0
    assert out[10_000:].mean() > 0.9 and out[:10_000].mean() < out[10_000:].mean()  # sparse points stay unassigned
    assert len(h) >= 2  # at least one round of re-seeding ran


def test_fibonacci_spiral_is_the_papers():
    v = fibonacci_spiral(201)
    assert v.shape == (201, 3) and np.allclose(np.linalg.norm(v, axis=1), 1.0)
    assert abs(v.mean(axis=0)).max() < 0.02  # nearly uniform
    assert v[100] @ [0, 0, 1] == pytest.approx(0.0, abs=1e-12)  # d = 0: on the equator
    with pytest.raises(InputError, match="odd"):
        fibonacci_spiral(200)


def test_bad_input_is_refused():
    with pytest.raises(InputError, match="variant"):
        supervoxels(np.zeros((10, 3)), variant="vccs")
    with pytest.raises(InputError, match="finite"):
        supervoxels(np.full((10, 3), np.nan))
    with pytest.raises(InputError, match=r"0\.\.255"):
        supervoxels(np.random.default_rng(0).random((50, 3)), np.full((50, 3), 300.0), np.ones((50, 3)))
    with pytest.raises(InputError, match=">= 1"):
        supervoxels(np.zeros((10, 3)), k=0)


def test_scans_are_labelled_organized_and_reproducible(tmp_path):
    a = rgbd_scans.scan_set(3, seed=5, size=(160, 120), scene_names=("room", "garage-dozer"))
    b = rgbd_scans.scan_set(3, seed=5, size=(160, 120), scene_names=("room", "garage-dozer"))
    for x, y in zip(a, b, strict=True):
        assert np.array_equal(x.depth, y.depth) and np.array_equal(x.color, y.color)
        assert x.valid.mean() >= 0.6 and len(np.unique(x.labels[x.valid])) >= 4
        assert ((x.labels >= 0) == x.valid).all()
        xyz = x.cloud()[0]
        assert len(xyz) == x.valid.sum() and (xyz[:, 2] >= 0.3).all()
        assert (xyz[:, 2] <= 8.6).all()  # 0.4-8 m plus the noise (sigma 0.11 m at 8 m)
        assert np.array_equal(x.image(np.arange(len(xyz)))[x.valid], np.arange(len(xyz)))
    back = rgbd_scans.read_scan(rgbd_scans.write_scan(a[0], tmp_path))
    assert np.array_equal(back.labels, a[0].labels) and back.intrinsics == a[0].intrinsics


def test_a_users_labelled_rgbd_in_png(tmp_path):
    from PIL import Image

    s = _boxes_scan((80, 60))
    Image.fromarray(np.rint(s.depth * 1000).astype(np.uint16)).save(tmp_path / "d.png")
    Image.fromarray(s.color).save(tmp_path / "c.png")
    Image.fromarray(np.maximum(s.labels, 0).astype(np.uint16)).save(tmp_path / "l.png")
    u = rgbd_scans.read_rgbd(tmp_path / "d.png", tmp_path / "c.png", tmp_path / "l.png", s.intrinsics)
    assert u.shape == (60, 80) and (u.valid == (np.rint(s.depth * 1000) > 0)).all()
    assert np.array_equal(u.labels[u.valid], s.labels[u.valid]) and np.abs(u.depth - s.depth).max() < 6e-4
    with pytest.raises(InputError, match="differ in size"):
        Image.fromarray(np.zeros((5, 5), np.uint16)).save(tmp_path / "small.png")
        rgbd_scans.read_rgbd(tmp_path / "small.png", tmp_path / "c.png", tmp_path / "l.png", s.intrinsics)


def test_vccs_from_pcl_on_the_boxes(vccs_program):
    scan = _boxes_scan()
    xyz, col, _, _ = scan.cloud()
    run = vccs(xyz, col, 0.3)
    assert run.labels.shape == (len(xyz),) and 10 <= run.n_clusters <= 400
    assert run.seconds > 0 and (run.labels >= -1).all()
    m = metrics_2d(scan.labels, scan.image(run.labels), scan.valid)
    assert m["recall"] > 0.6, m  # measured: 96 supervoxels, recall 0.897, UE 0.108
    with pytest.raises(InputError, match="resolutions"):
        vccs(xyz, col, 0.0)


def test_the_supervoxels_command(tmp_path, capsys):
    import open3d as o3d

    from cpo.cli import main

    scan = _boxes_scan()
    xyz, col, _, _ = scan.cloud()
    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(xyz))
    pcd.colors = o3d.utility.Vector3dVector(col / 255.0)
    src = tmp_path / "boxes.ply"
    o3d.io.write_point_cloud(str(src), pcd)
    assert main(["supervoxels", str(src), "--k", "50", "--out", str(tmp_path / "l.npy")]) == 0
    text = capsys.readouterr().out
    assert "colour, normals estimated" in text and "points/s" in text
    labels = np.load(tmp_path / "l.npy")
    assert np.array_equal(labels, cpo.supervoxels(src, k=50).labels)
    assert main(["supervoxels", str(src), "--resolution", "0.25"]) == 0
    ply = o3d.io.read_point_cloud(str(tmp_path / "boxes-supervoxels.ply"))
    assert len(ply.points) == len(xyz) and ply.has_colors()
    assert main(["supervoxels", str(tmp_path / "missing.ply")]) != 0
    assert "no such file" in capsys.readouterr().err
