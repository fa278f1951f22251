"""Exact solvers on real instances: agreement, time limits, export round trips, OR-Library
files, the bi-objective methods, and the settling of statuses and bounds."""

import json
import time

import numpy as np
import pytest

import cpo
from cpo.core.instance import Instance
from cpo.instances.orlib import read_set_cover, write_orlib
from cpo.solvers.result import Status


def test_solvers_agree_on_a_thesis_instance(car_m):
    objs = {}
    for method in ("highs", "scip", "cbc", "cvxpy-highs", "cvxpy-scip"):
        r = cpo.solve(car_m, n=5, method=method)
        assert r.status == Status.OPTIMAL and r.verified, (method, r.verification)
        assert r.bound is not None and r.gap <= 1e-4, (method, r.bound)
        objs[method] = r.objective
    assert set(objs.values()) == {458.0}  # 86.25 % of 531 (Pub2 Table 1 LP-SR car M: 86.2)


@pytest.mark.timing
def test_time_limit_returns_the_incumbent_and_covers_the_whole_call():
    """End to end with the solvers' own clocks (HiGHS, SCIP, CBC): the margins hold with the
    machine at a quarter of its speed."""
    rng = np.random.default_rng(7)
    inst = Instance.from_matrix(rng.random((700, 900)) < 0.03)
    for method in ("highs", "scip", "cbc"):
        t = time.perf_counter()
        r = cpo.solve(inst, n=12, method=method, time_limit=3, gap=0.0)
        wall = time.perf_counter() - t
        assert r.status == Status.TIME_LIMIT, method
        assert r.has_solution and r.verified and len(r.selected) == 12
        assert r.bound is not None and r.bound >= r.objective, (method, r.bound, r.bound_source)
        assert wall < 3 + 10, (method, wall)  # everything inside the limit: reduce, warm start, build, solve
        assert r.time_s <= 3 * 2.5, (method, r.time_s)  # CBC ran 5.2 s of a 3 s limit beside two CPU hogs


def test_a_mip_with_no_time_for_its_setup_is_not_started(monkeypatch):
    """HiGHS's MIP presolve and setup do not look at the clock: when the time left is
    shorter than their estimate, HiGHS is not started (it would overrun and find nothing),
    and the warm start is reported with the reason; with time for it, it runs."""
    from cpo.solvers import highs_backend

    rng = np.random.default_rng(7)
    inst = Instance.from_matrix(rng.random((700, 900)) < 0.03)
    monkeypatch.setattr(highs_backend, "MIP_SETUP_S_PER_NNZ", 1.0)  # hours for this model's nonzeros
    r = cpo.solve(inst, n=12, method="highs", path="matrix", time_limit=30, gap=0.0)
    assert r.status == Status.TIME_LIMIT and r.has_solution and r.verified and len(r.selected) == 12
    assert r.extra["fallback"] == "warm start"
    assert "HiGHS was not started" in r.extra["solver_message"], r.extra["solver_message"]
    assert "nonzeros take about" in r.extra["solver_message"]
    monkeypatch.setattr(highs_backend, "MIP_SETUP_S_PER_NNZ", 0.0)
    ran = cpo.solve(inst, n=12, method="highs", path="matrix", time_limit=30, gap=0.5)
    assert "not started" not in ran.extra["solver_message"] and "fallback" not in ran.extra


def test_optimal_only_with_a_bound_within_the_gap(car_m):
    """Every backend's claim is settled in one place: without a bound within the requested
    gap there is no 'optimal'."""
    from cpo.models.specs import MaxCoverage
    from cpo.solvers.settle import settle

    r = cpo.solve(car_m, n=5, method="highs")
    spec = MaxCoverage(n=5)
    claims = {"solver": r.objective + 3.0}  # a bound 3 points above the solution
    s = settle(
        car_m,
        spec,
        method="x",
        cameras=r.cameras,
        status=Status.OPTIMAL,
        bounds=claims,
        gap=1e-4,
        started=time.perf_counter(),
    )
    assert s.status == Status.FEASIBLE and s.bound == r.objective + 3 and "no bound" in s.extra["status_note"]
    ok = settle(
        car_m,
        spec,
        method="x",
        cameras=r.cameras,
        status=Status.FEASIBLE,
        bounds={"solver": r.objective},
        gap=1e-4,
        started=time.perf_counter(),
    )
    assert ok.status == Status.OPTIMAL
    # a bound that contradicts the solution is no bound; the coverable weight still bounds it
    bad = settle(
        car_m,
        spec,
        method="x",
        cameras=r.cameras,
        status=Status.OPTIMAL,
        bounds={"solver": 10.0},
        gap=1e-4,
        started=time.perf_counter(),
    )
    assert bad.bound_source == "coverable weight" and bad.status == Status.FEASIBLE


