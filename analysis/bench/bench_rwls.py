"""Benchmark (not a test): RWLS on OR-Library files as unicost set cover within 10 s each,
against the best-known values (../shared/benchmarks/orlib-scp/known_values.csv), side by
side in the same run with OR-Tools' set-cover heuristics (greedy, then guided local search)
under the same time budget. OR-Tools is a benchmark-only dependency (``make bench-rwls``
installs it).

    python analysis/bench/bench_rwls.py [--budget 10] [--all]
"""

from __future__ import annotations

import argparse
import csv
import os
import platform
import sys
import time

from bench_orlib import orlib_dir

from cpo.core.timing import Deadline
from cpo.instances.orlib import read_set_cover
from cpo.solvers.rwls_set_cover import rwls_set_cover

TARGET = (
    [f"scp4{i}" for i in range(1, 11)]
    + [f"scp5{i}" for i in range(1, 11)]
    + [f"scp6{i}" for i in range(1, 6)]
    + [f"scp{s}{i}" for s in "abe" for i in range(1, 6)]
    + ["scpclr10", "scpclr11", "scpcyc06", "scpcyc07", "scpcyc08"]
)


def ortools_run(path, rail: bool, budget: float, A) -> tuple[int | None, int | None, float]:
    """(greedy size, best size after guided local search, seconds) with OR-Tools, unicost.
    Every solution is checked against our own matrix A (rows x columns) before it counts."""
    import numpy as np
    from ortools.set_cover.python import set_cover as sc

    def feasible_size(inv):
        sel = np.flatnonzero(np.asarray(inv.is_selected(), dtype=bool))
        covered = np.asarray(A[:, sel].sum(axis=1)).ravel() > 0 if len(sel) else np.zeros(A.shape[0], bool)
        return len(sel) if covered.all() else None

    t0 = time.perf_counter()
    m = sc.read_orlib_rail(str(path)) if rail else sc.read_orlib_scp(str(path))
    for j in range(m.num_subsets):
        m.set_subset_cost(j, 1.0)
    inv = sc.SetCoverInvariant(m)
    sc.GreedySolutionGenerator(inv).next_solution()
    greedy = feasible_size(inv)
    best = greedy
    gls = sc.GuidedLocalSearch(inv)
    gls.initialize()
    iters = 1000
    while time.perf_counter() - t0 < budget:
        gls.set_max_iterations(iters)
        gls.next_solution()
        c = feasible_size(inv)
        if c is not None:
            best = c if best is None else min(best, c)
        iters = min(iters * 2, 200_000)
    return greedy, best, time.perf_counter() - t0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--budget", type=float, default=10.0, help="seconds per instance and method")
    ap.add_argument("--all", action="store_true", help="every file, not only the target list")
    ap.add_argument("--no-ortools", action="store_true")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)

    folder = orlib_dir()
    with open(folder / "known_values.csv", newline="") as fh:
        known = {r["instance"]: r for r in csv.DictReader(fh)}
    names = sorted(known) if args.all else TARGET
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores; budget {args.budget:g} s per method and file")
    print(
        "| instance | best known | RWLS | RWLS time to best s | OR-Tools greedy | OR-Tools GLS | RWLS at best known |"
    )
    print("|---|---|---|---|---|---|---|")
    hits = total = 0
    for name in names:
        row = known[name]
        inst = read_set_cover(folder / row["file"], unicost=True)
        bk = int(float(row["unicost_best_known"]))
        _cols, st = rwls_set_cover(
            inst.visibility, max_steps=10**12, seed=args.seed, target=bk, deadline=Deadline(args.budget)
        )
        ttb = st["history"][-1][2] if st["history"] else None
        ok = st["size"] is not None and st["size"] <= bk
        if name in TARGET:
            total += 1
            hits += ok
        og = ob = "-"
        if not args.no_ortools:
            try:
                og, ob, _ = ortools_run(
                    folder / row["file"], row["format"] == "orlib-rail", args.budget, inst.visibility.tocsc()
                )
            except ImportError:
                og = ob = "not installed"
        gap = "yes" if ok else f"no (+{100 * (st['size'] - bk) / bk:.1f} %)"
        print(f"| {name} | {bk} | {st['size']} | {ttb} | {og} | {ob} | {gap} |", flush=True)
    print(f"\nRWLS reached the best-known value on {hits} of {total} target files within {args.budget:g} s each")
    return 0


if __name__ == "__main__":
    sys.exit(main())
