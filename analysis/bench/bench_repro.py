"""Reproducibility: the same command, run several times on a quiet machine and several times
beside CPU hogs (other processes spinning on every core's worth of work), must write the
same Result apart from its timings (``Result.untimed()``); a smoke grid run serially and on
a two-worker Dask cluster must give the same lines.

    python analysis/bench/bench_repro.py [--runs 3] [--hogs 2] [--only dozer,crane]

Prints one row per command: runs, identical or not (and what differs), the poses the LP
fixing kept, wall seconds quiet and beside the hogs (this machine).
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import cpo
from cpo.analysis.harness import read_results, same_results
from cpo.solvers.result import differences, untimed

CPO = [sys.executable, "-m", "cpo.cli"]
COMMANDS = {
    "dozer": ["solve", "--time-limit", "600"],  # what `make solve` runs
    "bulldozer-128": ["solve", "bulldozer-128", "--time-limit", "600"],
    "car-M local-search": ["solve", "car-M", "--profile", "thesis", "--solver", "local-search"],
    "crane greedy": ["solve", "bogaerts-crane", "--solver", "greedy"],
    "car-S refine": ["solve", "car-S", "--model", "max-coverage-continuous", "--solver", "refine"],
}


def _hog(stop) -> None:
    x = 0
    while not stop.is_set():
        for _ in range(100_000):
            x = (x * 1103515245 + 12345) % 2147483648


class Hogs:
    """``n`` processes busy on the CPU while the block runs."""

    def __init__(self, n: int):
        self.n = n

    def __enter__(self):
        self.stop = mp.Event()
        self.procs = [mp.Process(target=_hog, args=(self.stop,), daemon=True) for _ in range(self.n)]
        for p in self.procs:
            p.start()
        return self

    def __exit__(self, *exc):
        self.stop.set()
        for p in self.procs:
            p.join(timeout=5)
            if p.is_alive():
                p.kill()


def _run(args: list[str], out: Path) -> tuple[dict, float]:
    t = time.perf_counter()
    cmd = [*CPO, *args, "--json", str(out), "--out", str(out.parent), "--no-picture", "--no-scene", "--quiet"]
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed ({p.returncode}):\n{p.stderr[-2000:]}")
    return json.loads(out.read_text()), time.perf_counter() - t


def _kept(r: dict):
    red = r.get("extra", {}).get("reductions") or {}
    return red.get("lp_fixing", {}).get("kept_poses") if isinstance(red, dict) else None


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=3, help="runs quiet and runs beside the hogs, each")
    ap.add_argument("--hogs", type=int, default=2)
    ap.add_argument("--only", default="", help="comma-separated command names (default: all, and the grid)")
    ap.add_argument("--no-grid", action="store_true")
    args = ap.parse_args(argv)

    only = [s for s in args.only.split(",") if s]
    print(f"# reproducibility: {args.runs} runs quiet, {args.runs} beside {args.hogs} CPU hogs")
    print(f"# {platform.machine()}, {mp.cpu_count()} cores, Python {platform.python_version()}")
    print("| command | runs | identical | fixing kept | objective | bound | status | wall s quiet | wall s hogs |")
    print("|---|---|---|---|---|---|---|---|---|")
    bad = 0
    with tempfile.TemporaryDirectory() as tmp:
        for name, cmd in COMMANDS.items():
            if only and name not in only:
                continue
            results, quiet, busy = [], [], []
            for i in range(2 * args.runs):
                hogs = i >= args.runs
                out = Path(tmp) / f"{name.replace(' ', '_')}-{i}.json"
                if hogs:
                    with Hogs(args.hogs):
                        r, wall = _run(cmd, out)
                else:
                    r, wall = _run(cmd, out)
                (busy if hogs else quiet).append(wall)
                results.append(r)
            first = untimed(results[0])
            diffs = [d for r in results[1:] for d in differences(first, untimed(r))]
            kept = sorted({str(_kept(r)) for r in results})
            bad += bool(diffs)
            print(
                f"| {name} | {len(results)} | {'yes' if not diffs else 'NO: ' + '; '.join(diffs[:3])} | "
                f"{', '.join(kept)} | {results[0]['objective']} | {results[0]['bound']} | {results[0]['status']} | "
                f"{' / '.join(f'{w:.1f}' for w in quiet)} | {' / '.join(f'{w:.1f}' for w in busy)} |",
                flush=True,
            )
        if not args.no_grid and (not only or "grid" in only):
            bad += _grid(Path(tmp), args.hogs)
    return 1 if bad else 0


def _grid(tmp: Path, hogs: int) -> int:
    """The smoke grid serially (beside the hogs) and on a two-worker LocalCluster (quiet)."""

    grid = Path(__file__).resolve().parent / "grids" / "smoke.toml"
    t = time.perf_counter()
    with Hogs(hogs):
        serial = cpo.bench(grid, tmp / "serial.jsonl", threads=1, progress=False)
    t_serial = time.perf_counter() - t
    t = time.perf_counter()
    dask = cpo.bench(grid, tmp / "dask.jsonl", dask="local", workers=2, progress=False)
    t_dask = time.perf_counter() - t
    a, b = read_results(serial), read_results(dask)
    diffs = same_results(a, b)
    print(
        f"| smoke grid, serial beside the hogs vs Dask (2 workers) | {len(a)} + {len(b)} lines | "
        f"{'yes' if not diffs else 'NO: ' + '; '.join(diffs[:3])} | | | | | {t_dask:.1f} (Dask) | {t_serial:.1f} |"
    )
    return bool(diffs)


if __name__ == "__main__":
    raise SystemExit(main())