def test_cbc_reports_its_final_bound(car_s):
    from cpo.solvers.cbc_backend import final_bound

    r = cpo.solve(car_s, n=5, method="cbc", path="matrix")
    assert r.status == Status.OPTIMAL and r.gap <= 1e-4
    log = (
        "Cbc0010I After 100 nodes, 5 on tree, -314 best solution, best possible -315.54 (1.2 seconds)\n"
        "Result - Stopped on time limit\n\nObjective value:                -314.00000000\n"
        "Lower bound:                    -314.900\nGap:                            0.00\n"
    )
    assert final_bound(log, 314.0, True, 1e-4) == ("Stopped on time limit", 314.9)
    opt = "Cbc0010I ... best possible -315.54\nResult - Optimal solution found\n\nObjective value: -314\n"
    result, bound = final_bound(opt, 314.0, True, 1e-4)
    assert result == "Optimal solution found" and 314 < bound < 314.04  # never the intermediate 315.54


def test_verification_catches_a_corrupted_result(car_m):
    from dataclasses import replace

    from cpo.models.specs import MaxCoverage
    from cpo.solvers.settle import settle

    spec = MaxCoverage(n=5)
    r = cpo.solve(car_m, n=5, method="highs")
    assert r.verified

    def again(cams, claimed=None):
        return settle(
            car_m,
            spec,
            method="x",
            cameras=cams,
            status=Status.FEASIBLE,
            claimed_objective=claimed,
            started=time.perf_counter(),
        )

    assert "the cameras achieve" in again(r.cameras, claimed=r.objective + 1).verification
    assert "exactly 5" in again(r.cameras[:4]).verification
    moved = replace(r.cameras[0], position=(0.0, 0.0, 0.0))  # pose 0's id with other geometry
    assert "visibility matrix lists" in again((moved, *r.cameras[1:])).verification
    pos = car_m.position_of_pose
    same = [p for p in range(car_m.n_poses) if pos[p] == pos[r.selected[0]] and p != r.selected[0]]
    if same:
        two = car_m.cameras([r.selected[0], same[0]]) + r.cameras[2:]
        assert "share a mount" in again(two).verification


@pytest.mark.parametrize("modelling", ["pyomo", "matrix"])
@pytest.mark.parametrize("fmt", ["mps", "lp"])
def test_export_round_trip(car_m, tmp_path, modelling, fmt):
    import highspy
    import pyscipopt

    inproc = cpo.solve(car_m, n=5)
    done = cpo.export(car_m, tmp_path / f"car.{fmt}", cpo.MaxCoverage(n=5), modelling=modelling)
    path, sidecar = done.model_file, done.names_file
    side = json.loads(sidecar.read_text())
    assert side["sense"] == "maximize" and len(side["pose_variables"]) > 0 and side["path"] == modelling
    assert side["provenance"]["params_digest"] == car_m.meta["cache_key"]
    h = highspy.Highs()
    h.setOptionValue("output_flag", False)
    h.readModel(str(path))
    h.run()
    m = pyscipopt.Model()
    m.hideOutput()
    m.readProblem(str(path))
    assert m.getNVars() == done.columns and done.rows > 0 and done.nonzeros >= done.columns  # SCIP reads the same
    assert done.size_bytes == path.stat().st_size and side["rows"] == done.rows
    m.optimize()
    assert abs(h.getInfo().objective_function_value - inproc.objective) < 1e-6
    assert abs(m.getObjVal() - inproc.objective) < 1e-6
    sol = {v.name: m.getVal(v) for v in m.getVars()}
    chosen = [pid for name, pid in side["pose_variables"].items() if sol.get(name, 0) > 0.5]
    assert car_m.coverage(chosen) == inproc.objective


@pytest.mark.parametrize("name, optimum", [("scp41.txt", 429), ("scp42.txt", 512), ("scpe1.txt", 5)])
def test_orlib_optima(orlib, name, optimum):
    inst = read_set_cover(orlib(name))
    r = cpo.solve(inst, cpo.SetCover(cost_column="cost", one_per_position=False), "highs")
    assert r.status == Status.OPTIMAL and r.verified and r.objective == optimum


