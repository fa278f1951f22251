"""Scenes (Bogaerts et al. 2019): quality functions, k-coverage with marginal values (greedy,
swap search, the MIP for concave and non-concave f), and the scene profile."""

import dataclasses
import itertools
import json
import re

import numpy as np
import pytest
import scipy.sparse as sp
import trimesh

import cpo
from cpo.core.errors import InputError
from cpo.core.quality import Quality, at_least, clipped, parse, random_decreasing
from cpo.generators.rules import rule_of
from cpo.solvers.local_search import objective, swap_local_search


def _random_instance(seed, J=40, P=9, density=0.3):
    rng = np.random.default_rng(seed)
    A = sp.csc_matrix(rng.random((J, P)) < density)
    return cpo.Instance.from_matrix(A, weights=rng.integers(1, 4, J).astype(float))


def _brute_force(inst, n, marginals):
    A, w = inst.visibility, inst.weights
    return max(objective(A, w, list(c), marginals) for c in itertools.combinations(range(A.shape[1]), n))


# ---------------------------------------------------------------- quality functions


def test_quality_families_and_their_submodularity():
    q = at_least(2)
    assert q.marginals == (0.0, 1.0) and q.values == (0.0, 1.0)
    assert not q.submodular and "no 1 - 1/e guarantee" in q.check()["why"]
    assert q.concave_majorant().marginals == (0.5, 0.5)
    assert at_least(1).submodular and clipped(3).submodular and clipped(3).values[-1] == pytest.approx(1.0)
    s = random_decreasing(7)
    assert len(s.marginals) == 6 and sum(s.marginals) == pytest.approx(1.0)
    assert all(a > b > 0 for a, b in zip(s.marginals, s.marginals[1:], strict=False))
    assert s.submodular and random_decreasing(7) == s and random_decreasing(8) != s
    # the majorant of a convex-then-flat f is concave, above f, equal at the ends
    f = Quality((0.0, 0.2, 0.8, 0.0))
    g = f.concave_majorant()
    assert g.submodular and np.all(np.asarray(g.values) >= np.asarray(f.values) - 1e-12)
    assert g.values[-1] == pytest.approx(f.values[-1])
    assert parse("at-least:3") == at_least(3) and parse("random:2:4") == random_decreasing(2, 4)
    assert parse("0.5,0.3").marginals == (0.5, 0.3)
    for bad in ("at-least:x", "0.5,-1", "nonsense", "0,0"):
        with pytest.raises(InputError):
            parse(bad)


# ---------------------------------------------------------------- k-coverage by marginal values


@pytest.mark.parametrize("marginals", [(0.0, 1.0), (0.5, 0.3, 0.2), (0.0, 0.0, 1.0)])
def test_swap_search_with_marginals_is_a_true_local_optimum(marginals):
    inst = _random_instance(3, J=60, P=12)
    A, w = inst.visibility, inst.weights
    sel, st = swap_local_search(A, w, [0, 1, 2, 3], marginals=marginals)
    assert st["value"] == pytest.approx(objective(A, w, sel, marginals))
    # no single exchange improves (checked by brute force)
    for k, q in itertools.product(range(len(sel)), range(A.shape[1])):
        if q in sel:
            continue
        other = sel[:k] + [q] + sel[k + 1 :]
        assert objective(A, w, other, marginals) <= st["value"] + 1e-9


@pytest.mark.parametrize("path", ["matrix", "pyomo"])
@pytest.mark.parametrize("quality", [at_least(2), random_decreasing(1, 3), at_least(3)])
def test_k_coverage_mip_is_exact_for_concave_and_non_concave_qualities(path, quality):
    inst = _random_instance(5)
    model = cpo.KCoverage(n=3, view_values=quality.values, one_per_position=False)
    r = cpo.solve(inst, model, "highs", path=path)
    best = _brute_force(inst, 3, quality.marginals)
    assert r.status == "optimal" and r.verified
    assert r.objective == pytest.approx(best) and r.bound == pytest.approx(best, rel=1e-4)


def test_greedy_and_local_search_on_a_non_submodular_quality():
    inst = _random_instance(11, J=80, P=15)
    q = at_least(2)
    model = cpo.KCoverage(n=4, view_values=q.values, one_per_position=False)
    best = _brute_force(inst, 4, q.marginals)
    g = cpo.solve(inst, model, "greedy-lazy")
    ls = cpo.solve(inst, model, "local-search")
    # ranked by the concave majorant, the first camera is not a blind pick
    assert g.objective > 0 and g.extra["stats"]["greedy_ranked_by"] == [0.5, 0.5]
    assert g.extra["quality"]["submodular"] is False
    assert g.objective <= ls.objective <= best + 1e-9 and ls.verified
    # no greedy certificate for a non-submodular f: the bound is the LP or the trivial one
    assert ls.bound_source != "greedy certificate" and ls.bound >= best - 1e-9


