"""How the work budgets of the phases before the MIP were chosen: the warm start's iterated
swap search with a budget of restarts against the time-based search it replaced (patience
40, stopped after a number of seconds), on the thesis grids and the physical instances.

    python analysis/bench/bench_budgets.py [--instances dozer,bulldozer-64] [--seconds 10]

Prints one row per instance and search: value, restarts made, seconds (this machine).
"""

from __future__ import annotations

import argparse
import platform
import time

import cpo
from cpo.core.timing import Deadline
from cpo.models.objective import Objective
from cpo.models.reductions import reduce_problem
from cpo.models.specs import MaxCoverage
from cpo.solvers.exact import warm_start

DEFAULT = (
    "dozer,car-M,bulldozer-32,jcb-32,mining-truck-32,tractor-scraper-32,bulldozer-64,jcb-64,"
    "mining-truck-64,tractor-scraper-64,bulldozer-128,jcb-128,mining-truck-128,tractor-scraper-128"
)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--instances", default=DEFAULT)
    ap.add_argument("--seconds", default="3,10", help="the time-based searches to compare with (seconds)")
    ap.add_argument("--restarts", default="30,50,100,200", help="the work budgets to try (restarts)")
    ap.add_argument("--n", type=int, default=5)
    args = ap.parse_args(argv)

    print(f"# warm-start budgets, n = {args.n}; {platform.machine()}, {platform.python_version()}")
    print("| instance | search | value | restarts | stopped | seconds |")
    print("|---|---|---|---|---|---|")
    for name in args.instances.split(","):
        inst = cpo.instance(name)
        spec = MaxCoverage(n=args.n)
        red = reduce_problem(inst, spec)
        runs = [(f"{s} s (old)", 10**9, Deadline(float(s))) for s in args.seconds.split(",") if s]
        runs += [(f"{r} restarts", int(r), None) for r in args.restarts.split(",") if r]
        for label, restarts, deadline in runs:
            t = time.perf_counter()
            cols, st = warm_start(red, spec, restarts, deadline=deadline)
            dt = time.perf_counter() - t
            value = Objective(spec).score(red.A, red.weights, cols, red.costs)
            print(
                f"| {name} | {label} | {value:.0f} | {st['restarts']} | {st.get('stopped')} | {dt:.2f} |",
                flush=True,
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