def test_orlib_reader_and_writer(orlib, tmp_path):
    inst = read_set_cover(orlib("scp41.txt"))
    assert (inst.n_points, inst.n_poses, inst.nnz) == (200, 1000, 4009)
    back = read_set_cover(write_orlib(inst, tmp_path / "copy.txt"))
    assert (back.visibility != inst.visibility).nnz == 0
    assert np.array_equal(back.poses.column("cost").to_numpy(), inst.poses.column("cost").to_numpy())
    e = read_set_cover(orlib("scpe1.txt"))
    assert (e.n_points, e.n_poses) == (50, 500)
    uni = read_set_cover(orlib("scp41.txt"), unicost=True)
    assert set(uni.poses.column("cost").to_numpy()) == {1.0}


def test_rail_and_gecco_formats(tmp_path):
    rail = tmp_path / "rail_toy.txt"
    rail.write_text("3 2\n1 2 1 2\n2 2 2 3\n")
    inst = read_set_cover(rail)  # detected by name: column-major
    assert inst.visibility.toarray().tolist() == [[True, False], [True, True], [False, True]]
    gecco = tmp_path / "ocp.txt"
    gecco.write_text("3 2\n1 1\n2 1 2\n1 2\n")
    g = read_set_cover(gecco, fmt="gecco")
    assert g.visibility.toarray().tolist() == [[True, False], [True, True], [False, True]]
    assert cpo.solve(g, cpo.SetCover(one_per_position=False)).objective == 2


@pytest.mark.parametrize(
    "content, message",
    [
        ("3 4\n1 1\n", "expected 4 column costs"),
        ("3 2\n1 1\n1 1\n", "row 2 of 3 is missing"),
        ("2 2\n1 1\n1 3\n1 1\n", "column index outside"),
        ("2 2\n1 1\n1 1\n1 1\n1 1 9\n", "left over"),
        ("x y\n", "integers"),
    ],
)
def test_bad_orlib_files(tmp_path, content, message):
    p = tmp_path / "scpbad.txt"
    p.write_text(content)
    with pytest.raises(cpo.InputError, match=message):
        read_set_cover(p)


def test_biobjective_and_pareto(car_s):
    r = cpo.solve(car_s, cpo.Biobjective(p=0.8), "highs")
    assert r.verified and r.status == Status.OPTIMAL and r.model == "biobjective"
    n = r.params["stage1_cameras"]
    assert len(r.cameras) == n == 5 and r.coverage_pct >= 80.0
    front = cpo.pareto(car_s, n_max=n)
    values = [f.objective for f in front.results]
    assert all(f.status == Status.OPTIMAL and f.verified for f in front.results)
    assert values == sorted(values) and values[-1] == r.objective == 272  # the proven n = 5 optimum of car-S
    assert values[n - 1] / 323 >= 0.8 and (n == 1 or values[n - 2] / 323 < 0.8)  # stage 1 is the smallest n
    assert [row["n"] for row in front.rows()] == list(range(1, n + 1))


@pytest.mark.parametrize("seed", range(4))
def test_lp_fixing_keeps_the_optimum_and_its_proof(seed):
    """Reduced-cost fixing against the warm start is exact: with and without it the same
    optimum is proven; the column-generated LP equals the whole LP relaxation."""
    from cpo.models.reductions import reduce_problem
    from cpo.models.specs import MaxCoverage
    from cpo.solvers.bounds import lp_relaxation
    from cpo.solvers.lp_fixing import lp_prices

    rng = np.random.default_rng(seed)
    inst = Instance.from_matrix(
        rng.random((80, 400)) < 0.06, positions=np.arange(400) // 4, weights=rng.integers(1, 4, 80).astype(float)
    )
    spec = MaxCoverage(n=4)
    red = reduce_problem(inst, spec)
    prices = lp_prices(red, spec, None, core_size=3, add=5)
    assert prices.rounds > 1 and prices.value == pytest.approx(lp_relaxation(inst, spec), abs=1e-6)
    off = cpo.solve(inst, n=4, fixing="off", path="matrix")
    on = cpo.solve(inst, n=4, fixing="on", path="matrix")
    assert off.status == on.status == Status.OPTIMAL and off.objective == on.objective
    fixed = on.extra["reductions"].get("lp_fixing")
    assert fixed is None or fixed["kept_poses"] < red.n_poses  # either the LP proved it, or poses were fixed


