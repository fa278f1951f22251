"""A minimum distance between cameras (``min_distance_m``): a model constraint kept by every
exact method (both modelling paths) and by the heuristics that keep the mount rules; every
other method refuses it; settle checks it."""

import itertools

import numpy as np
import pytest

import cpo
from cpo.core.errors import InputError
from cpo.models.spacing import near_positions, spacing_rows, too_close
from cpo.solvers import registry

D = 1.5


@pytest.fixture(scope="module")
def car():
    return cpo.instance("car-S")


@pytest.fixture(scope="module")
def small(car):
    """car-S with a third of its mounts and half of its points (for the slower backends)."""
    return car.cut(np.arange(0, car.positions.num_rows, 3), np.arange(0, car.n_points, 2))


def _closest(r) -> float:
    pts = np.array([c.position for c in r.cameras])
    return min(np.linalg.norm(a - b) for a, b in itertools.combinations(pts, 2))


def test_the_rule_binds_on_these_instances(car, small):
    for inst in (car, small):  # without the rule two cameras sit closer: the tests below can fail
        assert _closest(cpo.solve(inst, cpo.MaxCoverage(n=5), "highs")) < D


@pytest.mark.parametrize(
    "method, path",
    [("highs", "matrix"), ("highs", "pyomo"), ("scip", "matrix"), ("scip", "pyomo"), ("cbc", "matrix")]
    + [("cvxpy-highs", "matrix")]
    + [(m, None) for m in ("greedy-lazy", "greedy-position", "local-search", "ils", "annealing")],
)
def test_every_method_that_keeps_it_keeps_it(car, small, method, path):
    opts = {"path": path} if path else {}
    inst = small if method in ("scip", "cbc", "cvxpy-highs") else car
    r = cpo.solve(inst, cpo.MaxCoverage(n=5, min_distance_m=D), method, time_limit=120, **opts)
    assert r.verified, r.verification
    assert _closest(r) >= D - 1e-9 and len(r.cameras) == 5


def test_the_exact_optimum_with_the_rule_is_below_the_free_one_and_proved(car):
    free = cpo.solve(car, cpo.MaxCoverage(n=5), "highs")
    spaced = cpo.solve(car, cpo.MaxCoverage(n=5, min_distance_m=D), "highs")
    assert spaced.status == "optimal" and spaced.objective <= free.objective
    assert spaced.params["min_distance_m"] == D
    k = cpo.solve(car, cpo.KCoverage(n=4, view_values=(1, 1.5), min_distance_m=D), "highs")
    assert k.verified and _closest(k) >= D


def test_methods_that_do_not_keep_it_refuse(car):
    keep = {m.name for m in registry.methods() if m.keeps_distance}
    assert {"highs", "scip", "cbc", "greedy-lazy", "local-search", "ils", "annealing"} <= keep
    for name in ("greedy", "metropolis", "lh-rpso", "multires"):
        with pytest.raises(InputError, match="does not keep a minimum distance"):
            cpo.solve(car, cpo.MaxCoverage(n=5, min_distance_m=D), name)
    with pytest.raises(InputError, match="one camera per mount"):
        cpo.MaxCoverage(n=5, min_distance_m=D, one_per_position=False)
    with pytest.raises(InputError, match="min_distance_m must be"):
        cpo.SetCover(min_distance_m=-1.0)


def test_settle_refuses_cameras_too_close(car):
    free = cpo.solve(car, cpo.MaxCoverage(n=5), "highs")
    from cpo.solvers.settle import settle

    r = settle(
        car,
        cpo.MaxCoverage(n=5, min_distance_m=D),
        method="given",
        cameras=free.cameras,
        status="feasible",
        started=0.0,
    )
    assert not r.verified and "closer than 1.5 m" in r.verification


def test_the_conflicts(car):
    near = near_positions(car, D)
    xyz = np.stack([car.positions.column(c).to_numpy() for c in "xyz"], axis=1)
    ids = car.positions.column("position_id").to_numpy()
    a, b = near.nonzero()
    assert np.all(np.linalg.norm(xyz[np.searchsorted(ids, a)] - xyz[np.searchsorted(ids, b)], axis=1) < D)
    rows = spacing_rows(near, car.position_of_pose)
    used = np.isin(a, car.position_of_pose) & np.isin(b, car.position_of_pose)
    assert rows.shape == (int((used & (a < b)).sum()), car.n_poses)  # one row per close pair with poses
    assert set(np.asarray(rows.sum(axis=1)).ravel()) <= set(range(2, 2 * 45 + 1))
    assert too_close(np.array([[0, 0, 0], [1.0, 0, 0], [3.0, 0, 0]]), D) == [(0, 1, 1.0)]


def test_the_distance_is_in_metres_on_a_voxel_instance():
    inst = cpo.instance("bulldozer-32")  # thesis profile: coordinates in voxels of 0.25 m
    scale = inst.meta["frame"]["metres_per_unit"]
    free = cpo.solve(inst, cpo.MaxCoverage(n=5), "highs")
    assert _closest(free) * scale < 1.0  # the rule binds (two of its cameras are 0.71 m apart)
    r = cpo.solve(inst, cpo.MaxCoverage(n=5, min_distance_m=1.0), "highs")
    assert r.verified and r.status == "optimal" and _closest(r) * scale >= 1.0 - 1e-9
