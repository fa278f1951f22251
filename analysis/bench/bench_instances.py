"""Benchmark of the thesis-profile generator on the 12 thesis grids (not a test).

Each grid runs in a fresh process (so that peak memory is its own), from the voxel file to
the full single-resolution instance (placement, shell and normals, bowl, visibility with
cov_self and cov_min), and prints N, J, accepted poses, nnz, wall time per step and peak
memory. The thesis needed 12,422 s for the visibility pre-processing of one 128^3 vehicle
(Pub2 Table 5, OpenCL on 12 threads).

    python analysis/bench/bench_instances.py [--grids bulldoser_128 ...] [--threads N] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time

from cpo.generators.thesis import thesis_from_grid
from cpo.generators.voxel_io import read_voxels
from cpo.instances.data import data_path

GRIDS = [f"{v}_{s}" for s in (32, 64, 128) for v in ("bulldoser", "JCP", "Mining_Truck", "Scraper")]


def run_one(stem: str, threads: int | None) -> dict:
    import resource

    if threads:
        import numba

        numba.set_num_threads(threads)

    t0 = time.perf_counter()
    grid = read_voxels(data_path(f"voxels/{stem}.vtk"))
    t_load = time.perf_counter() - t0
    inst = thesis_from_grid(grid.occupancy)
    wall = time.perf_counter() - t0
    c = inst.summary()
    return {
        "grid": stem,
        "N": c["n_positions"],
        "J": c["n_points"],
        "candidates": c["n_candidate_poses"],
        "accepted": c["n_poses"],
        "nnz": c["nnz"],
        "occupied": c["n_occupied"],
        "wall_s": round(wall, 3),
        "steps_s": {"load": round(t_load, 4), **inst.meta["timings_s"]},
        "peak_mb": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1),
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--grids", nargs="*", default=GRIDS)
    ap.add_argument("--threads", type=int)
    ap.add_argument("--json", help="also write the rows to this file")
    ap.add_argument("--one", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.one:
        print(json.dumps(run_one(args.one, args.threads)))
        return 0
    # warm the compiled kernels' cache once so that no grid pays for compilation
    subprocess.run(
        [sys.executable, __file__, "--one", "Scraper_32"],
        check=True,
        capture_output=True,
        env=os.environ | {"CPO_PROGRESS": "0"},
    )
    rows = []
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}")
    print(
        "| grid | N | J | candidates | accepted | nnz | load s | place s | shell s | points s | surface s "
        "| visibility s | wall s | peak MB |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for stem in args.grids:
        cmd = [sys.executable, __file__, "--one", stem] + (["--threads", str(args.threads)] if args.threads else [])
        out = subprocess.run(cmd, check=True, capture_output=True, text=True, env=os.environ | {"CPO_PROGRESS": "0"})
        r = json.loads(out.stdout.strip().splitlines()[-1])
        rows.append(r)
        print(
            f"| {r['grid']} | {r['N']} | {r['J']} | {r['candidates']} | {r['accepted']} | {r['nnz']} | "
            + " | ".join(
                f"{r['steps_s'].get(k, 0.0):.2f}"
                for k in ("load", "place", "shell_normals", "control_points", "vehicle_surface", "visibility")
            )
            + f" | {r['wall_s']:.2f} | {r['peak_mb']:.0f} |",
            flush=True,
        )
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(rows, fh, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