@pytest.mark.parametrize("seed", range(3))
def test_central_dual_potentials_bound_every_solution_that_uses_the_pose(seed, monkeypatch):
    """The second fixing's potentials (interior-point duals, Lagrangian bound) are upper
    bounds on every solution that uses the pose, whatever the duals' accuracy; the exact
    pipeline with it (forced on at any size) proves the same optimum."""
    from cpo.models.reductions import reduce_problem
    from cpo.models.specs import MaxCoverage
    from cpo.solvers import exact
    from cpo.solvers.bounds import lp_relaxation
    from cpo.solvers.lp_fixing import central_prices

    rng = np.random.default_rng(seed)
    inst = Instance.from_matrix(
        rng.random((80, 240)) < 0.07, positions=np.arange(240) // 4, weights=rng.integers(1, 4, 80).astype(float)
    )
    spec = MaxCoverage(n=4)
    red = reduce_problem(inst, spec)
    prices = central_prices(red, spec)
    lp = lp_relaxation(inst, spec)
    assert prices.value >= lp - 1e-6 and prices.value == pytest.approx(lp, abs=1e-3)
    for col in rng.choice(red.n_poses, 12, replace=False):
        pose = red.to_original([int(col)])[0]
        best = cpo.solve(inst, n=4, fixed=[pose], path="matrix", fixing="off")
        assert best.status == Status.OPTIMAL and pose in best.selected
        assert best.objective <= prices.potential[col] + 1e-6, (pose, best.objective, prices.potential[col])
    off = cpo.solve(inst, n=4, fixing="off", path="matrix")
    monkeypatch.setattr(exact, "CENTRAL_MIN_NNZ", 0)
    on = cpo.solve(inst, n=4, fixing="on", path="matrix")
    assert off.status == on.status == Status.OPTIMAL and on.verified and off.objective == on.objective
    central = on.extra["reductions"]["central_fixing"]  # on these three the first LP leaves a gap
    # the central duals fix poses the simplex duals left (32 -> 19, 25 -> 22, 28 -> 18)
    assert central["kept_poses"] < central["of"] == on.extra["reductions"]["lp_fixing"]["kept_poses"]
    assert central["bound"] >= on.objective - 1e-6


