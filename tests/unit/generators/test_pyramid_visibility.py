"""The compiled, tree-pruned visibility step against the plain reference, and hand-checkable
pyramids."""

import numpy as np
import pytest
from reference import reference_visibility

from cpo.generators.bvh import build_tree, count_inside, list_inside
from cpo.generators.frustum import inside_mask, pyramid_planes
from cpo.generators.orientations import ThesisCross
from cpo.generators.pyramid_visibility import pyramid_visibility
from cpo.generators.thesis import PyramidModel, build_pyramid_instance, thesis_model


def _same(a, b):
    assert np.array_equal(a.candidates, b.candidates)
    assert a.matrix.shape == b.matrix.shape
    assert (a.matrix != b.matrix).nnz == 0
    assert a.n_candidates == b.n_candidates
    assert a.rejected_self + a.rejected_coverage == b.rejected_self + b.rejected_coverage


@pytest.mark.parametrize("stem", ["bulldoser_32", "JCP_32", "Mining_Truck_32", "Scraper_32"])
def test_identical_to_reference_on_thesis_grids(thesis_grid, stem):
    model, _ = thesis_model(thesis_grid(stem))
    # the plain reference takes 24 s on all 6,698 positions of the mining truck: the first 2,500
    # (every position of the bulldozer and the scraper; the whole grid's counts are tested elsewhere)
    args = (min(model.n_positions, 2500), model.planes_for, model.occluders, model.points)
    kw = {"self_limit": model.self_limit, "cov_min": model.cov_min, "tol": model.tol}
    fast = pyramid_visibility(*args, **kw)
    ref = reference_visibility(*args, **kw)
    _same(fast, ref)
    assert len(fast.candidates) > 1000


def test_identical_on_lattice_points_exactly_on_planes():
    """Axis-aligned pyramids with integer geometry put many lattice points exactly on planes."""
    rng = np.random.default_rng(3)
    g = np.mgrid[0:21, 0:9, 0:21].reshape(3, -1).T.astype(float)  # lattice
    positions = np.array([[10.0, 4.0, 0.0], [0.0, 4.0, 10.0], [10.0, 4.0, 20.0], [20.0, 4.0, 10.0], [10, 0, 10]])
    normals = np.array([[0, 0, 1.0], [1.0, 0, 0], [0, 0, -1.0], [-1.0, 0, 0], [0.5, 0.5, 0]])
    occluders = g[rng.random(len(g)) < 0.002]
    model_args = dict(positions=positions, normals=normals, occluders=occluders, points=g, frustum=(12.0, 8.0, 4.0))
    for tol in (1e-6, -1e-6):
        for step in (45.0, 90.0):
            m = PyramidModel(orientations=ThesisCross(step, 2), self_limit=2, cov_min=0, tol=tol, **model_args)
            args = (m.n_positions, m.planes_for, m.occluders, m.points)
            kw = {"self_limit": m.self_limit, "cov_min": m.cov_min, "tol": m.tol}
            _same(pyramid_visibility(*args, **kw), reference_visibility(*args, **kw))


def test_pyramid_sees_known_points():
    """Apex at the origin looking along +z, far plane at z = 10, half sizes 5 (x) and 2 (y)."""
    planes = pyramid_planes(np.zeros((1, 3)), np.array([[0.0, 0.0, 1.0]]), 10.0, 5.0, 2.0)
    q = np.array(
        [
            [0, 0, 5],  # on the axis
            [0, 0, 10],  # on the far plane (inclusive)
            [0, 0, 10.5],  # beyond the far plane
            [5, 2, 10],  # far corner
            [2.5, 1, 5],  # on two side planes
            [2.6, 0, 5],  # just outside a side plane
            [0, 1.01, 5],  # just outside the top/bottom
            [0, 0, -1],  # behind the camera
            [0, 0, 0],  # the apex
        ],
        float,
    )
    m = inside_mask(planes, q)[0]
    assert m.tolist() == [True, True, False, True, True, False, False, False, True]
    strict = inside_mask(planes, q, tol=-1e-6)[0]
    assert strict.tolist() == [True, False, False, False, False, False, False, False, False]


def test_degenerate_frame_accepts_everything():
    """d = 0 or d parallel to world up: the original's zero planes accept every point."""
    q = np.random.default_rng(0).normal(size=(50, 3)) * 10
    planes = pyramid_planes(np.zeros((1, 3)), np.zeros((1, 3)), 10, 5, 5)
    assert inside_mask(planes, q).all()
    up = pyramid_planes(np.zeros((1, 3)), np.array([[0.0, 0.9, 0.0]]), 10, 5, 5)
    assert (inside_mask(up, q)[0] == (q[:, 1] <= 9.0 + 1e-6)).all()


