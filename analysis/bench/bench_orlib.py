"""Benchmark (not a test): OR-Library weighted set cover, sets 4, 5, 6 and A-E, with the
exact solvers against the known optima (../shared/benchmarks/orlib-scp/known_values.csv).

    python analysis/bench/bench_orlib.py [--sets 4 5 6 a b c d e] [--solver highs] [--time-limit 120]
"""

from __future__ import annotations

import argparse
import csv
import os
import platform
import re
import sys
from pathlib import Path

import cpo
from cpo.core.paths import checkout_root
from cpo.instances.orlib import read_set_cover


def orlib_dir() -> Path:
    env = os.environ.get("CPO_ORLIB_DIR")
    if env:
        return Path(env)
    root = checkout_root()
    return (root.parent if root else Path.cwd()) / "shared" / "benchmarks" / "orlib-scp"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sets", nargs="*", default=["4", "5", "6", "a", "b", "c", "d", "e"])
    ap.add_argument("--solver", default="highs")
    ap.add_argument("--time-limit", type=float, default=120.0)
    ap.add_argument("--threads", type=int, default=1)
    args = ap.parse_args(argv)

    folder = orlib_dir()
    with open(folder / "known_values.csv", newline="") as fh:
        known = {r["file"]: r for r in csv.DictReader(fh)}
    print(
        f"machine: {platform.machine()}, {os.cpu_count()} cores; {args.solver}, {args.threads} thread(s), "
        f"limit {args.time_limit:g} s"
    )
    print("| file | m x n | optimum | ours | status | time s | match |")
    print("|---|---|---|---|---|---|---|")
    n_ok = n_all = 0
    for fname, row in known.items():
        stem = row["instance"]
        m = re.fullmatch(r"scp([0-9a-z])\d+", stem)
        if not m or m.group(1) not in args.sets:
            continue
        if row["weighted_status"] != "optimal":
            continue
        inst = read_set_cover(folder / fname)
        r = cpo.solve(
            inst,
            cpo.SetCover(cost_column="cost", one_per_position=False),
            args.solver,
            time_limit=args.time_limit,
            threads=args.threads,
            gap=0.0,
        )
        opt = float(row["weighted_value"])
        ok = r.objective == opt and r.status == "optimal" and r.verified
        n_ok += ok
        n_all += 1
        print(
            f"| {stem} | {row['rows_m']} x {row['cols_n']} | {opt:g} | {r.objective:g} | {r.status.value} | "
            f"{r.time_s:.2f} | {'yes' if ok else 'NO'} |",
            flush=True,
        )
    print(f"\n{n_ok} of {n_all} known optima reproduced and proven")
    return 0 if n_ok == n_all else 1


if __name__ == "__main__":
    sys.exit(main())
