"""Every model on tiny hand-solvable instances, through every solver and both paths."""

import numpy as np
import pytest
from toys import tiny

import cpo
from cpo.core.errors import InputError
from cpo.core.instance import Instance
from cpo.models.problem import ModelKind
from cpo.models.specs import KCoverage, MaxCoverage, SetCover, model_class

SOLVERS = [
    ("highs", "matrix"),
    ("highs", "pyomo"),
    ("scip", "matrix"),
    ("scip", "pyomo"),
    ("cbc", "matrix"),
    ("cbc", "pyomo"),
    ("cvxpy-highs", "matrix"),
    ("cvxpy-scip", "matrix"),
]


def solve(inst, spec, method="highs", path="auto"):
    return cpo.solve(inst, spec, method, path=path)


# poses: p0 {0,1}, p1 {1,2}, p2 {2,3}, p3 {0}, p4 {4} ; point 5 is seen by nobody
BASE = [[0, 1], [1, 2], [2, 3], [0], [4]]


@pytest.mark.parametrize("solver, path", SOLVERS)
def test_max_coverage_known_optimum(solver, path):
    inst = tiny(BASE, 6)
    r = solve(inst, MaxCoverage(n=2), solver, path)
    assert r.status == "optimal" and r.verified, r.verification
    assert r.objective == 4 and r.selected == (0, 2)
    assert r.coverage_pct == pytest.approx(100 * 4 / 6)
    assert r.extra["uncoverable_points"] == [5]
    # p0 and p2 at the same mount position: one of them only
    inst2 = tiny(BASE, 6, positions=[0, 1, 0, 2, 3])
    r2 = solve(inst2, MaxCoverage(n=2), solver, path)
    assert r2.objective == 3 and r2.verified
    r3 = solve(inst2, MaxCoverage(n=2, one_per_position=False), solver, path)
    assert r3.objective == 4