def test_point_behind_an_occluder_rejects_the_pose():
    """cov_self: a vehicle voxel inside the pyramid rejects the pose (no ray casting)."""
    positions = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    normals = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, -1.0]])
    occluders = np.array([[0.0, 0.0, 3.0]])  # in front of the first camera only
    points = np.array([[0.0, 0.0, 8.0], [0.0, 0.0, -8.0]])
    m = PyramidModel(positions, normals, ThesisCross(5.0, 0), occluders, points, (10.0, 5.0, 5.0), 0, 1, 1e-6)
    vis, _cols = build_pyramid_instance(m)
    assert vis.candidates.tolist() == [1]
    assert vis.matrix.toarray().tolist() == [[False], [True]]
    m1 = PyramidModel(positions, normals, ThesisCross(5.0, 0), occluders, points, (10.0, 5.0, 5.0), 1, 1, 1e-6)
    assert build_pyramid_instance(m1)[0].candidates.tolist() == [0, 1]  # one voxel allowed


def test_tree_queries_match_brute_force():
    rng = np.random.default_rng(1)
    pts = np.round(rng.uniform(-20, 20, size=(3000, 3)))
    tree = build_tree(pts, leaf_size=4)
    assert sorted(tree.ids.tolist()) == list(range(len(pts)))
    p = rng.uniform(-5, 5, size=(40, 3))
    d = rng.normal(size=(40, 3))
    planes = pyramid_planes(p, d, 15.0, 9.0, 6.0)
    brute = inside_mask(planes, pts)
    out = np.empty(len(pts), np.int64)
    for i in range(len(planes)):
        n = list_inside(planes[i], *tree.arrays, 1e-6, out)
        assert sorted(out[:n].tolist()) == np.nonzero(brute[i])[0].tolist()
        assert count_inside(planes[i], *tree.arrays, 1e-6, 1 << 40) == brute[i].sum()
        c = count_inside(planes[i], *tree.arrays, 1e-6, 3)
        assert c == brute[i].sum() or c > 3


def test_occlusion_never_adds_coverage_and_wider_fov_never_loses():
    rng = np.random.default_rng(5)
    positions = rng.uniform(-3, 3, size=(30, 3))
    normals = rng.normal(size=(30, 3))
    points = rng.uniform(-30, 30, size=(400, 3))
    occ = rng.uniform(-10, 10, size=(200, 3))
    base = dict(
        positions=positions, normals=normals, orientations=ThesisCross(30.0, 2), points=points, cov_min=0, tol=1e-6
    )
    free = build_pyramid_instance(PyramidModel(occluders=occ, frustum=(20, 10, 8), self_limit=10**6, **base))[0]
    blocked = build_pyramid_instance(PyramidModel(occluders=occ, frustum=(20, 10, 8), self_limit=0, **base))[0]
    assert set(blocked.candidates) <= set(free.candidates)
    wide = build_pyramid_instance(PyramidModel(occluders=occ, frustum=(20, 14, 11), self_limit=10**6, **base))[0]
    assert np.array_equal(wide.candidates, free.candidates)
    narrow_cov = free.matrix.toarray()
    wide_cov = wide.matrix.toarray()
    assert (wide_cov | ~narrow_cov).all()  # every point seen by the narrow view is seen by the wide one
    assert wide_cov.sum() > narrow_cov.sum()


def test_pose_order_is_k_major_and_stable(thesis_grid):
    model, _ = thesis_model(thesis_grid("Scraper_32"))
    vis, cols = build_pyramid_instance(model)
    ids = vis.candidates
    assert np.all(np.diff(ids) > 0)
    assert np.array_equal(cols["orientation"], ids // model.n_positions)
    again, _ = build_pyramid_instance(model)
    assert np.array_equal(again.candidates, ids)
    assert (again.matrix != vis.matrix).nnz == 0
    # the recorded view vectors are those the pyramids were built from
    planes, pids = model.planes_for(0, model.n_positions)
    rebuilt = pyramid_planes(cols["pos"], cols["view"], *model.frustum)
    sel = np.searchsorted(pids, ids) if np.all(np.diff(pids) > 0) else None
    order = np.argsort(pids)
    idx = order[np.searchsorted(pids[order], ids)]
    assert np.allclose(rebuilt, planes[idx])
    assert sel is None or sel.shape == ids.shape