def test_greedy_certificate_for_a_submodular_quality_is_a_valid_bound():
    inst = _random_instance(2, J=70, P=12)
    q = random_decreasing(4, 4)
    model = cpo.KCoverage(n=3, view_values=q.values, one_per_position=False)
    from cpo.solvers.bounds import greedy_certificate

    cert = greedy_certificate(inst, 3, model)
    assert cert >= _brute_force(inst, 3, q.marginals) - 1e-9
    assert greedy_certificate(inst, 3, cpo.KCoverage(n=3, view_values=at_least(2).values)) is None


def test_view_values_must_be_monotone():
    with pytest.raises(InputError, match="non-decreasing"):
        cpo.KCoverage(n=2, view_values=(1.0, 0.5))
    with pytest.raises(InputError, match="non-decreasing"):
        cpo.KCoverage(n=2, view_values=(0.0, 0.0))
    assert not cpo.KCoverage(n=2, view_values=(0.0, 1.0)).concave


# ---------------------------------------------------------------- the scene profile


def _room(tmp_path):
    """A 6 x 4 x 3 m room as slabs, with one 1 x 1 x 3 m pillar in the middle."""
    from cpo.generators.scenes import _room_shell, box

    parts = _room_shell(6.0, 4.0, 3.0) + [box((2.5, 1.5, 0.0), (3.5, 2.5, 3.0))]
    mesh = trimesh.util.concatenate(parts)
    path = tmp_path / "room.ply"
    mesh.export(path)
    return path


SCENE_TOML = """
name = "room"
mesh = "room.ply"
n_cameras = 3
quality = "at-least:2"
seed = 4
evaluation_spacing_m = 0.25

[camera]
hfov_deg = 90.0
vfov_deg = 53.13
far_m = 8.0

[[mounts]]
kind = "patch"
sampling = "random"
count = 60
origin = [0.1, 0.1, 3.0]
u = [5.8, 0.0, 0.0]
v = [0.0, 3.8, 0.0]
normal = [0.0, 0.0, -1.0]
name = "ceiling"

[[mounts]]
kind = "segment"
sampling = "regular"
spacing_m = 1.0
start = [0.5, 0.05, 2.5]
end = [5.5, 0.05, 2.5]
normal = [0.0, 1.0, 0.0]
name = "wall rail"

[orientations]
kind = "random"
count = 2

[[aoi]]
lo = [0.05, 0.05, 0.05]
hi = [5.95, 3.95, 2.0]
spacing_m = 0.5
name = "room"
"""


@pytest.fixture
def scene_file(tmp_path):
    _room(tmp_path)
    f = tmp_path / "room.toml"
    f.write_text(SCENE_TOML)
    return f


def test_a_scene_file_builds_an_instance_the_rule_reproduces(scene_file):
    inst = cpo.instance(scene=scene_file)
    c = inst.meta["counts"]
    assert inst.meta["profile"] == "scene" and c["n_mounts_sampled"] == 60 + 5 and c["n_orientations"] == 2
    # the ceiling mounts that fall inside the pillar are dropped
    assert c["n_mounts_in_solids"] == 3 and c["n_positions"] == 62
    mounts = np.stack([inst.column("positions", a) for a in "xyz"], axis=1)
    assert not np.any(np.all((mounts > [2.5, 1.5, 0.0]) & (mounts < [3.5, 2.5, 3.0]), axis=1))
    assert c["n_poses"] == 124 and c["n_pairs_occluded"] > 0  # the pillar hides points
    pts = np.stack([inst.column("points", a) for a in "xyz"], axis=1)
    in_pillar = np.all((pts > [2.5, 1.5, 0.0]) & (pts < [3.5, 2.5, 3.0]), axis=1)
    assert not in_pillar.any() and len(pts) == 12 * 8 * 4 - 2 * 2 * 4  # the pillar's samples are dropped
    # random orientations never point upward
    assert np.all(inst.column("poses", "dz") <= 1e-12)
    # every column is what the physical rule computes from the pose's own geometry
    ev = rule_of(inst).evaluate(inst.cameras(range(inst.n_poses)))
    assert (ev.seen != inst.visibility).nnz == 0
    src = inst.meta["source"]
    assert src["kind"] == "scene" and len(src["sha256"]) == 64 and len(src["mesh_sha256"]) == 64
    again = cpo.instance(scene=scene_file)
    assert again.meta["cache_key"] == inst.meta["cache_key"]


