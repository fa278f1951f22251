"""Honest results: provenance in every Result, presets, input guards, whole-command time
limits, progress, Ctrl-C, and solver logs that cannot block."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import trimesh
from toys import ChecksDeadline

import cpo
from cpo.cli import main
from cpo.solvers.plan import execute, plan
from cpo.solvers.result import Status

CPO = [sys.executable, "-m", "cpo.cli"]


def test_results_record_what_produced_them(car_s):
    r = cpo.solve(car_s, n=5)
    p = r.provenance
    assert p["profile"] == "thesis" and p["variant"] == "simulated"
    assert p["params_digest"] == car_s.meta["cache_key"] and p["counts"]["n_poses"] == car_s.n_poses
    assert p["rule"]["kind"] == "thesis-pyramid" and p["cpo_version"] == cpo.__version__
    assert "git_revision" in p and p["generator_version"]
    d = json.loads(r.to_json())
    assert d["provenance"]["params_digest"] == p["params_digest"] and d["cameras"][0]["position"]


@pytest.mark.thesis_data
def test_two_builds_of_one_name_are_told_apart(bulldozer_32):
    """The defaults and the settings of the thesis's published matrix (a preset) give 314 and
    303 on bulldozer-32; their Results say which build they come from."""
    g = cpo.instance("bulldozer-32", preset="thesis-gmatrix-95")
    assert abs(g.n_poses - 2344) <= 10
    assert g.meta["folder"] != bulldozer_32.meta["folder"] and g.meta["preset"] == "thesis-gmatrix-95"
    a, b = cpo.solve(bulldozer_32, n=5), cpo.solve(g, n=5)
    assert (a.objective, b.objective) == (314, 303) and a.status == b.status == Status.OPTIMAL
    assert a.provenance["params_digest"] != b.provenance["params_digest"]
    assert b.provenance["preset"] == "thesis-gmatrix-95" and b.provenance["source"]["sha256"]


def _box_mesh(path: Path, extents) -> Path:
    trimesh.creation.box(extents=extents).export(path)
    return path


def test_implausible_extents_are_refused_before_any_work(tmp_path, capsys):
    crane = _box_mesh(tmp_path / "crane.obj", (743.0, 153.0, 150.0))  # a crane in centimetres
    assert main(["instance", "--mesh", str(crane), "--up", "z", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "743 x 153 x 150" in err and "-s length=" in err and "-s unit=cm" in err
    assert not any((tmp_path / "o").rglob("*.parquet"))  # refused before any work: nothing was built
    assert (
        main(
            [
                "instance",
                "--mesh",
                str(crane),
                "--up",
                "z",
                "--unit",
                "cm",
                "--spacing",
                "0.5",
                "--out",
                str(tmp_path / "o"),
                "--json",
            ]
        )
        == 0
    )
    info = json.loads(capsys.readouterr().out)
    assert info["counts"]["n_poses"] > 0
    ext = info["provenance"]["counts"]
    assert ext["n_positions"] > 0


def test_memory_estimates_refuse_blown_up_builds(tmp_path, capsys):
    van = _box_mesh(tmp_path / "van.stl", (4.0, 1.8, 2.0))
    rc = main(
        ["instance", "--mesh", str(van), "--up", "z", "--set", "mounts.spacing_m=0.001", "--out", str(tmp_path / "o")]
    )
    err = capsys.readouterr().err
    assert rc == 2 and "of memory" in err and "voxel grid" in err and "--max-memory" in err
    assert not any((tmp_path / "o").rglob("*.parquet"))  # refused before any work: nothing was built
    rc = main(
        [
            "instance",
            "--mesh",
            str(van),
            "--up",
            "z",
            "--spacing",
            "0.5",
            "--max-memory",
            "1M",
            "--out",
            str(tmp_path / "o"),
        ]
    )
    assert rc == 2 and "more than the allowed 1.0 MiB" in capsys.readouterr().err
    os.environ.pop("CPO_MAX_MEMORY", None)


def test_a_huge_binvox_grid_is_refused_before_allocation(tmp_path):
    from cpo.generators.voxel_io import read_voxels

    f = tmp_path / "huge.binvox"  # 4096^3 voxels described in a few bytes of run-length code
    f.write_bytes(b"#binvox 1\ndim 4096 4096 4096\ntranslate 0 0 0\nscale 1\ndata\n" + bytes([0, 255]) * 300000)
    with pytest.raises(cpo.ResourceError, match="4096 x 4096 x 4096"):
        read_voxels(f)


def test_a_kept_ground_plane_is_reported(tmp_path):
    from cpo.generators.mesh_io import load_mesh, normalize_mesh

    body = trimesh.creation.box(extents=(4.0, 2.0, 1.5))
    body.apply_translation((0, 0, 0.75))
    ground = trimesh.Trimesh([[-20, -20, 0], [20, -20, 0], [20, 20, 0], [-20, 20, 0]], [[0, 1, 2], [0, 2, 3]])
    f = tmp_path / "car.stl"
    trimesh.util.concatenate([body, ground]).export(f)
    _, rep = normalize_mesh(load_mesh(f), up_axis="z", remove_ground="no")
    assert any("dominates its extents" in n for n in rep.notes)
    m, rep = normalize_mesh(load_mesh(f), up_axis="z", remove_ground="auto")
    assert rep.removed_ground_faces >= 2 and max(m.extents[:2]) < 5


@pytest.mark.timing
@pytest.mark.thesis_data
def test_the_time_limit_covers_the_whole_command(tmp_path, data_file):
    """End to end, on the real clock: the command ends soon after its limit (the margins hold
    with the machine at a quarter of its speed: two CPU hogs beside the suite's workers)."""
    args = [
        "solve",
        "bulldozer-64",
        "--n",
        "10",
        "--time-limit",
        "6",
        "--gap",
        "0",
        "--out",
        str(tmp_path),
        "--json",
        str(tmp_path / "r.json"),
        "--no-scene",
    ]
    data_file("voxels/bulldoser_64.vtk")
    subprocess.run([*CPO, "instance", "bulldozer-64"], check=True, capture_output=True)  # built beforehand
    t = time.perf_counter()
    p = subprocess.run([*CPO, *args], capture_output=True, text=True, timeout=120)
    wall = time.perf_counter() - t
    assert p.returncode == 0, p.stderr
    r = json.loads((tmp_path / "r.json").read_text())
    # the Result's time counts from the process's start; past the interpreter's own start-up
    # (seconds on a loaded machine) the command ends soon after its limit
    assert r["time_s"] - r["timings_s"]["start-up"] <= 6 * 2, r["timings_s"]
    assert wall < 6 + 30, wall  # interpreter start and imports included
    assert r["status"] == "time-limit" and r["bound"] is not None and r["bound"] >= r["objective"] and r["bound_source"]


@pytest.mark.parametrize("method", ["multires:highs", "multires:greedy", "lh-rpso", "ils", "local-search", "refine"])
def test_methods_stop_at_the_deadline_and_say_so(method):
    # car-H: no method's third look at the deadline comes after a solution the LP proves optimal
    inst = cpo.instance("car-S") if method == "refine" else cpo.instance("car-H", profile="thesis")
    model = cpo.MaxCoverage(n=5, continuous=method == "refine")
    r = execute(plan(model, method), inst, ChecksDeadline(3))
    assert r.verified and r.has_solution and len(r.cameras) == 5
    assert r.status == Status.TIME_LIMIT and r.extra["time_limit_cut"], (r.status, r.extra.get("time_limit_cut"))


def test_n_is_checked_before_anything_is_built(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("CPO_INSTANCE_DIR", str(tmp_path / "inst"))
    assert main(["solve", "car-L", "--profile", "thesis", "--n", "0", "--out", str(tmp_path)]) == 2
    assert "number of cameras" in capsys.readouterr().err
    assert not (tmp_path / "inst").exists()


def test_solve_accepts_built_names_and_folders(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("CPO_INSTANCE_DIR", str(tmp_path / "inst"))
    crane = _box_mesh(tmp_path / "crane.obj", (6.0, 2.0, 3.0))
    assert main(["instance", "--mesh", str(crane), "--up", "z", "--spacing", "0.5", "--name", "crane"]) == 0
    capsys.readouterr()
    # a cheap method: the test is about naming the instance (HiGHS needs 17 s to prove n = 2 on a box)
    fast = ["--solver", "greedy-lazy", "--no-scene", "--no-picture"]
    assert main(["solve", "crane", "--n", "2", "--out", str(tmp_path / "r"), *fast]) == 0
    assert "on crane" in capsys.readouterr().out
    assert main(["solve", str(tmp_path / "inst" / "crane"), "--n", "2", "--out", str(tmp_path / "r"), *fast]) == 0
    assert main(["solve", "crane", "--spacing", "0.3", "--out", str(tmp_path / "r")]) == 2
    assert "loaded as it is" in capsys.readouterr().err


def test_results_go_to_the_working_directory(tmp_path, monkeypatch):
    monkeypatch.delenv("CPO_RESULTS_DIR", raising=False)
    monkeypatch.chdir(tmp_path)
    assert main(["solve", "car-S", "--profile", "thesis", "--n", "2", "--no-scene", "--quiet"]) == 0
    assert list((tmp_path / "results" / "car-S-thesis").glob("*.json"))


def test_progress_lines_report_incumbent_and_bound(car_m):
    from cpo.core.progress import SolveProgress

    lines = []

    class Capture(SolveProgress):
        def _print(self, elapsed):
            lines.append((self.incumbent, self.bound))

    r = cpo.solve(car_m, n=7, method="highs", gap=0, path="matrix", progress=Capture("t", show=True, every=0.0))
    assert r.status == Status.OPTIMAL and lines
    assert any(i is not None for i, _ in lines) and any(b is not None for _, b in lines)
    assert all(b is None or i is None or b >= i for i, b in lines)


def _as_from_a_terminal() -> None:
    """The child gets SIGINT as a shell started from a terminal would give it: default
    disposition, not blocked (whatever this test process's threads left behind)."""
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
    signal.signal(signal.SIGINT, signal.SIG_DFL)


@pytest.mark.timing
@pytest.mark.thesis_data
def test_ctrl_c_stops_a_solve_and_leaves_no_file(tmp_path, data_file):
    data_file("voxels/bulldoser_64.vtk")
    subprocess.run([*CPO, "instance", "bulldozer-64"], check=True, capture_output=True)
    out = tmp_path / "r.json"
    p = subprocess.Popen(
        # without LP fixing, which may prove a lucky warm start optimal at once: HiGHS must run
        [*CPO, "solve", "bulldozer-64", "--n", "12", "--gap", "0", "--option", "fixing=off"]
        + ["--json", str(out), "--out", str(tmp_path)],
        stderr=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
        env={**os.environ, "CPO_PROGRESS": "1"},
        preexec_fn=_as_from_a_terminal,
    )
    try:
        # wait until the warm start is done, so that Ctrl-C lands in the LP / HiGHS phase,
        # where HiGHS's C code may not look at its interrupt flag for a long time
        seen = []
        deadline = time.time() + 60
        while time.time() < deadline and not any("warm start" in line for line in seen):
            seen.append(p.stderr.readline())
        time.sleep(3)
        t = time.time()
        p.send_signal(signal.SIGINT)
        _, err = p.communicate(timeout=60)
        assert p.returncode == 130 and "interrupted" in err
        assert time.time() - t < 30  # the cli's grace period is 3 s (margin for a machine at a quarter speed)
        assert not out.exists() and not [f for f in tmp_path.iterdir() if f.name.startswith(".")]
    finally:
        if p.poll() is None:
            p.kill()


_SCIP_LOG = """
import sys, numpy as np
from cpo.core.instance import Instance
import cpo
rng = np.random.default_rng(3)
inst = Instance.from_matrix(rng.random((500, 600)) < 0.03)
r = cpo.solve(inst, n=12, method="scip", path="pyomo", time_limit=25, gap=0, log_file=sys.argv[1],
              params={"display/freq": 1, "display/verblevel": 5, "display/lpinfo": True})
print(r.status.value, r.verified)
"""


def test_a_long_scip_log_through_pyomo_cannot_block(tmp_path):
    """Pyomo's scip_direct reads SCIP's output through a pipe; once it passes 64 KiB the
    process hangs (SoPlex's display/lpinfo output does so within a second). Here SCIP and
    its LP solver write to the log file and never to the pipe."""
    log = tmp_path / "scip.log"
    p = subprocess.run([sys.executable, "-c", _SCIP_LOG, str(log)], capture_output=True, text=True, timeout=150)
    assert p.returncode == 0, p.stderr[-2000:]
    assert log.stat().st_size > 64 * 1024 and "True" in p.stdout


def test_a_crashing_solver_process_becomes_an_error():
    import math

    from cpo.solvers.isolation import run_isolated

    ok = run_isolated(math.factorial, 7, timeout=60)
    assert ok.ok and ok.value == 5040
    bad = run_isolated(os.abort, timeout=60)  # what heap corruption in a solver library does to a process
    assert not bad.ok and "SIGABRT" in bad.error
    raised = run_isolated(math.sqrt, -1.0, timeout=60)
    assert not raised.ok and "ValueError" in raised.error


def test_a_missing_solver_package_is_a_clear_error(car_s, hide_package):
    hide_package("pyscipopt")
    with pytest.raises(cpo.SolverError, match="needs the Python package 'pyscipopt'"):
        cpo.solve(car_s, n=5, method="scip")


def test_fixed_cameras_stay_in_exact_solutions(car_m):
    free = cpo.solve(car_m, n=5)
    forced = [p for p in range(car_m.n_poses) if p not in free.selected][:1]
    r = cpo.solve(car_m, n=5, fixed=tuple(forced))
    assert r.verified and set(forced) <= set(r.selected) and r.objective <= free.objective
    assert np.isfinite(r.bound)


@pytest.mark.timing
def test_a_pareto_front_longer_than_its_time_limit_stops_at_the_limit(tmp_path):
    """300 values of n in 10 s: each n used to start its warm start and MIP however little
    time was left (over 200 s); now the n the limit leaves no time for are not started."""
    t = time.time()
    p = subprocess.run(
        [*CPO, "solve", "car-S", "--model", "pareto", "-p", "n_max=300", "--time-limit", "10", "--quiet"]
        + ["--out", str(tmp_path)],
        capture_output=True,
        text=True,
    )
    wall = time.time() - t
    assert p.returncode == 0, p.stderr
    assert wall < 40  # 10 s, the instance's load and the outputs (margin for a machine at a quarter speed)
    rows = [line for line in p.stdout.splitlines() if line.startswith("| ") and line[2:5].strip().isdigit()]
    assert len(rows) == 300 and "| 300 | time-limit |" in p.stdout
    assert "not started, the time limit was spent (no files)" in p.stdout
    solved = [r for r in rows if r.split("|")[4].strip() != "-"]  # an objective: a design was found
    assert len(list(tmp_path.glob("*.json"))) == len(solved) >= 1
