"""The thesis-cpo supervoxel clustering and the multiresolution meta-solver under cpo's and the thesis's rules."""

import numpy as np
import pytest

import cpo
from cpo.generators.rules import rule_of
from cpo.generators.supervoxels import fibonacci_sphere, supervoxels


@pytest.fixture(scope="module")
def shell(bulldozer_32):
    pos = bulldozer_32.positions
    xyz = np.stack([pos.column(c).to_numpy() for c in ("x", "y", "z")], axis=1)
    nrm = np.stack([pos.column(c).to_numpy() for c in ("nx", "ny", "nz")], axis=1)
    return xyz, nrm


def test_clustering_invariants(shell):
    pts, nrm = shell
    a = supervoxels(pts, normals=nrm, k=95, variant="thesis-cpo")
    b = supervoxels(pts, normals=nrm, k=95, variant="thesis-cpo")
    assert np.array_equal(a.labels, b.labels)  # deterministic
    assert (a.labels >= 0).all() and len(a.labels) == len(pts)  # every point assigned
    assert np.array_equal(np.bincount(a.labels), a.sizes) and a.sizes.min() >= 1
    mean = len(pts) / 95
    assert 0.4 * mean <= np.median(a.sizes) <= 2.5 * mean  # sizes near N / K
    for k in (0, a.n_clusters // 2, a.n_clusters - 1):
        assert np.allclose(a.centres[k], pts[a.labels == k].mean(axis=0))
        assert np.allclose(a.normals[k], nrm[a.labels == k].mean(axis=0))


def test_clustering_of_an_open3d_point_cloud(shell):
    o3d = pytest.importorskip("open3d")
    pts, nrm = shell
    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts))
    pcd.normals = o3d.utility.Vector3dVector(nrm)
    c = supervoxels(pcd, k=40, variant="thesis-cpo")
    assert np.array_equal(c.labels, supervoxels(pts, normals=nrm, k=40, variant="thesis-cpo").labels)


def test_fibonacci_lattice():
    v = fibonacci_sphere(200)
    assert np.allclose(np.linalg.norm(v, axis=1), 1.0) and abs(v.mean(axis=0)).max() < 0.02


def _recomputed(inst, r) -> float:
    """The weight the Result's cameras see, evaluated afresh from their geometry."""
    return float(inst.weights[rule_of(inst).evaluate(r.cameras).views > 0].sum())


@pytest.mark.parametrize("inner", ["highs", "greedy"])
def test_cpo_rules_give_realizable_cameras(car_m, inner):
    r = cpo.solve(car_m, n=5, method=f"multires:{inner}")
    assert r.verified and len(r.cameras) == 5 and r.extra["realizable"]
    assert all(c.pose_id is not None for c in r.cameras) and len(r.selected) == 5
    assert r.objective == _recomputed(car_m, r) == car_m.coverage(r.selected)
    levels = r.extra["levels"]
    assert levels[0]["level"] == "level-1" and levels[-1]["level"] == "raw"
    assert all(x["candidates"] > 0 for x in levels)
    assert r.objective <= 458  # never above the proven single-resolution optimum of car-M
    assert r.objective >= 454  # 85.50 %, the thesis's GH-MR for car M (85.5)


def test_thesis_rules_reproduce_the_published_mr_on_car_m(car_m):
    r = cpo.solve(car_m, n=5, method="multires:highs@rules=thesis")
    assert r.verified and r.params["rules"] == "thesis" and r.params["K"] == [30] and r.params["m"] == [1.0]
    assert r.params["carry"] is False and r.params["gap"] == 0.06
    assert r.objective == 454  # 85.50 %: the published GH-MR 85.5 (LP-MR 86.6)


def test_thesis_rule_cluster_centre_cameras_carry_their_geometry():
    """On bus-M the thesis's rules win on a cluster level: the cameras are no poses of the
    instance, their un-normalized view widens the pyramid, and the Result's coverage is what
    that geometry sees under the instance's rule."""
    inst = cpo.instance("bus-M", profile="thesis")
    r = cpo.solve(inst, n=5, method="multires:greedy@rules=thesis")
    assert r.extra["best_level"] == "level-1" and not r.extra["realizable"]
    centres = [c for c in r.cameras if c.pose_id is None]
    assert centres and all("cluster centre" in c.source for c in centres)
    assert any(abs(c.fov_scale - 1.0) > 1e-3 for c in centres)
    assert r.verified and r.objective == _recomputed(inst, r)
    back = cpo.Result.from_dict(r.to_dict())
    assert _recomputed(inst, back) == r.objective and back.cameras == r.cameras


def test_multires_on_bulldozer_32(bulldozer_32):
    from cpo.solvers.multires import MultiresOptions

    opts = MultiresOptions().resolved(bulldozer_32)  # the default sweep around the thesis's K = 95
    assert sorted(opts.k) == [57, 76, 95, 114, 133] and set(opts.m) == {1.0, 2.0}
    r = cpo.solve(bulldozer_32, n=5, method="multires:highs", k=(95,))  # the sweep's best K (all ten: 42 s)
    assert r.verified and r.extra["realizable"] and r.objective <= 314  # the SR optimum
    assert r.coverage_pct >= 92.2  # Pub2 Table 3 LP-MR, 32^3 bulldozer
    assert [s["K"] for s in r.extra["sweep"]] == [95, 95] and {s["m"] for s in r.extra["sweep"]} == {1.0, 2.0}