def test_a_scene_is_solved_with_its_own_model_and_scored_densely(scene_file):
    from cpo.analysis.scene_eval import evaluate_dense

    inst = cpo.instance(scene=scene_file)
    r = cpo.solve(inst, method="local-search")
    assert r.params["n"] == 3 and r.verified and len(r.cameras) == 3
    assert r.objective == pytest.approx(
        objective(inst.visibility, inst.weights, [c.pose_id for c in r.cameras], (0, 1))
    )
    d3 = evaluate_dense(inst, r.cameras)
    d2 = evaluate_dense(inst, r.cameras[:2])
    assert d3["n_points"] > inst.n_points and d3["quality"] == "seen by >= 2"
    assert d3["seen_2_pct"] >= d2["seen_2_pct"] and d3["seen_1_pct"] >= d3["seen_2_pct"] > 0
    exact = cpo.solve(inst, method="highs")
    assert exact.objective >= r.objective - 1e-9 and exact.status in ("optimal", "time-limit")


def test_the_cli_builds_and_solves_a_scene(scene_file, tmp_path, capsys):
    from cpo.cli import main

    out = tmp_path / "r.json"
    rc = main(["solve", "--scene", str(scene_file), "--method", "greedy-lazy", "--json", str(out), "--no-scene"])
    assert rc == 0
    res = json.loads(out.read_text())
    assert res["params"]["n"] == 3 and res["model"] == "k-coverage"
    assert res["params"]["view_values"] == [0.0, 1.0]
    # the user sees the objective (seen by >= 2) beside the coverage, and the dense evaluation
    text = capsys.readouterr().out
    inst = cpo.instance(scene=scene_file)
    share = 100 * res["objective"] / float(inst.weights.sum())
    assert f"objective, seen by >= 2: {share:.2f} % of the point weight; seen by >= 1: " in text
    dense = res["extra"]["dense_evaluation"]
    from cpo.analysis.scene_eval import evaluate_dense

    again = evaluate_dense(inst, cpo.load_result(out).cameras)
    assert dense == again and dense["spacing_m"] == 0.25 and dense["n_points"] > inst.n_points
    assert (
        f"dense evaluation ({dense['n_points']:,} samples at 0.25 m): seen by >= 2 {dense['value_pct']:.2f} %" in text
    )
    assert main(["solve", "--scene", str(scene_file), "--method", "greedy-lazy", "--json", str(out), "--no-dense"]) == 0
    assert "dense_evaluation" not in json.loads(out.read_text())["extra"]


@pytest.mark.parametrize(
    "edit, message",
    [
        (("[orientations]", "[orientations]\nbogus = 1"), "unknown parameter"),
        (('mesh = "room.ply"', 'mesh = "nowhere.ply"'), "does not exist"),
        (("spacing_m = 0.5", "spacing_m = -1.0"), "spacing_m must be > 0"),
        (('kind = "patch"', 'kind = "blob"'), "mount region kind"),
        (('quality = "at-least:2"', 'quality = "most"'), "quality"),
        (('mesh = "room.ply"', "mesh = 123"), "mesh must be a file name"),
        (("spacing_m = 0.5", "spacing_m = nan"), "spacing_m: expected a finite number"),
        (("seed = 4", "seed = -4"), "seed must be a whole number >= 0"),
        (("n_cameras = 3", "n_cameras = true"), "n_cameras: expected int, got True"),
        (('quality = "at-least:2"', 'quality = "at-least:1000000000"'), "at_least needs 1 <= k <= 10,000"),
        (("seed = 4", "seed = 4\nmax_pairs = -5"), "max_pairs must be a whole number >= 1"),
        (("evaluation_spacing_m = 0.25", "evaluation_spacing_m = inf"), "evaluation_spacing_m: expected a finite"),
    ],
)
def test_bad_scene_files_are_refused_clearly(scene_file, edit, message):
    scene_file.write_text(SCENE_TOML.replace(*edit))
    with pytest.raises(InputError, match=message):
        cpo.instance(scene=scene_file)


