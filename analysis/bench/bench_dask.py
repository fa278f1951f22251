"""Benchmark (not a test): grids and a large instance, serial against a LocalCluster.

    python analysis/bench/bench_dask.py [--parts smoke pub2 large] [--workers 2]

smoke: the smoke grid (analysis/grids/smoke.toml), serially (one solver thread per cell)
       and on a LocalCluster of ``--workers`` single-threaded workers, in the same run:
       wall time of each, the ratio, and whether the lines are the same (timings aside);
pub2:  a 24-cell slice of the Pub2 real grid (the four 32^3 vehicles x greedy, rwls and
       lh-rpso with seeds 0 and 1, multires:greedy), likewise; the instances are built
       first, so both runs time the cells only (the cluster's start is reported apart);
large: a bus of cpo's own at the scale of the camera-network literature (mounts every
       ``--spacing`` m with 85 orientations each, bowl points every ``--point-spacing`` m: over
       10^5 candidate poses and 10^5 points; a 60 x 40 degree camera with a 6 m range, so that
       the matrix fits this machine), built serially and on the
       LocalCluster (time, peak memory of the process / of each worker, the matrix's size,
       identical matrices), then greedy and swap local search on it within 60 s each.
"""

from __future__ import annotations

import argparse
import os
import platform
import tempfile
import time
from pathlib import Path

import cpo
from cpo.analysis.dask_grid import local_cluster
from cpo.analysis.harness import Grid, load_grid, open_grid_instance, read_results, same_results
from cpo.generators.pose_blocks import peak_rss

SMOKE = Path(__file__).resolve().parent / "grids" / "smoke.toml"
PUB2_SLICE = {
    "name": "pub2-slice",
    "instances": ["bulldozer-32", "jcb-32", "mining-truck-32", "tractor-scraper-32"],
    "profile": "thesis",
    "methods": ["greedy", "rwls", "lh-rpso", "multires:greedy"],
    "seeds": [0, 1],
    "time_limits": [600],
    "n": 5,
}


def _grid_pair(grid, client, tmp: Path, label: str) -> list[str]:

    t = time.perf_counter()
    serial = cpo.bench(grid, tmp / f"{label}-serial.jsonl", threads=1, progress=False)
    ts = time.perf_counter() - t
    t = time.perf_counter()
    dask = cpo.bench(grid, tmp / f"{label}-dask.jsonl", client=client, progress=False)
    td = time.perf_counter() - t
    a, b = read_results(serial), read_results(dask)
    diff = same_results(a, b)
    return [label, str(len(a)), f"{ts:.1f}", f"{td:.1f}", f"{ts / td:.2f}", "yes" if not diff else f"no ({len(diff)})"]


def grids(parts, workers: int, tmp: Path) -> None:
    from distributed import Client

    todo = []
    if "smoke" in parts:
        g = load_grid(SMOKE)
        todo.append(("smoke", g))
    if "pub2" in parts:
        g = Grid(**{k: tuple(v) if isinstance(v, list) else v for k, v in PUB2_SLICE.items()})
        todo.append(("pub2 slice", g))
    for _, g in todo:
        for name in g.instances:
            open_grid_instance(name, g.profile)  # built once, before the clock
    t = time.perf_counter()
    cluster = local_cluster(workers)
    client = Client(cluster)
    start = time.perf_counter() - t
    print(f"LocalCluster: {workers} workers x 1 thread, started in {start:.1f} s")
    print("| grid | cells | serial s | dask s | speed-up | same lines |")
    print("|---|---|---|---|---|---|")
    try:
        for label, g in todo:
            print("| " + " | ".join(_grid_pair(g, client, tmp, label.replace(" ", "-"))) + " |", flush=True)
    finally:
        client.close()
        cluster.close()


LARGE = {"yaw_step": 7.5, "far": 6.0, "hfov": 60.0, "vfov": 40.0, "cov_min": 20}  # 85 orientations per mount


def large(workers: int, spacing: float, point_spacing: float) -> None:
    from distributed import Client

    # the memory guard estimates about 29 GiB for this build (it assumes no occlusion and every
    # mount kept); the peak measured is printed below
    over = {"spacing": spacing, "point_spacing": point_spacing, "max_memory": "40G", **LARGE}
    t = time.perf_counter()
    serial = cpo.instance("bus-M", folder="bus-large-serial", force=True, **over)
    ts = time.perf_counter() - t
    peak = peak_rss() / 2**20
    c = serial.meta["counts"]
    cluster = local_cluster(workers)
    client = Client(cluster)
    try:
        t = time.perf_counter()
        dask = cpo.instance("bus-M", folder="bus-large-dask", force=True, client=client, **over)
        td = time.perf_counter() - t
    finally:
        client.close()
        cluster.close()
    rep = dask.meta["built_on_dask"]
    A, B = serial.visibility.tocsc(), dask.visibility.tocsc()
    same = A.shape == B.shape and A.nnz == B.nnz and (A.indptr == B.indptr).all() and (A.indices == B.indices).all()
    print(
        f"bus-M, mounts every {spacing} m, bowl points every {point_spacing} m, {LARGE}: {c['n_mounts']} mounts, "
        f"{c['n_candidate_poses']} candidate poses, {c['n_poses']} kept, {c['n_points']} points, nnz {c['nnz']}"
    )
    print("| build | wall s | peak memory MB | blocks |")
    print("|---|---|---|---|")
    print(f"| serial | {ts:.1f} | {peak:.0f} (this process) | 1 |")
    print(f"| dask, {workers} workers | {td:.1f} | {rep['peak_rss_per_worker_mb']} per worker | {rep['blocks']} |")
    print(f"identical matrices: {same}")
    print("| method | coverage % | bound % | time s |")
    print("|---|---|---|---|")
    for m in ("greedy-lazy", "local-search"):
        r = cpo.solve(serial, n=8, method=m, time_limit=60, progress=False)
        J = float(serial.weights.sum())
        print(f"| {m} | {r.coverage_pct:.2f} | {100 * r.bound / J:.2f} ({r.bound_source}) | {r.time_s:.1f} |")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--parts", nargs="*", default=["smoke", "pub2", "large"])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--spacing", type=float, default=0.3)
    ap.add_argument("--point-spacing", type=float, default=0.06)
    a = ap.parse_args(argv)
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores")
    with tempfile.TemporaryDirectory() as tmp:
        if {"smoke", "pub2"} & set(a.parts):
            grids(a.parts, a.workers, Path(tmp))
    if "large" in a.parts:
        large(a.workers, a.spacing, a.point_spacing)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
