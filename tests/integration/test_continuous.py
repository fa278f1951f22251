"""Continuous camera orientation: the inflated-FoV relaxation, exact ascent, the MINLP and
the certified refine method agreeing on toys, and continuous never below discrete."""

import json

import numpy as np
import pytest

import cpo
from cpo.generators.continuous import Cells, cell_matrix, continuous_model
from cpo.generators.rules import rule_of
from cpo.solvers.result import Status


@pytest.fixture(scope="module")
def car_s_physical():
    return cpo.instance("car-S")


@pytest.fixture(scope="module")
def model(car_s_physical):
    return continuous_model(car_s_physical)


def test_inflated_cells_hold_every_orientation_inside(model):
    """The relaxation behind the upper bound: no orientation sampled inside a cell sees a
    point that the cell's inflated view misses."""
    rng = np.random.default_rng(0)
    for size in (15.0, 4.0, 1.0):
        cells = Cells.grid(model, size, size).take(rng.choice(model.n_mounts * 16, 60, replace=False) % 10**9)
        cells = cells.take(np.flatnonzero(cells.mount < model.n_mounts))
        A, _ = cell_matrix(model, cells, inflated=True)
        for c in range(len(cells)):
            m = int(cells.mount[c])
            idx = model.los.indices[model.los.indptr[m] : model.los.indptr[m + 1]]
            y = rng.uniform(cells.yaw0[c], cells.yaw1[c], 40)
            p = rng.uniform(cells.pitch0[c], cells.pitch1[c], 40)
            seen = idx[model.seen(m, y, p).any(axis=0)]
            inflated = set(A.indices[A.indptr[c] : A.indptr[c + 1]].tolist())
            assert set(seen.tolist()) <= inflated, (size, c)


def test_exact_ascent_never_loses_and_matches_the_rule(car_s_physical, model):
    from cpo.solvers.continuous import ascend

    poses = [car_s_physical.pose(p) for p in (0, 50, 100)]  # three of the instance's own (valid) poses
    start = [(int(r["position_id"]), float(r["yaw_offset_deg"]), float(r["pitch_deg"])) for r in poses]
    before = model.coverage(start)
    after = ascend(model, start)
    assert model.coverage(after) >= before
    cams = [model.camera_of(m, y, p) for m, y, p in after]
    ev = rule_of(car_s_physical).evaluate(cams)
    assert float(car_s_physical.weights[ev.views > 0].sum()) == model.coverage(after)
    assert model.valid(
        np.array([c[0] for c in after]), np.array([c[1] for c in after]), np.array([c[2] for c in after])
    ).all()


@pytest.mark.parametrize("seed", [0, 1])
def test_minlp_and_refine_prove_the_same_continuous_optimum_on_toys(car_s_physical, seed):
    rng = np.random.default_rng(seed)
    toy = car_s_physical.cut(
        rng.choice(car_s_physical.positions.num_rows, 10, replace=False),
        rng.choice(car_s_physical.n_points, 60, replace=False),
    )
    exact = cpo.solve(toy, cpo.MaxCoverage(n=2), "minlp")
    refined = cpo.solve(toy, cpo.MaxCoverage(n=2), "refine")
    discrete = cpo.solve(toy, n=2)
    assert exact.status == refined.status == Status.OPTIMAL and exact.verified and refined.verified
    assert exact.objective == refined.objective >= discrete.objective
    assert all(c.pose_id is None and c.yaw_deg is not None for c in refined.cameras)


def test_continuous_cameras_obey_the_grids_filters(car_s_physical, model):
    """A continuous camera passes the filters the grid's poses passed (it sees cov_min points,
    the vehicle fills at most 30 % of its image): on the grid's own orientations the
    admissible ones are exactly the instance's poses, the rejected-for-self-occlusion ones
    included."""
    from cpo.generators.orientations import yaw_pitch_grid

    o = car_s_physical.meta["params"]["orientations"]
    ys, ps = yaw_pitch_grid(
        o["yaw_range_deg"], o["yaw_step_deg"], o["pitch_min_deg"], o["pitch_max_deg"], o["pitch_step_deg"]
    )
    m = np.repeat(np.arange(model.n_mounts), len(ys))
    y, p = np.tile(ys, model.n_mounts), np.tile(ps, model.n_mounts)
    ok = model.admissible(m, y, p)
    poses = car_s_physical.poses
    have = {
        (int(a), round(float(b), 6), round(float(c), 6))
        for a, b, c in zip(
            poses.column("position_id").to_numpy(),
            poses.column("yaw_offset_deg").to_numpy(),
            poses.column("pitch_deg").to_numpy(),
            strict=True,
        )
    }
    assert {
        (int(a), round(float(b), 6), round(float(c), 6)) for a, b, c in zip(m[ok], y[ok], p[ok], strict=True)
    } == have
    counts = car_s_physical.meta["counts"]
    assert model.valid(m, y, p).sum() - ok.sum() == counts["rejected_coverage"] + counts["rejected_self"] > 0
    assert model.filters() == {"cov_min": 15, "self_max_fraction": 0.3, "self_samples": [8, 6]}


def test_refine_certifies_the_continuous_optimum_of_car_s(car_s_physical, model):
    r = cpo.solve(car_s_physical, cpo.MaxCoverage(n=5), "refine", gap=0.01)
    assert r.verified and r.status == Status.OPTIMAL and r.gap <= 0.01
    assert r.objective >= r.extra["discrete_optimum"]  # continuous is never below the default grid
    assert r.bound_source == "inflated-FoV relaxation"
    assert r.extra["filters"] == model.filters()
    assert model.admissible(
        [c.position_id for c in r.cameras], [c.yaw_offset_deg for c in r.cameras], [c.pitch_deg for c in r.cameras]
    ).all()