def test_the_builtin_scenes_are_built_from_primitives():
    from cpo.generators.scene import scene_instance
    from cpo.generators.scenes import crane_mesh, crane_spec, room_spec

    spec = room_spec()
    assert spec.mounts[0].count == 40_000 and spec.n_cameras == 25 and spec.quality == "at-least:2"
    small = dataclasses.replace(spec, mounts=(dataclasses.replace(spec.mounts[0], count=200),))
    inst = scene_instance(small)
    assert inst.meta["counts"]["n_poses"] == 200 and 6_000 < inst.n_points < 8_000
    z = inst.column("poses", "z")
    assert np.allclose(z, 2.95)
    crane = crane_spec()
    assert sum(1 for r in crane.mounts) == 2 and crane.orientations.per_mount == 15
    aisles = [b for b in crane.aoi if b.name.startswith("aisle")]
    assert len(aisles) == 3 and sum(b.count for b in aisles) == 16_000 and all(b.spacing_m is None for b in aisles)
    mesh = crane_mesh()
    assert mesh.bounds[1][2] == pytest.approx(15.0)  # the beams' top


def _small_office(viewpoints=300, spacing=1.0):
    from cpo.generators.scenes import office_spec

    spec = office_spec()
    return dataclasses.replace(
        spec,
        mounts=(dataclasses.replace(spec.mounts[0], count=viewpoints),),
        aoi=(dataclasses.replace(spec.aoi[0], spacing_m=spacing),),
        evaluation_spacing_m=0.5,
    )


def test_the_paper_scale_office():
    from cpo.analysis.scene_eval import scene_lines
    from cpo.generators.scene import scene_instance
    from cpo.generators.scenes import office_boxes, office_spec

    boxes = office_boxes()
    lo, hi = np.array([b[0] for b in boxes]), np.array([b[1] for b in boxes])
    assert np.all(hi > lo)
    overlap = np.all(np.minimum(hi[:, None], hi[None]) - np.maximum(lo[:, None], lo[None]) > 1e-9, axis=2)
    np.fill_diagonal(overlap, False)
    assert not overlap.any()  # touching solids only: "inside a solid" is well defined
    ten, forty = office_spec(), office_spec(40_000)
    assert ten.mounts[0].count == 10_000 and forty.mounts[0].count == 40_000
    assert ten.camera.far_m >= 40 * 2**0.5 and ten.evaluation_spacing_m == 0.1 and ten.n_cameras == 25
    text = "\n".join(scene_lines(ten))
    assert "1,600 m2 of floor" in text and "range 0.1-60 m" in text and "read as 90 deg horizontal" in text
    inst = scene_instance(_small_office())
    c = inst.meta["counts"]
    # ceiling mounts inside walls, lintels and pillars are dropped and counted
    assert c["n_mounts_sampled"] == 300 and 0 < c["n_mounts_in_solids"] < 30
    assert c["n_positions"] == 300 - c["n_mounts_in_solids"]
    caster = rule_of(inst).caster
    pos = np.stack([inst.column("positions", a) for a in "xyz"], axis=1)
    assert not caster.inside(pos).any()
    walls = np.array([[b[0], b[1]] for b in boxes if b[1][2] - b[0][2] >= 2.9 and b[0][2] == 0.0])
    assert len(walls) > 40  # partitioned: walls and pillars standing floor to ceiling
    assert c["n_pairs_occluded"] > c["nnz"]  # the walls hide most of what is in view


def test_the_office_as_a_user_mesh_in_mm_with_y_up(tmp_path):
    from cpo.generators.scenes import office_mesh
    from cpo.generators.up_axis import rotation

    mesh = office_mesh()
    mesh.export(tmp_path / "office.ply")
    copy = mesh.copy()
    copy.vertices = (np.asarray(mesh.vertices) @ rotation("y")) * 1000.0
    copy.export(tmp_path / "office_mm.ply")
    spec = dataclasses.asdict(_small_office(150, 1.5))
    spec = {k: v for k, v in spec.items() if k not in ("builtin", "name")}
    for name, file in (("office", "office.ply"), ("office_mm", "office_mm.ply")):
        (tmp_path / f"{name}.json").write_text(json.dumps({**spec, "name": "office", "mesh": file}))
    original = cpo.instance(scene=tmp_path / "office.json")
    converted = cpo.instance(scene=tmp_path / "office_mm.json", unit="mm", up="y")
    assert original.meta["counts"]["n_mounts_in_solids"] > 0
    assert converted.meta["counts"] == original.meta["counts"]
    assert (converted.visibility != original.visibility).nnz == 0
    for col in ("x", "y", "z", "dx", "dy", "dz"):
        assert np.allclose(converted.column("poses", col), original.column("poses", col), atol=1e-6)


