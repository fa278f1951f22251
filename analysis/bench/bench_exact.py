"""Benchmark (not a test): exact max coverage (n = 5, or the ``--n`` given), thesis profile,
single resolution, on the thesis grids, beside the thesis's best published coverage for each
instance (published for n = 5 only).

    python analysis/bench/bench_exact.py [--sizes 32 64 128] [--n 5 10] [--solver highs]
        [--time-limit 600] [--gap G]

Gap targets: 0.01 % at 32 and 64, 1 % at 128 (the thesis could not run its exact method on
any real instance at single resolution); ``--gap`` sets one for all. The time is the solve's
whole call, the instance built (or read from the cache) before it.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys

import cpo
from cpo.analysis.thesis_results import best_published_real


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", nargs="*", type=int, default=[32, 64, 128])
    ap.add_argument("--vehicles", nargs="*", default=["bulldozer", "jcb", "mining-truck", "tractor-scraper"])
    ap.add_argument("--n", nargs="*", type=int, default=[5], help="numbers of cameras")
    ap.add_argument("--gap", type=float, help="the requested relative gap (default: 1e-4, 1e-2 at 128)")
    ap.add_argument("--solver", default="highs")
    ap.add_argument("--time-limit", type=float, default=600.0)
    ap.add_argument("--threads", type=int)
    ap.add_argument("--json", help="also write the rows here (JSON lines)")
    args = ap.parse_args(argv)
    os.environ.setdefault("CPO_PROGRESS", "0")

    print(f"machine: {platform.machine()}, {os.cpu_count()} cores; solver {args.solver}, limit {args.time_limit:g} s")
    print(
        "coverage: re-evaluated by cpo from the selected poses' geometry with each instance's rule "
        "(thesis profile: its pyramid frustum and voxel occlusion, provenance.rule of the Result); "
        "thesis best %: Pub2 Table 3, the best of its methods (the column named) at n = 5 on the same grid, "
        "as the thesis's own code evaluated it"
    )
    print("| instance | n | P | J | optimum (points) | coverage % | bound | gap % | status | time s | thesis best % |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for size in args.sizes:
        for v in args.vehicles:
            inst = cpo.instance(f"{v}-{size}")
            gap = args.gap if args.gap is not None else (1e-4 if size < 128 else 1e-2)
            for n in args.n:
                r = cpo.solve(inst, n=n, method=args.solver, time_limit=args.time_limit, gap=gap, threads=args.threads)
                best, col = best_published_real(v, size) if n == 5 else ("-", "published for n = 5")
                g = "-" if r.gap is None else f"{100 * r.gap:.3f}"
                obj = "-" if r.objective is None else f"{r.objective:.0f}"
                print(
                    f"| {v}-{size} | {n} | {inst.n_poses} | {inst.n_points} | {obj} | {r.coverage_pct:.2f} | "
                    f"{r.bound if r.bound is None else round(r.bound, 1)} | {g} | {r.status.value} | {r.time_s:.1f} | "
                    f"{best} ({col}) |",
                    flush=True,
                )
                if args.json:
                    with open(args.json, "a") as out:
                        out.write(json.dumps({"instance": f"{v}-{size}", "n": n, **r.to_dict()}) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
