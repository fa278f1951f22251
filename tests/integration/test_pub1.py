"""The Pub1 variant built by the Pub1 code's rules (spec section 13): the counts the rules fix
exactly on the bulldozer, the nine orientations with their identical-copy rule, the
Bernoulli draws, the filters that are not there, and the Pub1 greedy's scan order."""

import numpy as np
import pytest
import scipy.sparse as sp

import cpo
from cpo.generators.orientations import Pub1CodeNine
from cpo.generators.pub1 import Pub1Params, pub1_draws, pub1_from_grid, pub1_world, qt_normalized
from cpo.generators.rules import rule_of
from cpo.solvers.greedy import greedy_thesis


@pytest.fixture(scope="module")
def bulldozer_binvox(data_file):
    from cpo.generators.voxel_io import read_voxels

    return read_voxels(data_file("voxels/bulldoser_32.binvox")).occupancy


def test_the_bulldozer_counts_the_rules_fix(bulldozer_binvox):
    w = pub1_world(bulldozer_binvox)
    assert w.centre == (50, 6, 51)  # objectCenter: y = (max_y - min_y) // 2
    assert w.n_boundary_entries - w.n_erased_vertical == len(w.entries) == 5453
    assert len(np.unique(w.entries, axis=0)) == 1052  # duplicates: one entry per visit
    assert len(w.background) == 77098
    assert w.normals.dtype == np.float32
    assert np.allclose(np.linalg.norm(w.normals.astype(np.float64), axis=1), 1.0, atol=1e-6)
    assert not ((w.normals[:, 0] == 0) & (w.normals[:, 2] == 0)).any()  # (0, +-1, 0) erased
    nine = Pub1CodeNine().all(w.normals)
    same = lambda block: np.abs(nine[block] - nine[0][None]).max(axis=(0, 2)) == 0  # noqa: E731
    copies = same(slice(1, 5)) | same(slice(5, 9))
    assert copies.sum() == 150
    # the copies are the normals facing -x or -z exactly (rotated about themselves)
    n = w.normals[copies]
    axis_x = (n[:, 0] == -1) & (n[:, 1] == 0) & (n[:, 2] == 0)
    axis_z = (n[:, 2] == -1) & (n[:, 0] == 0) & (n[:, 1] == 0)
    assert (axis_x | axis_z).all()
    # background: free voxels (not vehicle, not shell) strictly within 43 of the centre
    b = w.background
    assert (w.density[b[:, 0], b[:, 1], b[:, 2]] == 0).all()
    d = np.linalg.norm(b - np.array(w.centre), axis=1)
    assert d.max() < 43 and b[:, 1].min() == w.y_min and b[:, 1].max() == w.y_max


def test_nine_orientations_follow_the_codes_axes_and_angles():
    o = Pub1CodeNine()
    n = np.array([[0.6, 0.0, 0.8], [1.0, 0.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.6, -0.8]], np.float32)
    a1, a2 = o.axes(n)
    assert a1.tolist() == [1, 2, 1, 1] and a2.tolist() == [2, 3, 3, 3]
    nine = o.all(n)
    assert nine.shape == (9, 4, 3)
    # +x: rotations about y then z by -51.5, -25.75, 25.75, 51.5 degrees, Qt's v M (by -angle)
    beta = np.radians([-51.5, -25.75, 25.75, 51.5])
    assert np.allclose(nine[1:5, 1], np.stack([np.cos(beta), 0 * beta, np.sin(beta)], axis=1), atol=1e-6)
    assert np.allclose(nine[5:9, 1], np.stack([np.cos(beta), -np.sin(beta), 0 * beta], axis=1), atol=1e-6)
    assert (nine[1:5, 2] == nine[0, 2]).all()  # -x rotated about x: four identical copies
    assert np.allclose(np.linalg.norm(nine, axis=2), 1.0, atol=1e-6)


def test_qt_normalize_semantics():
    v = np.array([[0, 0, 0], [3, 0, 4], [1, 0, 0]], np.float32)
    out = qt_normalized(v)
    assert out.tolist() == [[0, 0, 0], [0.6000000238418579, 0.0, 0.800000011920929], [1, 0, 0]]


def test_draws_are_bernoulli_from_an_explicit_seed(bulldozer_binvox):
    w = pub1_world(bulldozer_binvox)
    e0, p0 = pub1_draws(w, Pub1Params(seed=0))
    e0b, p0b = pub1_draws(w, Pub1Params(seed=0))
    e1, _ = pub1_draws(w, Pub1Params(seed=1))
    assert (e0 == e0b).all() and (p0 == p0b).all() and (e0 != e1).any()
    counts = [pub1_draws(w, Pub1Params(seed=s))[0].sum() for s in range(20)]
    assert 230 <= np.mean(counts) <= 315  # 5 % of 5,453 = 272.7
    # shared stream (the code's same-millisecond reseeding): a kept point's draw keeps its entry
    assert e0[p0[: len(e0)]].all()
    ei, pi = pub1_draws(w, Pub1Params(seed=0, streams="independent"))
    assert not ei[pi[: len(ei)]].all()


