"""``cpo supervoxels``: the thesis's Pub3 supervoxels of a point cloud file."""

from __future__ import annotations

import math
import time
from pathlib import Path

from cpo import api
from cpo.core.errors import InputError
from cpo.core.memory import memory_limit
from cpo.generators.point_clouds import OUT_SUFFIXES, read_cloud, write_labels
from cpo.generators.supervoxels import surface_area


def cmd_supervoxels(args) -> int:

    src = Path(args.cloud)
    out = Path(args.out) if args.out else src.with_name(src.stem + "-supervoxels.ply")
    if out.suffix.lower() not in OUT_SUFFIXES:
        raise InputError(f"--out {out}: expected a .ply or .npy file")
    if out.resolve() == src.resolve():
        raise InputError(f"--out {out}: would replace the input cloud")
    if args.k is not None and args.k < 1:
        raise InputError(f"--k: expected an integer >= 1, got {args.k}")
    if args.resolution is not None and not (math.isfinite(args.resolution) and args.resolution > 0):
        raise InputError(f"--resolution: expected a finite number > 0 (the cloud's units), got {args.resolution}")
    with memory_limit(args.max_memory):
        t0 = time.perf_counter()
        pts, col, nrm = read_cloud(src)
        t_read = time.perf_counter() - t0
        k = args.k
        if k is None:
            k = max(1, round(surface_area(pts) / args.resolution**2)) if args.resolution else 1000
        t1 = time.perf_counter()
        estimated = nrm is None and args.variant == "pub3"  # SLIC-3D needs none
        sv = api.supervoxels(
            pts, None if args.no_color else col, nrm, k, variant=args.variant, radius=args.resolution,
            seed=args.seed, normalizers=args.normalizers,
        )  # fmt: skip
        secs = time.perf_counter() - t1
    what = "colour, normals" if (col is not None and not args.no_color) else "no colour, normals"
    print(
        f"{src.name}: {len(pts):,} points ({what}{' estimated' if estimated else ''}), read in {t_read:.2f} s\n"
        f"  {sv.variant}: {sv.n_clusters:,} supervoxels (asked {sv.k:,}), {sv.n_outliers:,} unassigned, "
        f"radius S = {sv.radius:.4g}, {sv.iterations} rounds, {secs:.2f} s ({len(pts) / max(secs, 1e-9):,.0f} points/s)"
    )
    print(f"  labels: {write_labels(out, pts, sv.labels)}")
    return 0
