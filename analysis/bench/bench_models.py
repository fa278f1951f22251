"""Benchmark (not a test): model sizes and build times, the linearized against the compact
form, and the solvers' agreement on the thesis's 32^3 instances.

    python analysis/bench/bench_models.py [--time-limit 600] [--parts build linearized agreement]
        [--forms compact linearized-all linearized-seen] [--vehicles bulldozer ...]

1. Building the Pyomo model and the matrix model of bulldozer-128 max coverage (n = 5).
2. Linearized and compact forms on the four 32^3 vehicles: size and time of each; the
   linearized form with a product per (point, pose) pair as the thesis (all) and per pair
   seen (seen).
3. HiGHS, SCIP, CBC and cvxpy (HiGHS) on every 32^3 instance: the same optimum.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time

import cpo
from cpo.instances.build import get_instance
from cpo.models import pyomo_model
from cpo.models.matrix import build_matrix
from cpo.models.reductions import reduce_problem
from cpo.models.specs import MaxCoverage

VEHICLES = ["bulldozer", "jcb", "mining-truck", "tractor-scraper"]
FORMS = {
    "compact": {},
    "linearized-all": {"form": "linearized", "products": "all"},
    "linearized-seen": {"form": "linearized", "products": "seen"},
}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--time-limit", type=float, default=600.0)
    ap.add_argument("--parts", nargs="*", default=["build", "linearized", "agreement"])
    ap.add_argument("--forms", nargs="*", default=list(FORMS), choices=list(FORMS))
    ap.add_argument("--vehicles", nargs="*", default=VEHICLES, choices=VEHICLES)
    args = ap.parse_args(argv)
    os.environ.setdefault("CPO_PROGRESS", "0")

    print(f"machine: {platform.machine()}, {os.cpu_count()} cores")
    if "build" in args.parts:
        inst = get_instance("bulldozer-128")
        spec = MaxCoverage(n=5)
        t = time.perf_counter()
        red = reduce_problem(inst, spec)
        t_red = time.perf_counter() - t
        t = time.perf_counter()
        mm = build_matrix(red, spec)
        t_mat = time.perf_counter() - t
        t = time.perf_counter()
        m = pyomo_model(red, spec)
        t_pyo = time.perf_counter() - t
        print(f"\nbulldozer-128 max coverage: {inst.n_poses} poses, {inst.n_points} points, nnz {inst.nnz}")
        print(f"  reductions {t_red:.2f} s -> {red.n_poses} poses, {red.n_points} points, nnz {red.A.nnz}")
        print(f"  matrix model: {mm.n_vars} variables, {mm.n_rows} rows, {mm.nnz} nonzeros, built in {t_mat:.2f} s")
        print(f"  Pyomo model: {m.nvariables()} variables, {m.nconstraints()} constraints, built in {t_pyo:.2f} s")
    if "linearized" in args.parts:
        print("\n| instance | form | variables | constraints | optimum | status | time s |")
        print("|---|---|---|---|---|---|---|")
        for v in args.vehicles:
            inst = get_instance(f"{v}-32")
            for form in args.forms:
                spec = MaxCoverage(n=5, max_products=10**9, **FORMS[form])
                r = cpo.solve(inst, spec, "highs", time_limit=args.time_limit, path="matrix")
                size = r.extra["model_size"]
                print(
                    f"| {v}-32 | {form} | {size['n_vars']} | {size['n_constraints']} | {r.objective} | "
                    f"{r.status.value} | {r.time_s:.1f} |",
                    flush=True,
                )
    if "agreement" in args.parts:
        print("\n| instance | highs | scip | cbc | cvxpy-highs | agree |")
        print("|---|---|---|---|---|---|")
        for v in args.vehicles:
            inst = get_instance(f"{v}-32")
            vals = []
            for s in ("highs", "scip", "cbc", "cvxpy-highs"):
                r = cpo.solve(inst, n=5, method=s, time_limit=args.time_limit)
                vals.append(f"{r.objective:g} ({r.status.value}, {r.time_s:.0f} s)")
            objs = {x.split()[0] for x in vals}
            print(f"| {v}-32 | " + " | ".join(vals) + f" | {'yes' if len(objs) == 1 else 'NO'} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