def test_the_dense_evaluation_is_blocked_and_the_same(scene_file):
    inst = cpo.instance(scene=scene_file)
    r = cpo.solve(inst, method="greedy-lazy")
    pts = np.stack([inst.column("points", a) for a in "xyz"], axis=1)
    rule = rule_of(inst)
    whole = rule.evaluate(r.cameras).views
    for block in (1, 7, 10_000_000):  # one point per block, a few, everything at once
        assert np.array_equal(rule.view_counts(r.cameras, pts, pairs_per_block=block), whole)


def test_the_visibility_memory_is_refused_from_a_sample_before_the_pass(monkeypatch):
    from cpo.generators import field_of_view, scene

    counted = []
    real = scene.count_all_in_view

    def spy(positions, *rest):
        counted.append(len(positions))
        return real(positions, *rest)

    monkeypatch.setattr(scene, "count_all_in_view", spy)
    monkeypatch.setattr(scene, "ESTIMATE_ABOVE", 0)
    monkeypatch.setenv("CPO_MAX_MEMORY", "10M")  # the samples fit, the pairs do not
    with pytest.raises(cpo.ResourceError, match="estimated from a sample") as e:
        scene.scene_instance(_small_office(400, 0.8))
    assert "visible pairs" in str(e.value) and "--max-memory" in str(e.value)
    assert counted and max(counted) <= scene.ESTIMATE_POSES  # only the sample was counted
    assert field_of_view.count_all_in_view is real


def test_a_pass_above_max_pairs_says_how_to_raise_it_and_what_it_costs():
    from cpo.generators.scene import scene_instance

    spec = dataclasses.replace(_small_office(), max_pairs=1000)
    with pytest.raises(InputError, match=r"-s max_pairs=\d+") as e:
        scene_instance(spec)
    msg = str(e.value)
    assert "max_pairs = " in msg and " s on this machine" in msg and "of memory" in msg


def test_max_pairs_is_raised_as_the_message_says(scene_file, capsys):
    from cpo.cli import main

    scene_file.write_text(SCENE_TOML.replace("seed = 4", "seed = 4\nmax_pairs = 1000"))
    with pytest.raises(InputError, match=r"-s max_pairs=(\d+)") as e:
        cpo.instance(scene=scene_file)
    needed = re.search(r"-s max_pairs=(\d+)", str(e.value)).group(1)
    assert main(["instance", "--scene", str(scene_file), "-s", f"max_pairs={needed}"]) == 0
    assert "n_poses=124" in capsys.readouterr().out


def test_the_estimate_of_the_visibility_pass_is_close():
    from cpo.generators.scene import estimate_visibility, scene_instance

    spec = _small_office(400, 0.8)
    inst = scene_instance(spec)
    c = inst.meta["counts"]
    P = inst.n_poses
    pos = np.stack([inst.column("poses", a) for a in "xyz"], axis=1)
    frames = [np.stack([inst.column("poses", f"{k}{a}") for a in "xyz"], axis=1) for k in ("d", "r", "u")]
    pts = np.stack([inst.column("points", a) for a in "xyz"], axis=1)
    est = estimate_visibility(pos, *frames, pts, spec.camera, rule_of(inst).caster)
    assert est["pairs"] == P * inst.n_points
    assert abs(est["pairs_in_view"] - c["n_pairs_in_view"]) < 0.1 * c["n_pairs_in_view"]
    assert abs(est["visible_pairs"] - c["nnz"]) < 0.2 * c["nnz"]


def test_swap_search_stops_when_it_reaches_the_bound():
    A = sp.csc_matrix(np.array([[1, 0, 1], [0, 1, 1], [1, 1, 0]], bool))
    w = np.ones(3)
    sel, st = swap_local_search(A, w, [0, 1], ceiling=3.0)
    assert st["stopped"] == "reached the bound" and st["rounds"] == 0 and sorted(sel) == [0, 1]
    sel, st = swap_local_search(A, w, [0, 1])
    assert st["stopped"] == "local optimum" and st["rounds"] == 1
    inst = cpo.Instance.from_matrix(A, weights=w)
    r = cpo.solve(inst, cpo.MaxCoverage(n=2, one_per_position=False), "local-search")
    assert r.extra["stats"]["stopped"] == "reached the bound" and r.status == "optimal"


