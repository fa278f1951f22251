"""Whether every method ends within its time limit: each registered method, with its work
budgets raised so that only the limit can stop it, runs as a whole ``cpo solve`` command
(a fresh process, its own results folder) with ``--time-limit T`` for T in 0.5, 5 and 10 s,
on the dozer and on bulldozer-32 (the Pub4 optimizers on their pub4 profile). A run keeps
the limit when its whole process (start-up, loading, the solve, verification, writing)
ends within max(1.1 T, T + 1 s); a clean refusal (exit 2: the method does not apply to that
instance) is listed as such.

    python analysis/bench/bench_limits.py [--out results/bench-limits] [--limits 0.5 5 10]
        [--instances dozer bulldozer-32] [--methods highs,ils,...]

Writes ``limits.jsonl`` and ``limits.md`` under --out; exits 1 when a run overran.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from probe_inputs import _run

# the options that make a method's own budget larger than any limit here
BIG = {
    "highs": ["-o", "warm_restarts=100000", "-o", "lp_search_restarts=100000", "-o", "lagrangian_iterations=10000000"],
    "local-search": ["-o", "restarts=1000000", "-o", "patience=1000000"],
    "ils": ["-o", "restarts=1000000", "-o", "patience=1000000"],
    "annealing": ["-o", "iterations=1000000000"],
    "lh-rpso": ["-o", "particles=500", "-o", "iterations=1000000"],
    "rwls": ["-o", "iterations=100000000"],
    "fst-pso": ["-o", "swarm=100", "-o", "iterations=100000", "-o", "runs=1000"],
    "bo": ["-o", "n_iter=100000"],
    "cma": ["-o", "restarts=1000"],
}
PUB4 = ("fst-pso", "bo", "cma")


def commands(instances: list[str], methods: list[str]) -> list[tuple[str, str, list[str]]]:
    """(instance, method label, the solve arguments) of every run."""
    out = []
    for inst in instances:
        for m in methods:
            args = ["solve", inst]
            if m == "pareto":
                args += ["--pareto", "10", "--method", "highs"]
            elif m == "biobjective":
                args += ["--model", "biobjective", "--method", "biobjective"]
            elif m == "k-coverage":
                args += ["--model", "k-coverage", "--method", "highs"]
            elif m == "multires":
                args += ["--method", "multires:highs"]
            else:
                args += ["--method", m, *BIG.get(m, [])]
            if m in PUB4:
                args += ["--profile", "pub4"]
            out.append((inst, m, args))
    return out


def main(argv: list[str] | None = None) -> int:
    from cpo.solvers import registry

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default="results/bench-limits")
    ap.add_argument("--limits", type=float, nargs="+", default=[0.5, 5.0, 10.0])
    ap.add_argument("--instances", nargs="+", default=["dozer", "bulldozer-32"])
    ap.add_argument("--methods", default="", help="comma-separated (default: every registered method, k-coverage)")
    a = ap.parse_args(argv)
    methods = [x for x in a.methods.split(",") if x] or [m.name for m in registry.methods()] + ["k-coverage"]
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix="cpo-limits-"))
    env = dict(os.environ, CPO_PROGRESS="0", CPO_RESULTS_DIR=str(tmp / "results"))
    rows, over = [], []
    with open(out / "limits.jsonl", "w") as f:
        for inst, m, args in commands(a.instances, methods):
            for t in a.limits:
                argv_ = [sys.executable, "-m", "cpo", *args, "--time-limit", str(t), "--no-picture", "--no-scene"]
                row = {"instance": inst, "method": m, "limit_s": t, **_run(argv_, env)}
                allowed = max(1.1 * t, t + 1.0)
                row["allowed_s"] = round(allowed, 2)
                row["verdict"] = (
                    "refused (exit 2)"
                    if row["exit"] == 2 and not row["traceback"]
                    else "kept"
                    if row["exit"] in (0, 3) and not row["traceback"] and row["wall_s"] <= allowed
                    else "OVER"
                    if row["exit"] in (0, 3) and not row["traceback"]
                    else "NOT CLEAN"
                )
                if row["verdict"] in ("OVER", "NOT CLEAN"):
                    over.append(f"{inst} {m} T={t}")
                rows.append(row)
                f.write(json.dumps(row) + "\n")
                f.flush()
                print(
                    f"{inst:14s} {m:16s} T={t:5.1f}  {row['wall_s']:6.2f} s (<= {allowed:5.2f})  "
                    f"{row['peak_mb']:>6} MB  {row['verdict']:16s} {row['last'][:70]}",
                    flush=True,
                )
    with open(out / "limits.md", "w") as f:
        f.write("| instance | method | T (s) | wall (s) | allowed (s) | peak MB | verdict |\n")
        f.write("|---|---|---|---|---|---|---|\n")
        for r in rows:
            f.write(
                f"| {r['instance']} | {r['method']} | {r['limit_s']:g} | {r['wall_s']} | {r['allowed_s']} | "
                f"{r['peak_mb']} | {r['verdict']} |\n"
            )
    load = os.getloadavg()[0]
    print(
        f"{len(rows)} runs at load {load:.2f} (1 min, at the end): {len(rows) - len(over)} kept or refused, "
        f"{len(over)} over {over}"
    )
    return 1 if over else 0


if __name__ == "__main__":
    started = time.perf_counter()
    code = main()
    print(f"{time.perf_counter() - started:.0f} s in all")
    sys.exit(code)
