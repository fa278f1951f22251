"""cpo against the solvers a user would pick instead, on the same model of the same instance.

For every instance and number of cameras n, cpo's model is exported once (``cpo.export``:
max coverage on a vehicle, the scene's own k-coverage model on a scene, compact form, after
cpo's exact reductions; the same file for every peer), then each contender runs in a fresh
process of its own, with the same time limit and thread count, on this machine, one after
the other:

* ``cpo``: ``cpo solve NAME -p n=N --method highs`` (the whole command: loading the cached
  instance, reductions, warm start, LP fixing, the MIP, verification). On a scene (the
  office, the crane) the model has the scene's own number of cameras (``--n`` does not
  apply) and one row per ``--qualities`` entry (``-p quality=...`` for cpo);
* ``highs``, ``scip``, ``cbc``, ``cp-sat``: the plain solver reading the exported MPS file
  (HiGHS through highspy, SCIP through pyscipopt, PuLP's bundled CBC binary, OR-Tools CP-SAT
  through its model builder), relative gap 1e-4 as cpo's default.

The table gives, per contender, the time to proof (``optimal``) or the gap it stopped at,
and per peer the ratio of its time to cpo's (``x3.2``: cpo was 3.2 times faster; where the
peer did not prove optimality within the limit the ratio is at least limit / cpo's time,
written ``>x``). Exporting is not counted for anyone.

    python analysis/bench/bench_peers.py [--instances dozer bulldozer-32 ...] [--n 5 10]
        (default: the twelve thesis grids, dozer, car-M, bulldozer-mesh, the office, the crane)
        [--time-limit 120] [--threads 1 2] [--solvers highs scip cbc cp-sat] [--qualities random:0 ...]
        [--out results/bench-peers]

Writes ``runs.jsonl`` (one line per run) and ``table.md`` under --out.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

GAP = 1e-4
PEERS = ("highs", "scip", "cbc", "cp-sat")
GRIDS = tuple(f"{v}-{r}" for r in (32, 64, 128) for v in ("bulldozer", "jcb", "mining-truck", "tractor-scraper"))
# the twelve thesis grids, three physical instances, the office and the crane (a few qualities)
DEFAULT_INSTANCES = GRIDS + ("dozer", "car-M", "bulldozer-mesh", "bogaerts-office", "bogaerts-crane")
SCENE_QUALITIES = {"bogaerts-crane": ("random:0", "random:1", "random:53")}  # without --qualities


# ---------------------------------------------------------------- one peer, in its own process


def run_peer(solver: str, mps: str, limit: float, threads: int) -> dict:
    """Solve the MPS file with one plain solver: status, objective, bound, seconds."""
    t = time.perf_counter()
    if solver == "highs":
        import highspy

        h = highspy.Highs()
        h.setOptionValue("output_flag", False)
        h.readModel(mps)
        for k, v in (("time_limit", float(limit)), ("threads", int(threads)), ("mip_rel_gap", GAP)):
            h.setOptionValue(k, v)
        h.run()
        info = h.getInfo()
        status = h.modelStatusToString(h.getModelStatus())
        has = info.primal_solution_status == highspy.SolutionStatus.kSolutionStatusFeasible
        out = {
            "status": status if has else f"{status} (no solution)",
            "objective": info.objective_function_value if has else None,
            "bound": info.mip_dual_bound if has and math.isfinite(info.mip_dual_bound) else None,
        }
    elif solver == "scip":
        import pyscipopt

        m = pyscipopt.Model()
        m.hideOutput()
        m.readProblem(mps)
        m.setParam("limits/time", float(limit))
        m.setParam("limits/gap", GAP)
        m.setParam("parallel/maxnthreads", int(threads))  # SCIP's own search is one thread
        m.optimize()
        sols = m.getNSols()
        out = {
            "status": m.getStatus(),
            "objective": m.getObjVal() if sols else None,
            "bound": m.getDualbound(),
        }
    elif solver == "cbc":
        import pulp

        cbc = pulp.apis.PULP_CBC_CMD().path
        cmd = [cbc, mps, "-sec", str(limit), "-threads", str(threads), "-ratioGap", str(GAP), "-max", "-solve"]
        text = subprocess.run(cmd, capture_output=True, text=True, timeout=limit + 300).stdout
        obj = re.search(r"Objective value:\s+(-?[\d.e+]+)", text)
        bound = re.search(r"(?:Lower|Upper) bound:\s+(-?[\d.e+]+)", text)
        status = re.search(r"Result - (.+)", text)
        tail = " / ".join(x.strip() for x in text.strip().splitlines()[-3:])
        out = {
            "status": status.group(1).strip()
            if status
            else "stopped before a solution"
            if "Problem is stopped" in text
            else f"no result line: {tail[:150]}",
            "objective": abs(float(obj.group(1))) if obj else None,
            "bound": abs(float(bound.group(1))) if bound else None,
        }
        if out["status"].startswith("Optimal"):
            out["bound"] = out["objective"]
    elif solver == "cp-sat":
        from ortools.linear_solver.python import model_builder as mb

        m = mb.Model()
        if not m.import_from_mps_file(mps):
            raise SystemExit(f"CP-SAT's model builder could not read {mps}")
        s = mb.Solver("sat")
        s.set_time_limit_in_seconds(float(limit))
        s.set_solver_specific_parameters(f"num_workers:{max(int(threads), 1)},relative_gap_limit:{GAP}")
        st = s.solve(m)
        has = st in (mb.SolveStatus.OPTIMAL, mb.SolveStatus.FEASIBLE)
        out = {
            "status": st.name,
            "objective": s.objective_value if has else None,
            "bound": s.best_objective_bound if has else None,
        }
    else:
        raise SystemExit(f"unknown solver {solver!r}; expected one of {', '.join(PEERS)}")
    out["time_s"] = round(time.perf_counter() - t, 2)
    return out


# ---------------------------------------------------------------- the comparison


def _gap(objective, bound) -> float | None:
    if objective is None or bound is None or not objective:
        return None
    return abs(bound - objective) / abs(objective)


def _proven(row: dict) -> bool:
    g = _gap(row.get("objective"), row.get("bound"))
    return g is not None and g <= GAP + 1e-9


def _fresh(argv: list[str], limit: float) -> tuple[dict, float]:
    """Run ``argv`` (a python command printing one JSON line last) in a fresh process."""
    t = time.perf_counter()
    p = subprocess.run(argv, capture_output=True, text=True, timeout=limit + 600)
    wall = time.perf_counter() - t
    lines = [x for x in p.stdout.splitlines() if x.startswith("{")]
    if p.returncode != 0 or not lines:
        return {"status": f"failed (exit {p.returncode}): {(p.stderr or p.stdout).strip()[-200:]}"}, wall
    return json.loads(lines[-1]), wall


def run_cpo(name: str, n: int, limit: float, threads: int, tmp: Path, quality: str | None = None) -> dict:
    out = tmp / f"cpo-{name}-{n}-{threads}.json"
    argv = [sys.executable, "-m", "cpo", "solve", name, "-p", f"n={n}", "--method", "highs"]
    argv += ["-p", f"quality={quality}"] if quality else []
    argv += ["--time-limit", str(limit), "--threads", str(threads), "--json", str(out)]
    argv += ["--no-picture", "--no-scene", "--quiet", "--out", str(tmp)]
    t = time.perf_counter()
    p = subprocess.run(argv, capture_output=True, text=True, timeout=limit + 600)
    wall = time.perf_counter() - t
    if p.returncode not in (0, 3) or not out.is_file():
        return {"status": f"failed (exit {p.returncode}): {p.stderr.strip()[-200:]}", "wall_s": round(wall, 2)}
    r = json.loads(out.read_text())
    return {
        "status": r["status"],
        "objective": r["objective"],
        "bound": r["bound"],
        "time_s": r["time_s"],
        "wall_s": round(wall, 2),
    }


def _cell(row: dict) -> str:
    if "objective" not in row or row.get("objective") is None:
        return row.get("status", "no result")[:60]
    g = _gap(row["objective"], row.get("bound"))
    if _proven(row):
        return f"optimal {row['objective']:.6g} in {row['wall_s']:.1f} s"
    return f"{row['objective']:.6g}, gap {100 * g:.2f} % at {row['wall_s']:.0f} s" if g is not None else "no bound"


def _ratio(cpo: dict, peer: dict, limit: float) -> str:
    if not _proven(cpo):
        return "-"
    if _proven(peer):
        return f"x{peer['wall_s'] / cpo['wall_s']:.1f}"
    return f">x{max(limit, peer.get('wall_s', limit)) / cpo['wall_s']:.1f}"


def _cells(row: dict, solvers: list[str]) -> str:
    """One row's cells: cpo's, then each peer's with its ratio to cpo's time."""
    cells = [_cell(row["cpo"])]
    cells += [f"{_cell(row[s])} ({_ratio(row['cpo'], row[s], row['limit_s'])})" for s in solvers]
    return " | ".join(cells)


def _models(inst, ns: list[int], qualities: list[str] | None):
    """(n, quality, model) per row: max coverage with each n on a vehicle; on a scene its own
    k-coverage model (the one ``cpo solve`` solves there) with its own number of cameras, once
    per quality given (default: the scene's own)."""
    import cpo
    from cpo.models.specs import scene_model

    scene = inst.meta.get("scene")
    if not scene:
        return [(n, None, cpo.MaxCoverage(n=n)) for n in ns]
    n = int(scene["n_cameras"])
    qualities = qualities or SCENE_QUALITIES.get(inst.name, (scene["quality"],))
    return [(n, q, scene_model(inst, quality=q)) for q in qualities]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--instances", nargs="+", default=list(DEFAULT_INSTANCES))
    ap.add_argument("--n", nargs="+", type=int, default=[5, 10])
    ap.add_argument("--time-limit", type=float, default=120.0)
    ap.add_argument("--threads", nargs="+", type=int, default=[1, 2])
    ap.add_argument("--solvers", nargs="+", default=list(PEERS), choices=PEERS)
    ap.add_argument(
        "--qualities",
        nargs="+",
        help="on scene instances: their k-coverage quality per row, e.g. random:0 random:1 (default: the crane's "
        "random:0 random:1 random:53, the other scenes' own)",
    )
    ap.add_argument("--out", default="results/bench-peers")
    ap.add_argument("--peer", nargs=4, metavar=("SOLVER", "MPS", "LIMIT", "THREADS"), help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.peer:
        solver, mps, limit, threads = a.peer
        print(json.dumps(run_peer(solver, mps, float(limit), int(threads))))
        return 0
    if "cp-sat" in a.solvers:
        try:
            import ortools  # noqa: F401
        except ImportError:
            raise SystemExit(
                "cp-sat needs OR-Tools: make bench-peers installs it (or leave it out: --solvers)"
            ) from None
    import cpo

    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores; limit {a.time_limit:g} s; gap {GAP:g}")
    rows = []
    with tempfile.TemporaryDirectory() as tmp, open(out / "runs.jsonl", "a") as log:
        tmp = Path(tmp)
        for name in a.instances:
            inst = cpo.instance(name)  # built (and cached) before any clock starts
            for n, quality, spec in _models(inst, a.n, a.qualities):
                label = f"{name} ({quality})" if quality else name
                mps = tmp / f"{name}-n{n}.mps"
                e = cpo.export(inst, mps, spec)
                size = f"{spec.kind.value}: {e.rows:,} x {e.columns:,}, {e.nonzeros:,} nonzeros"
                for threads in a.threads:
                    row = {"instance": label, "n": n, "threads": threads, "model": size, "limit_s": a.time_limit}
                    row["cpo"] = run_cpo(name, n, a.time_limit, threads, tmp, quality)
                    for s in a.solvers:
                        got, wall = _fresh(
                            [sys.executable, __file__, "--peer", s, str(mps), str(a.time_limit), str(threads)],
                            a.time_limit,
                        )
                        got["wall_s"] = round(wall, 2)
                        row[s] = got
                    rows.append(row)
                    log.write(json.dumps(row) + "\n")
                    log.flush()
                    print(f"| {label} | {n} | {threads} | " + _cells(row, a.solvers) + " |", flush=True)
                mps.unlink()
    with open(out / "table.md", "w") as f:
        f.write(f"Limit {a.time_limit:g} s, gap {GAP:g}; ratio: the peer's wall time over cpo's (whole commands)\n\n")
        f.write("| instance | n | threads | model | cpo | " + " | ".join(a.solvers) + " |\n")
        f.write("|---|---|---|---|---|" + "---|" * len(a.solvers) + "\n")
        for r in rows:
            f.write(f"| {r['instance']} | {r['n']} | {r['threads']} | {r['model']} | " + _cells(r, a.solvers) + " |\n")
    print(f"table: {out / 'table.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