def test_instance_has_no_filters_and_duplicated_positions(bulldozer_binvox):
    inst = pub1_from_grid(bulldozer_binvox, Pub1Params(seed=0))
    c = inst.meta["counts"]
    assert c["n_points"] == inst.n_points and 650 <= c["n_points"] <= 900  # 1 % of 77,098
    assert c["n_candidate_poses"] == 9 * c["n_positions"] == inst.n_poses  # no pose dropped
    assert c["rejected_self"] == 0 and c["rejected_coverage"] == 0
    assert inst.meta["rule"]["self_limit"] is None and inst.meta["rule"]["cov_min"] == 0
    assert c["n_kept_unique_voxels"] < c["n_kept_entries"]  # a voxel drawn twice: two positions
    # every kept pose is re-evaluated from its geometry with the rule: the matrix's columns
    ev = rule_of(inst).evaluate(inst.cameras(np.arange(0, inst.n_poses, 97)))
    assert ev.valid.all()


def test_the_pub1_greedy_scans_position_major():
    # two positions x two orientations, pose ids orientation-major: (k=0: p0, p1), (k=1: p0, p1)
    A = sp.csc_matrix(np.array([[1, 1, 0, 0], [0, 0, 1, 1]], dtype=float))
    w = np.ones(2)
    pos = np.array([0, 1, 0, 1])
    orient = np.array([0, 0, 1, 1])
    assert greedy_thesis(A, w, 1, pos) == [0]  # first in pose id order
    # the pick removes its whole position: pose 2 (p0, k1) would add point 1 but is gone
    assert greedy_thesis(A, w, 2, pos, order=np.lexsort((orient, pos))) == [0, 3]
    A2 = sp.csc_matrix(np.array([[0, 1, 1, 0], [0, 0, 0, 1]], dtype=float))
    assert greedy_thesis(A2, w, 1, pos, order=np.lexsort((orient, pos))) == [2]  # p0 before p1
    assert greedy_thesis(A2, w, 1, pos) == [1]


def test_pub1_bulldozer_solves_near_the_published_values(data_file):
    data_file("voxels/bulldoser_32.binvox")
    inst = cpo.instance("pub1-bulldozer", seed=0)
    g = cpo.solve(inst, n=5, method="greedy-position", progress=False)
    best = cpo.solve(inst, n=5, method="highs", progress=False)
    assert g.verified and best.verified and best.status == cpo.Status.OPTIMAL
    assert g.objective <= best.objective
    assert 94.0 <= best.coverage_pct < 100.0  # published proven optimum 97.61 %; 100 % without the rules


def test_pub1_tables_show_the_range_over_seeds(tmp_path):
    import csv

    from cpo.analysis.tables import _pub1_tables

    # published values (Pub1, APIT 2020, Tables 1, 2 and 4) that the rows below are checked against
    cols = ("table", "vehicle", "method", "n_cameras", "coverage_pct", "time_s", "note")
    published = [
        dict(zip(cols, r, strict=True))
        for r in (
            ("1", "bulldozer", "BIP single-objective", "5", "95.60", "4635", "gap<=5%"),
            ("2", "bulldozer", "greedy", "5", "91.43", "3", ""),
            ("2", "excavator", "greedy", "5", "85.70", "2", ""),
            ("4", "bulldozer", "BIP single-objective (gap 0)", "5", "97.61", "5554", "proven optimal"),
        )
    ]

    def run(cov, status="feasible"):
        return {"best": cov, "time": 1.0, "row": {"selected": [1, 2, 3, 4, 5], "status": status}}

    idx = {
        ("pub1-bulldozer@seed=0", "greedy-position"): run(90.0),
        ("pub1-bulldozer@seed=1", "greedy-position"): run(92.0),
        ("pub1-excavator@seed=0", "greedy-position"): run(88.0),
        ("pub1-bulldozer@seed=0", "highs"): run(97.0, "optimal"),
    }
    csv_path, _ = _pub1_tables(idx, tmp_path, published)
    with open(csv_path) as fh:
        rows = {(r["table"], r["vehicle"], r["method"]): r for r in csv.DictReader(fh)}
    g = rows["2", "bulldozer", "greedy"]
    assert (g["seeds"], g["cpo % mean"], g["cpo % min"], g["cpo % max"]) == ("2", "91.00", "90.00", "92.00")
    assert g["thesis in range"] == "yes"  # published 91.43
    e = rows["2", "excavator", "greedy"]
    assert e["thesis in range"] == "no: 2.30 below the min"  # published 85.70
    p = rows["4", "bulldozer", "BIP single-objective (gap 0)"]
    assert p["cpo method"] == "highs" and p["cpo proven"] == "1/1" and p["thesis in range"].startswith("no")
    assert rows["1", "bulldozer", "BIP single-objective"]["seeds"] == "0"
    assert "seed range" in g["note"] and "z-up" not in g["note"]  # the per-vehicle note beside the numbers


