"""Benchmark (not a test): the multiresolution method with the exact inner method on the
real 32/64/128 instances under cpo's rules and the thesis's rules, beside the published
LP-MR coverage (Pub2 Table 3), each within 1/10 of the published time (Table 4).

    python analysis/bench/bench_mr.py [--sizes 32 64 128] [--vehicles bulldozer ...] [--inner highs]
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time

import cpo

from .thesis_results import read_table


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", nargs="*", type=int, default=[32, 64, 128])
    ap.add_argument("--vehicles", nargs="*", default=["bulldozer", "jcb", "mining-truck", "tractor-scraper"])
    ap.add_argument("--inner", default="highs")
    ap.add_argument("--rules", nargs="*", default=["cpo", "thesis"], choices=["cpo", "thesis"])
    args = ap.parse_args(argv)
    os.environ.setdefault("CPO_PROGRESS", "0")

    cov = {(r["vehicle"], int(r["size"])): r for r in read_table("pub2_table3_real_coverage.csv")}
    tim = {(r["vehicle"], int(r["size"])): r for r in read_table("pub2_table4_real_time_s.csv")}
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores; inner method {args.inner}")
    head = " | ".join(f"{r}-rule MR % | time s | realizable" for r in args.rules)
    print(f"| instance | thesis LP-MR % | budget s | {head} |")
    print("|---|---|---|" + "---|---|---|" * len(args.rules))
    for size in args.sizes:
        for v in args.vehicles:
            inst = cpo.instance(f"{v}-{size}")
            pub, pub_t = cov[(v, size)]["LP_MR"], tim[(v, size)]["LP_MR"]
            budget = float(pub_t) / 10 if pub_t else None
            cells = []
            for rules in args.rules:
                t = time.perf_counter()
                r = cpo.solve(inst, n=5, method=f"multires:{args.inner}@rules={rules}", time_limit=budget)
                wall = time.perf_counter() - t
                cells.append(f"{r.coverage_pct:.2f} | {wall:.1f} | {r.extra['realizable']}")
            print(
                f"| {v}-{size} | {pub or '-'} | {budget if budget is None else round(budget, 1)} | "
                + " | ".join(cells)
                + " |",
                flush=True,
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
