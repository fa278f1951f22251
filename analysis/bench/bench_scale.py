"""Benchmark (not a test): exact max coverage at the thesis's largest sizes, with LP
reduced-cost fixing (``fixing=auto``, the default) against the same exact path without it
(``fixing=off``, the algorithm before), in the same run on the same machine.

    python analysis/bench/bench_scale.py [--parts headline grids ten pareto] [--time-limit 600]

headline: bulldozer-128, n = 5, proven optimal: wall time and peak memory of the whole
          command (a fresh process each, instance already built);
grids:    all twelve 32/64/128^3 grids, n = 5, proven optimal within the limit;
ten:      bulldozer-128 and mining-truck-128 with n = 10 within a 1 % gap;
pareto:   the front n = 1 .. 10 on bulldozer-128, every point with its proof or gap.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

import cpo

GRIDS = [f"{v}-{s}" for s in (32, 64, 128) for v in ("bulldozer", "jcb", "mining-truck", "tractor-scraper")]


def _run(name: str, n: int, limit: float, gap: float, fixing: str) -> dict:
    """One `cpo solve` in a fresh process: its wall time, peak memory and Result."""
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "r.json")
        cmd = [
            sys.executable,
            "-c",
            "import runpy, sys; sys.argv = ['cpo'] + sys.argv[1:]\n"
            "try:\n    runpy.run_module('cpo.cli', run_name='__main__')\n"
            "finally:\n    from cpo.generators.pose_blocks import peak_rss  # VmHWM: this process's own\n"
            "    print('PEAK_KB', peak_rss() // 1024, file=sys.stderr)",
            "solve",
            name,
            "--n",
            str(n),
            "--time-limit",
            str(limit),
            "--gap",
            str(gap),
            "--option",
            f"fixing={fixing}",
            "--json",
            out,
            "--no-scene",
            "--quiet",
        ]
        t = time.perf_counter()
        p = subprocess.run(cmd, capture_output=True, text=True)
        wall = time.perf_counter() - t
        peak = next((int(x.split()[1]) for x in p.stderr.splitlines() if x.startswith("PEAK_KB")), 0)
        if p.returncode not in (0, 1):
            return {"error": p.stderr[-500:], "wall_s": wall}
        r = json.loads(Path(out).read_text())
    return {
        "wall_s": round(wall, 1),
        "peak_mb": peak // 1024,
        "status": r["status"],
        "objective": r["objective"],
        "bound": r["bound"],
        "gap": r["gap"],
        "kept": (r["extra"].get("reductions", {}).get("lp_fixing") or {}).get("kept_poses"),
        "mip_poses": r["extra"].get("reductions", {}).get("n_poses_out"),
    }


def _row(name, n, a, b) -> str:
    def cell(x):
        if x is None:
            return "not run (--no-baseline) | | | "
        if "error" in x:
            return "error | | | "
        g = "-" if x["gap"] is None else f"{100 * x['gap']:.3f}"
        return f"{x['objective']:.0f} / {x['bound']:.0f} | {g} | {x['status']} | {x['wall_s']} s, {x['peak_mb']} MB"

    kept = "-" if not b.get("kept") else f"{b['kept']} ({b.get('mip_poses')} in the MIP)"
    return f"| {name} | {n} | {cell(a)} | {cell(b)} | {kept} |"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--parts", nargs="*", default=["headline", "grids", "ten", "pareto"])
    ap.add_argument("--time-limit", type=float, default=600.0)
    ap.add_argument("--grids", nargs="*", default=GRIDS)
    ap.add_argument(
        "--no-baseline",
        action="store_true",
        help="skip the runs without fixing (the algorithm before; they take the longest)",
    )
    args = ap.parse_args(argv)

    def off(name, n, gap):
        return None if args.no_baseline else _run(name, n, args.time_limit, gap, "off")

    os.environ.setdefault("CPO_PROGRESS", "0")

    print(f"machine: {platform.machine()}, {os.cpu_count()} cores; HiGHS; limit {args.time_limit:g} s per solve")
    head = (
        "| instance | n | without fixing: found / bound | gap % | status | wall, peak | with fixing: found / bound "
        "| gap % | status | wall, peak | poses kept by the fixing |"
    )
    sep = "|---|---|---|---|---|---|---|---|---|---|---|"
    if "headline" in args.parts:
        cpo.instance("bulldozer-128")
        print("\nheadline: `cpo solve bulldozer-128` (n = 5), whole command\n" + head + "\n" + sep)
        print(
            _row(
                "bulldozer-128",
                5,
                off("bulldozer-128", 5, 1e-4),
                _run("bulldozer-128", 5, args.time_limit, 1e-4, "auto"),
            ),
            flush=True,
        )
    if "grids" in args.parts:
        print("\nall grids, n = 5, proven optimal (gap 1e-4)\n" + head + "\n" + sep)
        for g in args.grids:
            cpo.instance(g)
            print(
                _row(g, 5, off(g, 5, 1e-4), _run(g, 5, args.time_limit, 1e-4, "auto")),
                flush=True,
            )
    if "ten" in args.parts:
        print("\nn = 10 within 1 %\n" + head + "\n" + sep)
        for g in ("bulldozer-128", "mining-truck-128"):
            cpo.instance(g)
            print(
                _row(g, 10, off(g, 10, 0.01), _run(g, 10, args.time_limit, 0.01, "auto")),
                flush=True,
            )
    if "pareto" in args.parts:
        inst = cpo.instance("bulldozer-128")
        t = time.perf_counter()
        front = cpo.pareto(inst, n_max=10, time_limit=3600)
        print(f"\nPareto front n = 1 .. 10 on bulldozer-128 in {time.perf_counter() - t:.0f} s")
        print("| n | status | coverage % | found | bound | gap % | time s |\n|---|---|---|---|---|---|---|")
        for row in front.rows():
            gap = "-" if row["gap"] is None else f"{100 * row['gap']:.3f}"
            print(
                f"| {row['n']} | {row['status']} | {row['coverage_pct']:.2f} | {row['objective']:.0f} | "
                f"{row['bound']:.0f} | {gap} | {row['time_s']:.1f} |",
                flush=True,
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