def test_pub1_tables_keep_a_preset_apart_and_say_why_a_row_differs(tmp_path):
    import csv

    from cpo.analysis.tables import _pub1_tables

    cols = ("table", "vehicle", "method", "n_cameras", "coverage_pct", "time_s", "note")
    published = [dict(zip(cols, ("2", "mining-truck", "greedy", "5", "83.34", "3", ""), strict=True))]

    def run(cov):
        return {"best": cov, "time": 1.0, "row": {"selected": [1, 2, 3, 4, 5], "status": "feasible"}}

    idx = {
        ("pub1-mining-truck@seed=0", "greedy-position"): run(89.0),
        ("pub1-mining-truck@seed=1", "greedy-position"): run(91.0),
        ("pub1-mining-truck@preset=pub1-radius-48,seed=0", "greedy-position"): run(82.0),
        ("pub1-mining-truck@preset=pub1-radius-48,seed=1", "greedy-position"): run(84.0),
    }
    csv_path, _ = _pub1_tables(idx, tmp_path, published)
    with open(csv_path) as fh:
        rows = {r["cpo preset"]: r for r in csv.DictReader(fh)}
    assert set(rows) == {"", "pub1-radius-48"}  # never mixed into one mean
    assert (rows[""]["cpo % mean"], rows[""]["thesis in range"]) == ("90.00", "no: 5.66 below the min")
    assert (rows["pub1-radius-48"]["cpo % mean"], rows["pub1-radius-48"]["thesis in range"]) == ("83.00", "yes")
    assert "pub1-radius-48" in rows[""]["note"] and "Tables 1 and 2 were not run in one setting" in rows[""]["note"]
    assert rows["pub1-radius-48"]["note"].startswith("preset pub1-radius-48: Pub1 models, a sensitivity variant")


def test_a_method_seed_on_a_sampled_instance_is_refused_unless_the_method_is_random(data_file):
    """--seed is the method's seed; on a Pub1 instance, whose randomness is its sampling, a
    deterministic method with a seed would give copies of one sample: refused, naming -s seed=."""
    data_file("voxels/bulldoser_32.binvox")
    inst = cpo.instance("pub1-bulldozer", seed=0)
    assert inst.sampling_seed == 0 and cpo.instance("car-S", profile="thesis").sampling_seed is None
    with pytest.raises(cpo.InputError, match=r"-s seed=3 .*sample_seeds"):
        cpo.solve(inst, n=5, method="greedy-position", seed=3, progress=False)
    with pytest.raises(cpo.InputError, match="multires does not depend on it"):
        cpo.solve(inst, n=5, method="multires:greedy", seed=3, progress=False)
    r = cpo.solve(inst, n=5, method="ils", seed=3, restarts=3, progress=False)  # a random method: both seeds kept
    assert r.verified and r.seed == 3 and r.provenance["sampling_seed"] == 0
    from cpo.cli.report import result_summary

    assert "seeds: the method's 3 (--seed), the instance's sampling 0 (-s seed=)" in result_summary(inst, r)
    assert cpo.solve(inst, n=5, method="greedy-position", progress=False).provenance["sampling_seed"] == 0


def test_the_radius_preset_changes_only_the_sphere(data_file):
    data_file("voxels/Mining_Truck.binvox")
    plain = cpo.instance("pub1-mining-truck", seed=0)
    wide = cpo.instance("pub1-mining-truck", seed=0, preset="pub1-radius-48")
    assert wide.meta["preset"] == "pub1-radius-48" and wide.meta["params"]["sphere_radius"] == 48.0
    assert plain.meta["params"]["sphere_radius"] == 43.0
    assert wide.meta["counts"]["n_background"] > plain.meta["counts"]["n_background"]
    assert wide.meta["counts"]["n_kept_entries"] == plain.meta["counts"]["n_kept_entries"]  # same mounts


def test_a_solver_stopped_at_its_gap_never_reports_less_than_its_start(data_file):
    """HiGHS stopped at a 6 % gap held an incumbent (605) below the bi-objective's stage-1
    selection it was started from (611): the Result must be the better of the two."""
    data_file("voxels/Wheel_Tractor_Scraper.binvox")
    inst = cpo.instance("pub1-tractor-scraper", seed=0)
    r = cpo.solve(inst, cpo.Biobjective(p=0.95), method="highs", gap=0.06, progress=False)
    assert r.verified and r.coverage_pct >= r.extra["stage1"]["coverage_pct"] - 1e-9 >= 95.0
