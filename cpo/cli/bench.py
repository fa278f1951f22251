"""``cpo bench`` and ``cpo tables``: benchmark grids and the thesis's tables."""

from __future__ import annotations

from pathlib import Path

from cpo import api
from cpo.analysis.harness import load_grid, read_results
from cpo.analysis.tables import build_tables
from cpo.core.errors import InputError


def cmd_bench(args) -> int:

    grid = load_grid(args.grid)
    if args.workers is not None and args.dask is None:
        raise InputError("--workers sizes the LocalCluster of --dask")
    path = api.bench(
        grid,
        args.out,
        dask=args.dask,
        workers=args.workers,
        share=args.share,
        max_runs=args.max_runs,
        threads=args.threads,
        progress=False if args.quiet else None,
    )
    rows = [r for r in read_results(path) if r.get("grid") == grid.name]
    bad = [r for r in rows if r.get("status") == "error" or (r.get("objective") is not None and not r.get("verified"))]
    print(f"{len(rows)} runs in {path}" + (f"; {len(bad)} failed or unverified" if bad else ""))
    return 1 if bad else 0


def cmd_tables(args) -> int:
    for f in args.results or []:
        if not Path(f).is_file():
            raise InputError(f"{f}: no such results file (a .jsonl file that cpo bench wrote)")
    for p in build_tables(args.results or None, args.out, plots=not args.no_plots):
        print(p)
    return 0