@pytest.mark.parametrize("products", ["all", "seen"])
@pytest.mark.parametrize(
    "solver, path", [("highs", "matrix"), ("highs", "pyomo"), ("scip", "pyomo"), ("cbc", "matrix")]
)
def test_linearized_equals_compact(solver, path, products):
    rng = np.random.default_rng(4)
    A = rng.random((25, 18)) < 0.2
    inst = Instance.from_matrix(A, positions=np.arange(18) // 2)
    compact = solve(inst, MaxCoverage(n=3), solver, path)
    spec = MaxCoverage(form="linearized", n=3, products=products, reduce=False)
    lin = solve(inst, spec, solver, path)
    assert lin.status == compact.status == "optimal"
    assert lin.objective == compact.objective and lin.verified
    n_prod = int(A.sum()) if products == "seen" else A.size
    assert lin.extra["model_size"]["n_vars"] == 18 + 25 + n_prod


def test_linearized_products_pairs():
    from cpo.models.linearized import product_pairs
    from cpo.models.reductions import reduce_problem

    inst = tiny(BASE, 6)
    red = reduce_problem(inst, MaxCoverage(reduce=False))
    G = red.A.toarray()
    j, p, g = product_pairs(red, MaxCoverage(form="linearized", products="seen"))
    assert len(j) == G.sum() and G[j, p].all() and (g == 1).all()
    assert np.all(np.diff(j * G.shape[1] + p) > 0)  # sorted by point, then pose
    j, p, g = product_pairs(red, MaxCoverage(form="linearized"))
    assert len(j) == G.size and np.array_equal(g, G[j, p].astype(float))


def test_linearized_refuses_large_models():
    inst = Instance.from_matrix(np.ones((100, 100), bool))
    with pytest.raises(InputError, match="10,000 product variables"):
        solve(inst, MaxCoverage(form="linearized", n=2, max_products=5000, reduce=False))
    sparse = Instance.from_matrix(np.eye(100, dtype=bool))
    with pytest.raises(InputError, match=r"100 product variables \(seen"):
        solve(sparse, MaxCoverage(form="linearized", products="seen", n=2, max_products=99, reduce=False))
    with pytest.raises(InputError, match="products must be one of all, seen"):
        MaxCoverage(products="some")


@pytest.mark.parametrize("solver, path", SOLVERS)
def test_set_cover(solver, path):
    inst = tiny(BASE, 6)
    r = solve(inst, SetCover(), solver, path)
    assert r.status == "optimal" and r.verified
    assert r.objective == 3 and set(r.selected) == {0, 2, 4}  # every coverable point, not the unseen one
    half = solve(inst, SetCover(p=0.5), solver, path)
    assert half.objective == 2 and half.verified and half.covered_weight >= 3
    bad = solve(inst, SetCover(p=0.9), solver, path)
    assert bad.status == "infeasible" and not bad.has_solution  # 5 of 6 points are coverable


def test_weighted_set_cover_and_budget():
    inst = tiny(BASE, 6, costs=[5, 1, 1, 1, 1])
    r = solve(inst, SetCover(cost_column="cost"))
    assert r.objective == 4 and set(r.selected) == {1, 2, 3, 4}
    m = solve(inst, MaxCoverage(n=2, exact_n=False, cost_column="cost", budget=2))
    assert m.verified and m.objective == 3  # p0 is too expensive


@pytest.mark.parametrize("solver, path", SOLVERS)
def test_k_coverage(solver, path):
    # p0 and p1 both see points 0..3; p2 sees 4, 5, 6: with f = (1, 1.5) two views of 4 points
    # (6) beat one view of 4 plus one of 3 (7) only if ... check the arithmetic below
    inst = tiny([[0, 1, 2, 3], [0, 1, 2, 3], [4, 5, 6]], 7)
    r = solve(inst, KCoverage(n=2, view_values=(1.0, 1.5)), solver, path)
    assert r.verified and r.objective == 7 and 2 in r.selected
    r2 = solve(inst, KCoverage(n=2, view_values=(1.0, 2.0)), solver, path)
    assert r2.objective == 8 and set(r2.selected) == {0, 1}  # stereo pays more than the extra points


def test_bad_specs():
    for cls, bad in (
        (MaxCoverage, {"n": 0}),
        (MaxCoverage, {"n": 2.5}),
        (MaxCoverage, {"products": "some"}),
        (MaxCoverage, {"form": "linearized", "continuous": True}),
        (SetCover, {"p": 0}),
        (KCoverage, {"view_values": (1.0, 0.5)}),
        (KCoverage, {"view_values": (0.0,)}),
        (KCoverage, {"view_values": "many"}),
        (MaxCoverage, {"budget": -1}),
    ):
        with pytest.raises(InputError):
            cls(**bad)
    with pytest.raises(InputError, match="unknown model 'best'"):
        model_class("best")
    assert model_class("max-coverage-linearized") == (MaxCoverage, {"form": "linearized"})
    assert MaxCoverage(form="linearized").kind == ModelKind.MAX_COVERAGE_LINEARIZED
    assert SetCover(p=0.5).fields() == {
        "p": 0.5,
        "one_per_position": True,
        "cost_column": None,
        "reduce": True,
        "min_distance_m": None,
    }
    # a convex f is a valid (non-submodular) k-coverage model, solved with binary views
    assert not KCoverage(view_values=(1.0, 3.0)).concave
    with pytest.raises(InputError, match="unknown method"):
        solve(tiny(BASE, 6), MaxCoverage(), "gurobi")


def test_reductions_map_back_to_original_ids():
    # pose 3 duplicates pose 0 at the same position, pose 4 is dominated by pose 1 at its position
    cols = [[0, 1], [2, 3, 4], [5], [0, 1], [2, 3], [6]]
    inst = tiny(cols, 8, positions=[0, 1, 2, 0, 1, 3])
    r = solve(inst, MaxCoverage(n=3))
    red = r.extra["reductions"]
    assert red["identical_poses"] == 1 and red["dominated_poses"] == 1 and red["uncoverable_points"] == 1
    assert r.objective == 6 and r.verified
    assert set(r.selected) <= {0, 1, 2, 5} and len(r.selected) == 3
    plain = solve(inst, MaxCoverage(n=3, reduce=False))
    assert plain.objective == r.objective


@pytest.mark.parametrize("seed", range(6))
def test_pyomo_and_matrix_paths_agree(seed):
    rng = np.random.default_rng(seed)
    J, P = 40, 30
    A = rng.random((J, P)) < 0.15
    w = rng.integers(1, 4, size=J).astype(float)
    inst = Instance.from_matrix(
        A, positions=rng.integers(0, 18, size=P), weights=w, costs=rng.integers(1, 5, size=P).astype(float)
    )
    for spec in (
        MaxCoverage(n=4),
        SetCover(one_per_position=False, cost_column="cost"),
        KCoverage(n=3, view_values=(1.0, 1.6, 1.8)),
        SetCover(p=0.7, one_per_position=False),
    ):
        a = solve(inst, spec, "highs", "pyomo")
        b = solve(inst, spec, "highs", "matrix")
        assert a.status == b.status
        if a.has_solution:
            assert a.objective == pytest.approx(b.objective) and a.verified and b.verified


def _best_coverage(red, n, exact_n, one_per_position):
    """Brute force over the reduced columns: the best weight covered by n (or <= n) poses."""
    import itertools

    A = red.A.toarray()
    best = 0.0
    sizes = [n] if exact_n else range(1, n + 1)
    for k in sizes:
        for cols in itertools.combinations(range(red.n_poses), k):
            if one_per_position and len(set(red.positions[list(cols)])) < k:
                continue
            best = max(best, float(red.weights[A[:, list(cols)].any(axis=1)].sum()))
    return best


def test_reductions_after_fixing_keep_the_optimum():
    """Merging the points the kept poses cannot tell apart and dropping the poses a pose
    alone at its position dominates keep the best coverage, with and without exactly n,
    with and without one camera per position; and the start's columns stay."""
    from cpo.models.reductions import reduce_problem

    dropped = shrunk = 0
    for seed in range(10):
        rng = np.random.default_rng(seed)
        J, P = 18, 16
        A = rng.random((J, P)) < rng.uniform(0.1, 0.4)
        for a in rng.choice(P, 5, replace=False):  # some poses inside others
            A[:, a] &= A[:, int(rng.integers(P))]
        # positions: some alone, some shared by two or three poses
        positions = np.sort(rng.integers(0, 10, size=P))
        inst = Instance.from_matrix(A, positions=positions, weights=rng.integers(1, 4, J).astype(float))
        for exact_n, one in ((True, True), (False, True), (True, False)):
            spec = MaxCoverage(n=3, exact_n=exact_n, one_per_position=one)
            red = reduce_problem(inst, spec)
            if (len(np.unique(red.positions)) if one else red.n_poses) < 3:
                continue
            # after a fixing: fewer poses, points they cannot tell apart merged
            part = red.subset(np.flatnonzero(np.arange(red.n_poses) % 3 != 1))
            merged = part.merge_points()
            shrunk += merged.n_points < part.n_points
            if (len(np.unique(part.positions)) if one else part.n_poses) >= 3:
                assert _best_coverage(merged, 3, exact_n, one) == _best_coverage(part, 3, exact_n, one)
            after = red.merge_points().drop_dominated(spec, keep=[0])
            assert after.n_points <= red.n_points and after.n_poses <= red.n_poses
            assert red.pose_ids[0] in after.pose_ids
            assert _best_coverage(after, 3, exact_n, one) == _best_coverage(red, 3, exact_n, one)
            dropped += after.n_poses < red.n_poses
    assert dropped >= 10 and shrunk >= 10  # both rules had something to do in many of the 30 cases
    # a pose inside another is kept when that other shares its position with a pose the
    # optimum needs: c (position 0) and a (position 1) cover 6; b (also position 0) holds a
    from toys import tiny

    inst = tiny([[0, 1, 2, 3], [0, 4, 5], [4, 5], [0], [6]], 7, positions=[0, 0, 1, 2, 3])
    spec = MaxCoverage(n=2)
    red = reduce_problem(inst, spec).merge_points()
    after = red.drop_dominated(spec)
    assert 2 in after.pose_ids and _best_coverage(after, 2, True, True) == 6
    assert cpo.solve(inst, n=2, fixing="on", path="matrix").objective == 6


def test_typed_models_validate():
    with pytest.raises(cpo.InputError, match="number of cameras"):
        cpo.MaxCoverage(n=0)
    with pytest.raises(cpo.InputError, match="form"):
        cpo.MaxCoverage(form="dense")
    with pytest.raises(cpo.InputError, match="non-decreasing"):
        cpo.KCoverage(view_values=(1, 0.5))
    assert cpo.SetCover(p=0.9).p == 0.9 and cpo.SetCover(p=0.9).kind == "set-cover"


def test_every_model_field_has_its_line_and_every_kind_is_registered():
    from cpo.models.problem import ModelKind
    from cpo.models.specs import FIELD_DOCS, MODELS, field_docs, field_names

    docs = field_docs()  # a field without a line would raise KeyError here
    assert set(docs) == {f for cls, _ in MODELS.values() for f in field_names(cls)} == set(FIELD_DOCS)
    assert {str(k) for k in ModelKind} == set(MODELS)


def test_a_new_model_kind_is_its_class_and_its_registration():
    """What adding a model kind takes: a Model class answering what the layers ask (here on
    the compact max coverage rows) and register_model; the exact methods, the plan and the
    verification then know it, and it solves to the same optimum as the kind it mirrors."""
    from dataclasses import dataclass

    from cpo.models.problem import Model, check_cameras
    from cpo.models.specs import MODELS, register_model
    from cpo.solvers import registry

    @dataclass(frozen=True)
    class AtMost(Model):
        """At most n cameras maximizing the weight they see."""

        n: int = 5
        one_per_position: bool = True
        reduce: bool = True

        def __post_init__(self):
            check_cameras(self.n)

        kind, formulation, exact_n = "demo-at-most", "max_coverage", False

    try:
        register_model(AtMost)
        assert "demo-at-most" in registry.get("highs").models and "demo-at-most" not in registry.get("greedy").models
        inst = tiny(BASE, 6)
        r = cpo.solve(inst, AtMost(n=2), "highs")
        same = cpo.solve(inst, MaxCoverage(n=2, exact_n=False), "highs")
        assert r.verified and r.model == "demo-at-most" and r.objective == same.objective
        with pytest.raises(InputError, match="not demo-at-most"):
            cpo.solve(inst, AtMost(n=2), "greedy")
        with pytest.raises(InputError, match="registered twice"):
            register_model(type("Other", (AtMost,), {}))
    finally:
        MODELS.pop("demo-at-most", None)