@pytest.mark.parametrize("seed", [14, 20, 30])
def test_lp_guided_search_runs_several_seeds_up_to_the_lp_bound(seed):
    """The LP-guided search runs lp_search_seeds independent searches (a work budget, the
    same on any machine) and stops at the LP bound: on these instances the first seed alone
    stays below what the four reach (jcb-128 n = 10: 1051 -> 1052, which the LP bound proves)."""
    from cpo.models.reductions import reduce_problem
    from cpo.models.specs import MaxCoverage
    from cpo.solvers import exact
    from cpo.solvers.lp_fixing import lp_prices
    from cpo.solvers.options import Context, ExactOptions

    rng = np.random.default_rng(seed)
    inst = Instance.from_matrix(rng.random((300, 600)) < 0.03, positions=np.arange(600) // 3)
    spec = MaxCoverage(n=6)
    red = reduce_problem(inst, spec)
    start, _ = exact.warm_start(red, spec, 1, None, (), Context().deadline, 0, Context().progress)
    lp = float(np.floor(lp_prices(red, spec, list(start), None).value + 1e-6))
    found = {}
    for k in (1, 4):
        opts = ExactOptions(lp_search_seeds=k, lp_search_restarts=5)
        best, rec = exact._lp_guided_search(red, spec, list(start), lp, opts, Context())
        again, again_rec = exact._lp_guided_search(red, spec, list(start), lp, opts, Context())
        assert sorted(best) == sorted(again) and rec == again_rec and not rec["time_limit_hit"]
        found[k] = exact._value(red, spec, best)
        # every seed runs unless one reaches the LP bound, which stops the search there
        at_bound = found[k] >= lp - 1e-9
        assert rec["seeds"] == k or (at_bound and rec["stopped"] == "reached the bound" and rec["seeds"] < k)
    assert found[1] < found[4] <= lp
    r = cpo.solve(inst, n=6, fixing="on", path="matrix", lp_search_restarts=5)
    assert r.status == Status.OPTIMAL and r.verified and r.objective >= found[4]
    assert r.params["budgets"]["lp_search_seeds"] == 4
    searched = r.extra["work"].get("lp_guided_search")  # none when the warm start meets the LP bound
    assert searched is None or 1 <= searched["seeds"] <= 4


def test_lp_fixing_on_a_physical_instance(dozer):
    from cpo.solvers.highs_backend import AFTER_FIXING as AFTER_FIXING_HIGHS

    r = cpo.solve(dozer, n=3)
    assert r.status == Status.OPTIMAL and r.verified and r.bound == r.objective
    fixing = r.extra["reductions"]["lp_fixing"]
    assert fixing["kept_poses"] < 0.2 * dozer.n_poses and fixing["lp_bound"] >= r.objective - 1e-6
    # the MIP after the fixing runs without the sub-MIP heuristics; none runs when the LP proves the start
    assert r.params["solver_params"] == (AFTER_FIXING_HIGHS if r.extra["model_size"]["n_vars"] else {})
    # the user's own HiGHS parameters win over those the fixed MIP is given, and the same
    # optimum is proven with the heuristics
    mine = cpo.solve(dozer, n=3, params={"mip_heuristic_run_rins": True})
    assert mine.params["solver_params"]["mip_heuristic_run_rins"] is True
    assert mine.status == Status.OPTIMAL and mine.objective == r.objective


def test_solver_params_from_text():
    """--option params.KEY=VALUE and --option params='{...}' reach the solver as typed values."""
    from cpo.solvers import registry

    highs = registry.get("highs")
    assert highs.make_options({"params.time_limit": "5", "params.presolve": "off"}).params == {
        "time_limit": 5,
        "presolve": "off",
    }
    assert highs.make_options({"params": '{"mip_heuristic_run_rins": true}'}).params == {"mip_heuristic_run_rins": True}
    base = highs.make_options({"params.mip_max_nodes": "1"})
    assert highs.make_options({"params.presolve": "on"}, base=base).params == {"mip_max_nodes": 1, "presolve": "on"}
    with pytest.raises(cpo.InputError, match=r"params\.b = 'x': HiGHS has no such option"):
        highs.make_options({"params.b": "x"}, base=base)  # checked by HiGHS itself, before any work
    with pytest.raises(cpo.InputError, match="params: expected a mapping"):
        highs.make_options({"params": "5"})
    with pytest.raises(cpo.InputError, match="expected a JSON object"):
        highs.make_options({"params": "{oops"})


def test_highs_runs_with_any_thread_count_after_another_run(car_s):
    """HiGHS keeps one thread scheduler per process: a run with threads=1 after a heuristic
    whose LP bound used the default count used to get no solution at all."""
    cpo.solve(car_s, n=5, method="metropolis", progress=False)
    for threads in (1, None, 2, 1):
        r = cpo.solve(car_s, n=5, method="highs", threads=threads, progress=False)
        assert r.status == cpo.Status.OPTIMAL and r.extra.get("fallback") is None


@pytest.mark.parametrize("seed", range(3))
def test_concave_cutting_plane_lp_bounds_every_selection_that_uses_the_pose(seed):
    """Concave k-coverage: the cutting-plane LP reaches the LP relaxation's value (HiGHS on
    the whole model), and each pose's potential bounds every selection that uses it (checked
    against the MIP with the pose fixed); the exact pipeline with the fixing (forced on at any
    size) proves the same optimum as without it."""
    from cpo.core.quality import random_decreasing
    from cpo.models.reductions import reduce_problem
    from cpo.models.specs import KCoverage
    from cpo.solvers.bounds import lp_relaxation
    from cpo.solvers.concave_lp import concave_prices

    rng = np.random.default_rng(seed)
    inst = Instance.from_matrix(
        rng.random((90, 160)) < 0.12, positions=np.arange(160) // 4, weights=rng.integers(1, 4, 90).astype(float)
    )
    spec = KCoverage(n=5, view_values=random_decreasing(seed).values)
    red = reduce_problem(inst, spec)
    start = list(red.from_original(cpo.solve(inst, spec, "greedy").selected))
    prices = concave_prices(red, spec, start)
    lp = lp_relaxation(inst, spec)
    assert prices.stopped == "lp solved" and prices.rounds > 1
    assert prices.value >= lp - 1e-6 and prices.value == pytest.approx(lp, rel=1e-5)
    assert prices.lp_value <= lp + 1e-6
    for col in rng.choice(red.n_poses, 10, replace=False):
        pose = red.to_original([int(col)])[0]
        best = cpo.solve(inst, spec, "highs", fixed=[pose], path="matrix", fixing="off", gap=0.0)
        assert best.status == Status.OPTIMAL and pose in best.selected
        assert best.objective <= prices.potential[col] + 1e-6, (pose, best.objective, prices.potential[col])
    off = cpo.solve(inst, spec, "highs", fixing="off", path="matrix", gap=0.0)
    on = cpo.solve(inst, spec, "highs", fixing="on", path="matrix", gap=0.0)
    assert off.status == on.status == Status.OPTIMAL and on.verified
    assert on.objective == pytest.approx(off.objective, abs=1e-9)
    fixing = on.extra["reductions"]["lp_fixing"]
    assert fixing["kept_poses"] < fixing["of"] and fixing["stopped"] in ("lp solved", "bound reached")
