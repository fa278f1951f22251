"""Heuristics: the thesis's greedy on hand-made cases, bounds, determinism, RWLS."""

import numpy as np
import pytest
from toys import tiny

import cpo
from cpo.core.instance import Instance
from cpo.solvers.bounds import greedy_certificate
from cpo.solvers.greedy import greedy_thesis
from cpo.solvers.registry import methods

HEURISTICS = [m.name for m in methods("heuristic")]


def test_greedy_takes_the_first_maximum_and_removes_one_pose():
    # p0 and p1 tie on {0, 1}; p2 sees {1, 2}; p3 sees {3}
    inst = tiny([[0, 1], [0, 1], [1, 2], [3]], 4, positions=[0, 0, 1, 2])
    assert greedy_thesis(inst.visibility, inst.weights, 1) == [0]  # the tie goes to the lowest pose id
    assert greedy_thesis(inst.visibility, inst.weights, 3) == [0, 2, 3]
    # a gain of zero still picks (the first) pose: p1 stays eligible after p0
    assert greedy_thesis(inst.visibility, inst.weights, 4) == [0, 2, 3, 1]
    # the one-camera-per-position variant removes p1 with p0 (same position)
    assert greedy_thesis(inst.visibility, inst.weights, 4, inst.position_of_pose) == [0, 2, 3]


@pytest.mark.thesis_data
@pytest.mark.parametrize(
    "name, expected", [("bulldozer-32", 301), ("jcb-32", 300), ("mining-truck-32", 345), ("tractor-scraper-32", 266)]
)
def test_thesis_greedy_reproduces_pub2(name, expected):
    """Pub2 Table 3 GH-SR at 32: 301/334 = 90.1 %, 300/330 = 90.9 %, 345/405 = 85.2 % (the
    spec's 266/294 for the scraper)."""
    r = cpo.solve(name, n=5, method="greedy")
    assert r.objective == expected and r.verified
    assert r.params["one_per_position"] is False  # the thesis's greedy keeps no position rule


def test_simulated_greedy_reproduces_pub2_table1():
    """Pub2 Table 1 GH-SR: 268 / 454 / 1390 at S / M / L for every shape."""
    for size, expected in (("S", 268), ("M", 454), ("L", 1390)):
        for shape in ("car", "bus"):
            inst = cpo.instance(f"{shape}-{size}", profile="thesis")
            assert cpo.solve(inst, n=5, method="greedy").objective == expected


@pytest.mark.parametrize("seed", range(8))
def test_greedy_certificate_bounds_the_optimum(seed):
    rng = np.random.default_rng(seed)
    A = rng.random((30, 25)) < 0.18
    inst = Instance.from_matrix(A, weights=rng.integers(1, 4, size=30).astype(float))
    for n in (2, 3, 4):
        opt = cpo.solve(inst, cpo.MaxCoverage(n=n, one_per_position=False)).objective
        g = inst.coverage(greedy_thesis(inst.visibility, inst.weights, n))
        assert g <= opt + 1e-9 <= greedy_certificate(inst, n) + 1e-9
        assert g >= (1 - (1 - 1 / n) ** n) * opt - 1e-9


@pytest.mark.parametrize("method", HEURISTICS)
def test_every_heuristic_is_verified_bounded_and_deterministic(car_m, method):
    kw = {"iterations": 50} if method == "lh-rpso" else {}
    a = cpo.solve(car_m, n=5, method=method, seed=3, **kw)
    b = cpo.solve(car_m, n=5, method=method, seed=3, **kw)
    assert a.verified, a.verification
    assert len(a.selected) == 5 and a.selected == b.selected and a.objective == b.objective
    assert a.bound >= 458 and a.objective <= 458  # 458 is the proven optimum of car-M
    assert a.gap == pytest.approx((a.bound - a.objective) / a.objective)


def test_rwls_set_cover_on_orlib(orlib):
    from cpo.instances.orlib import read_set_cover
    from cpo.solvers.rwls_set_cover import rwls_set_cover

    inst = read_set_cover(orlib("scp41.txt"), unicost=True)
    cols, st = rwls_set_cover(inst.visibility, seed=0, target=38)
    A = inst.visibility.tocsc()
    assert (np.asarray(A[:, cols].sum(axis=1)).ravel() > 0).all()
    assert len(cols) == st["size"] <= 39 and st["greedy_size"] >= st["size"]
    again, _ = rwls_set_cover(inst.visibility, seed=0, max_steps=500)
    again2, _ = rwls_set_cover(inst.visibility, seed=0, max_steps=500)
    assert again == again2
    r = cpo.solve(inst, cpo.SetCover(one_per_position=False), "rwls", target=38)
    assert r.verified and r.objective <= 39 and r.bound == 33  # the LP bound, rounded up


def test_local_search_and_ils_improve_on_greedy(bulldozer_32):
    g = cpo.solve(bulldozer_32, n=5, method="greedy-lazy").objective
    ls = cpo.solve(bulldozer_32, n=5, method="local-search").objective
    assert ls >= g and ls == 314  # the proven optimum (HiGHS)


def test_local_search_keeps_fixed_cameras(car_m):
    fixed = (0,)
    r = cpo.solve(car_m, n=5, method="local-search", fixed=fixed)
    assert r.verified and 0 in r.selected


def test_a_part_of_an_instance_never_lends_its_bound_to_the_whole(car_m):
    """Bounds are cached per built instance; a restricted part of it (a multiresolution
    level) has a smaller optimum, so its bound must not be taken for the whole instance's."""
    part, _ = car_m.restrict(range(40))
    small = cpo.solve(part, n=5, method="greedy")
    assert small.bound < 458
    whole = cpo.solve(car_m, n=5, method="greedy")
    assert whole.bound >= 458 and whole.status != "optimal"
