"""Benchmark (not a test): the thesis's greedy at 32^3 against Pub2 Table 3 (exact counts),
and the time of greedy and the swap local search on bulldozer-128 single resolution
(thesis GH-SR: 13,410 s).

    python analysis/bench/bench_heuristics.py
"""

from __future__ import annotations

import os
import platform
import sys
import time

import cpo

EXPECTED = {
    "bulldozer-32": (301, 334),
    "jcb-32": (300, 330),
    "mining-truck-32": (345, 405),
    "tractor-scraper-32": (266, 294),
}


def main() -> int:

    print(f"machine: {platform.machine()}, {os.cpu_count()} cores")
    print("| instance | greedy (thesis rules) | expected (Pub2 Table 3 / spec) | match |")
    print("|---|---|---|---|")
    for name, (exp, J) in EXPECTED.items():
        r = cpo.solve(name, n=5, method="greedy")
        print(
            f"| {name} | {r.objective:.0f}/{r.n_points} = {r.coverage_pct:.2f} % | {exp}/{J} = {100 * exp / J:.2f} % "
            f"| {'yes' if r.objective == exp else 'no'} |"
        )
    inst = cpo.instance("bulldozer-128")
    print(f"\nbulldozer-128 single resolution: {inst.n_poses} poses x {inst.n_points} points, nnz {inst.nnz}")
    for method in ("greedy", "greedy-lazy", "local-search"):
        t = time.perf_counter()
        r = cpo.solve(inst, n=5, method=method)
        print(
            f"  {method}: {r.objective:.0f} points ({r.coverage_pct:.2f} %) in {r.timings_s['solve']:.2f} s "
            f"(with bound and verification {time.perf_counter() - t:.2f} s; bound {r.bound:.0f}, {r.bound_source})"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