@pytest.mark.parametrize("marginals", [None, (0.0, 1.0), (0.5, 0.3, 0.2), (0.2, 0.8)])
def test_the_lagrangian_bound_is_valid_and_at_least_the_lp(marginals):
    from cpo.models.specs import KCoverage, MaxCoverage
    from cpo.solvers.bounds import lagrangian_bound, lp_relaxation

    for seed in range(3):
        inst = _random_instance(seed, J=50, P=10)
        A, w = inst.visibility, inst.weights
        m = (1.0,) if marginals is None else marginals
        best = _brute_force(inst, 3, m)
        bound, stats = lagrangian_bound(A, w, marginals, 3, [0, 1, 2])
        assert bound >= best - 1e-9 and stats["iterations"] >= 1
        assert stats["majorant"] == (not Quality(m).submodular)
        if Quality(m).submodular:  # the LP dual: never below the LP relaxation
            if marginals is None:
                spec = MaxCoverage(n=3, one_per_position=False)
            else:
                spec = KCoverage(n=3, one_per_position=False, view_values=tuple(np.cumsum(m)))
            assert bound >= lp_relaxation(inst, spec) - 1e-6


def test_an_exact_k_coverage_solve_records_the_lagrangian_bound():
    inst = _random_instance(9, J=60, P=12)
    q = random_decreasing(3, 3)
    r = cpo.solve(inst, cpo.KCoverage(n=3, view_values=q.values, one_per_position=False), "highs")
    assert r.status == "optimal" and r.timings_s["lagrangian_bound"] >= 0 and r.extra["quality"]["submodular"]
    assert r.objective == pytest.approx(_brute_force(inst, 3, q.marginals))


def test_the_designer_model_works_on_a_scene(scene_file):
    inst = cpo.instance(scene=scene_file)
    d = cpo.Design(inst)
    i = d.add((3.0, 0.5, 2.95))
    d.turn(i, yaw=90.0, pitch=40.0)  # looking along +y, 40 deg down
    r = d.to_result()
    assert r.verified and r.objective > 0
    assert d.stats()["seen_1"] + d.stats()["seen_2plus"] > 0
    # a solved design opens in the designer with the same cameras and the same coverage
    # (scene poses used to open as yaw 0, pitch 30 everywhere: no yaw_offset_deg column)
    solved = cpo.solve(inst, method="local-search")
    d.load(solved)
    views = np.stack([np.asarray(d.camera(c).view) for c in d.cameras])
    assert np.allclose(views, [c.view for c in solved.cameras], atol=1e-9)
    assert d.stats()["coverage_pct"] == pytest.approx(solved.coverage_pct, abs=1e-9)
    assert d.stats()["k_coverage"] == pytest.approx(solved.objective)  # by the scene's own quality
    # optimizing in the designer solves the scene's model, from the design
    r = d.optimize("local-search", n=3)
    assert r.model == "k-coverage" and r.verified
    assert d.stats()["k_coverage"] == pytest.approx(r.objective) and len(d.cameras) == 3


def test_a_huge_scene_sampling_is_refused_before_allocation(scene_file, monkeypatch):
    monkeypatch.setenv("CPO_MAX_MEMORY", "200M")
    scene_file.write_text(SCENE_TOML.replace("spacing_m = 0.5", "spacing_m = 0.001"))
    with pytest.raises(cpo.ResourceError, match="area-of-interest sampling of scene 'room'"):
        cpo.instance(scene=scene_file)


def test_a_scene_mesh_in_mm_with_y_up_is_read_with_unit_and_up(tmp_path, scene_file):
    from cpo.generators.up_axis import rotation

    room = trimesh.load(tmp_path / "room.ply", process=False)
    copy = room.copy()
    copy.vertices = (np.asarray(room.vertices) @ rotation("y")) * 1000.0  # z-up metres -> y-up millimetres
    copy.export(tmp_path / "room_mm.ply")
    f = tmp_path / "room_mm.toml"
    f.write_text(SCENE_TOML.replace('mesh = "room.ply"', 'mesh = "room_mm.ply"'))
    original = cpo.instance(scene=scene_file)
    converted = cpo.instance(scene=f, unit="mm", up="y")
    assert converted.n_poses == original.n_poses and (converted.visibility != original.visibility).nnz == 0
    with pytest.raises(InputError, match="no area-of-interest sample lies in free space"):
        cpo.instance(scene=f)  # read as metres with z up, the room is a 6 km tall slab: not the scene
    with pytest.raises(InputError, match="built-in scene 'office' is in metres with z up"):
        cpo.instance("bogaerts-office", unit="mm")