def test_a_continuous_result_is_never_below_the_grid_design_it_started_from(car_s_physical, monkeypatch):
    """Should the continuous search end below the grid design under the instance's rule (a
    time limit that cuts it, say), the grid design, a valid continuous design, is reported."""
    import cpo.solvers.continuous as cont

    def worse(instance, model, n, best, opts, ctx, history, integral, cut, mount_bounds=None):
        return [best[0]] * n, 0.0, float("inf"), 0  # every camera on the first one: far worse

    monkeypatch.setattr(cont, "bracket", worse)
    r = cpo.solve(car_s_physical, cpo.MaxCoverage(n=5), "refine", gap=0.01)
    assert r.verified and r.objective == r.extra["discrete_optimum"]
    assert r.extra["continuous_design_objective"] < r.objective and r.extra["reported"].startswith("the grid design")


def test_minlp_export_and_size_guard(car_s_physical, tmp_path):
    import pyscipopt

    from cpo.models import minlp

    toy = car_s_physical.cut(range(6), range(40))
    m = minlp.build(continuous_model(toy), 2)
    done = cpo.export(toy, tmp_path / "toy.nl", model=cpo.MaxCoverage(n=2, continuous=True))
    out, sidecar = done.model_file, done.names_file
    s = pyscipopt.Model()
    s.hideOutput()
    s.readProblem(str(out))
    assert s.getNVars() == len(list(m.component_data_objects(ctype=__import__("pyomo.environ").environ.Var)))
    side = json.loads(sidecar.read_text())
    assert side["format"] == "nl" and side["model"] == "max-coverage-continuous" and side["mounts"] == list(m.M)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["toy.col", "toy.nl", "toy.nl.json", "toy.row"]
    with pytest.raises(cpo.InputError, match="export it as nl"):
        cpo.export(toy, tmp_path / "toy.mps", model=cpo.MaxCoverage(n=2, continuous=True))
    with pytest.raises(cpo.InputError, match="refine method"):
        cpo.solve(car_s_physical, cpo.MaxCoverage(n=5), "minlp")


def test_refine_keeps_within_the_memory_budget_and_says_what_is_loose(car_s_physical):
    from cpo.core.memory import memory_limit

    with memory_limit("64K"):  # not even the first round of cells fits
        r = cpo.solve(car_s_physical, cpo.MaxCoverage(n=5), "refine", gap=1e-9)
    assert r.verified and r.status == Status.FEASIBLE and r.objective >= r.extra["discrete_optimum"]
    note = r.extra["bound_note"]
    assert note.startswith("cell refinement stopped: the next round's") and "--max-memory" in note
    assert "no round of the cells finished" in note
    assert r.bound == pytest.approx(float(car_s_physical.weights.sum()))  # only the trivial bound is proved


def test_an_open_bracket_says_at_which_mounts_a_better_design_may_be(car_s_physical):
    from cpo.solvers.continuous import _mount_bounds

    pot = np.array([10.0, 12.0, 11.0, 9.0, 12.5])
    got = _mount_bounds(np.array([3, 3, 5, 7, 8]), pot, lower=10.5, integral=True)
    assert got == [{"mount": 8, "bound": 12, "cells": 1}, {"mount": 3, "bound": 12, "cells": 2}]  # 5: 11 < 11.5
    # one round of 15-degree cells (a work limit: cells are not split below 15 degrees)
    r = cpo.solve(car_s_physical, cpo.MaxCoverage(n=5), "refine", gap=1e-9, min_cell=15.0)
    assert r.status == Status.FEASIBLE and r.bound > r.objective
    open_ = r.extra["mount_bounds"]
    assert open_ and all(r.objective + 1 <= b["bound"] <= r.bound for b in open_)
    assert len({b["mount"] for b in open_}) == len(open_) < car_s_physical.positions.num_rows
    assert f"needs a camera at one of {len(open_)} of the" in r.extra["bound_note"]


def test_cells_are_split_where_the_bound_is_loosest_within_the_memory_budget():
    from cpo.solvers.continuous import _cells_to_split

    seen, potential = np.array([10, 20, 30, 40]), np.array([5.0, 9.0, 7.0, 1.0])
    small = np.array([False, False, True, False])  # cell 2 is at min_cell already
    split, nnz = _cells_to_split(seen, potential, small, 1e9)
    assert split.tolist() == [True, True, False, True] and nnz == 10 * 4 + 20 * 4 + 30 + 40 * 4
    split, nnz = _cells_to_split(seen, potential, small, 165)  # room for the most promising one only
    assert split.tolist() == [False, True, False, False] and nnz == 160
    assert not _cells_to_split(seen, potential, small, 50)[0].any()  # not even the cells as they are


def test_a_timed_solve_leaves_its_outputs_time():
    import argparse

    from cpo.cli.outputs import OUTPUTS_S, leave_time_for_outputs
    from cpo.core.timing import Deadline

    d = Deadline.of(60.0)
    args = argparse.Namespace(no_picture=False, no_scene=False)
    part = leave_time_for_outputs(args, d)
    assert part.start == d.start and part.limit == pytest.approx(60.0 - OUTPUTS_S) and part.user_limit == 60.0
    assert leave_time_for_outputs(argparse.Namespace(no_picture=True, no_scene=True), d) is d
    assert leave_time_for_outputs(args, Deadline.of(None)).limit is None
