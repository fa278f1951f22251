"""Benchmark (not a test): continuous camera orientation against a well-solved discrete model.

    python analysis/bench/bench_continuous.py [--parts certified users pub4] [--time-limit 600] [--gap 0.01]

certified: on the physical profile (dozer, car-M, van-M, truck-M, bus-M, bulldozer-mesh;
           n = 5) the discrete optimum over the instance's default orientation grid (HiGHS,
           proven), the certified continuous optimum of ``refine`` (lower and upper bound,
           gap) and the times -> results/tables/continuous_vs_discrete.md;
users:     refine on multi-part truck, fire-engine and bus meshes (8-12 m) made here and read
           as a user's GLB files -> results/tables/continuous_users.md;
pub4:      the thesis's continuous model (pub4 profile) on the bulldozer mesh and cpo's own
           vehicles: FST-PSO (the paper's settings), BO (the paper's steps within the time
           limit), CMA-ES and the discrete baseline (method B: the exact MIP over the model's
           grid of valid cameras), under the literal validity rule and the repair rule, beside
           Pub4's published rows -> results/tables/pub4_table1.md, pub4_table2.md.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

import cpo
from cpo.analysis.thesis_results import read_table
from cpo.core.atomic import atomic_write_text
from cpo.core.paths import results_dir

CERTIFIED = ["dozer", "car-M", "van-M", "truck-M", "bus-M", "bulldozer-mesh"]
PUB4 = ["bulldozer-mesh", "dozer", "car-M", "bus-M"]


def _write(out: Path, name: str, title: str, intro: str, header: list[str], rows: list[list]) -> Path:

    md = [f"## {title}", "", intro, "", "| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    md += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return atomic_write_text(out / f"{name}.md", "\n".join(md) + "\n")


def certified(out: Path, limit: float, names, gap: float = 0.01) -> Path:

    rows = []
    header = [
        "instance",
        "grid optimum % (gap 1e-4)",
        "continuous design %",
        "upper bound %",
        "gap %",
        "gain points (design - grid optimum)",
        "time s",
    ]
    print("| " + " | ".join(header) + " |")
    print("|" + "---|" * len(header))
    for name in names:
        inst = cpo.instance(name)
        J = float(inst.weights.sum())
        # the grid's optimum proven at cpo's default gap, not refine's inner solve at the run's own gap
        grid = cpo.solve(inst, cpo.MaxCoverage(n=5), "highs", gap=1e-4)
        t = time.perf_counter()
        r = cpo.solve(inst, cpo.MaxCoverage(n=5, continuous=True), "refine", time_limit=limit, gap=gap)
        wall = time.perf_counter() - t
        d = grid.objective
        row = [
            name,
            f"{100 * d / J:.2f} ({d:.0f}, {grid.status.value})",
            f"{r.coverage_pct:.2f} ({r.objective:.0f}, {r.status.value})",
            f"{100 * r.bound / J:.2f} ({r.bound:.0f})",
            f"{100 * r.gap:.2f}",
            f"{r.objective - d:+.0f}",
            f"{wall:.0f}",
        ]
        rows.append(row)
        print("| " + " | ".join(row) + " |", flush=True)
    return _write(
        out,
        "continuous_vs_discrete",
        "Continuous orientation against the discrete optimum (physical profile)",
        f"n = 5; grid: the optimum over the instance's poses (yaw +-60 every 15, pitch 10-70 every 15 degrees), "
        f"HiGHS at relative gap 1e-4; continuous: `refine` (yaw and pitch free in the same box, same mounts, "
        f"camera and lines of sight, and the grid's filters: every camera sees cov_min points and the vehicle "
        f"fills at most self_max_fraction of its image), requested gap {gap:g}: the design column is the "
        f"design found (a lower bound on the continuous optimum, which lies between it and the upper bound, "
        f"the inflated-FoV relaxation); limit {limit:g} s per instance (whole solve); machine "
        f"{platform.machine()}, {os.cpu_count()} cores.",
        header,
        rows,
    )


def _box(size, at):
    import trimesh

    b = trimesh.creation.box(size)
    b.apply_translation(at)
    return b


def _wheels(xs, half_track: float, r: float, width: float) -> dict:
    import numpy as np
    import trimesh

    out = {}
    for i, x in enumerate(xs):
        for side, y in (("l", half_track), ("r", -half_track)):
            w = trimesh.creation.cylinder(r, width, sections=24)
            w.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, (1, 0, 0)))
            w.apply_translation((x, y, r))
            out[f"wheel_{i}{side}"] = w
    return out


def user_vehicles() -> dict[str, dict]:
    """Multi-part vehicles as a user's CAD would bring them (z up, metres, +x forward): an
    8 m box truck, a 10 m fire engine with its ladder, a 12 m city bus with mirrors."""
    truck = {
        "cab": _box((2.0, 2.45, 2.4), (3.0, 0, 1.95)),
        "chassis": _box((7.6, 2.2, 0.4), (0.2, 0, 0.95)),
        "cargo_box": _box((5.4, 2.5, 2.7), (-0.9, 0, 2.5)),
        **_wheels((3.0, -1.8, -3.0), 1.05, 0.5, 0.4),
    }
    fire = {
        "cab": _box((2.4, 2.5, 2.5), (3.7, 0, 2.0)),
        "body": _box((7.2, 2.5, 2.2), (-1.1, 0, 2.1)),
        "lockers": _box((6.0, 2.6, 1.2), (-1.3, 0, 1.4)),
        "ladder": _box((9.0, 0.8, 0.3), (-0.5, 0, 3.6)),
        "ladder_turntable": _box((1.2, 1.2, 0.4), (-4.0, 0, 3.3)),
        **_wheels((3.7, -2.2, -3.6), 1.05, 0.55, 0.45),
    }
    bus = {
        "body": _box((12.0, 2.55, 2.75), (0, 0, 1.725)),
        "roof_unit": _box((3.0, 1.6, 0.3), (1.0, 0, 3.25)),
        "mirror_l": _box((0.15, 0.35, 0.4), (5.9, 1.45, 2.4)),
        "mirror_r": _box((0.15, 0.35, 0.4), (5.9, -1.45, 2.4)),
        **_wheels((4.0, -3.0), 1.05, 0.5, 0.4),
    }
    return {"box-truck-8m": truck, "fire-engine-10m": fire, "city-bus-12m": bus}


def users(out: Path, limit: float, gap: float) -> Path:
    """refine on users' meshes: each generated vehicle written as a multi-part GLB and read
    back as a user's file (``cpo.instance(mesh=...)``, the physical profile's defaults)."""
    import tempfile

    import trimesh

    rows = []
    header = ["vehicle", "extents m", "mounts", "grid optimum %", "continuous design %", "upper bound %", "gap %",
              "status", "time s"]  # fmt: skip
    print("| " + " | ".join(header) + " |")
    print("|" + "---|" * len(header))
    with tempfile.TemporaryDirectory(prefix="cpo-users-") as tmp:
        for name, parts in user_vehicles().items():
            sc = trimesh.Scene()
            for part, m in parts.items():
                sc.add_geometry(m, node_name=part, geom_name=f"{part}_mesh")
            path = Path(tmp) / f"{name}.glb"
            sc.export(path)
            inst = cpo.instance(mesh=path, up="z")
            J = float(inst.weights.sum())
            grid = cpo.solve(inst, cpo.MaxCoverage(n=5), "highs", gap=1e-4)
            t = time.perf_counter()
            r = cpo.solve(inst, cpo.MaxCoverage(n=5, continuous=True), "refine", time_limit=limit, gap=gap)
            wall = time.perf_counter() - t
            ext = " x ".join(f"{e:.2f}" for e in inst.meta["frame"]["vehicle_extents_m"])
            row = [
                name,
                ext,
                inst.positions.num_rows,
                f"{100 * grid.objective / J:.2f} ({grid.status.value})",
                f"{r.coverage_pct:.2f} ({r.objective:.0f})",
                f"{100 * r.bound / J:.2f} ({r.bound:.0f})",
                f"{100 * r.gap:.2f}",
                r.status.value,
                f"{wall:.0f}",
            ]
            rows.append(row)
            print("| " + " | ".join(str(c) for c in row) + " |", flush=True)
    return _write(
        out,
        "continuous_users",
        "Continuous orientation on users' meshes (multi-part GLB files, physical profile defaults)",
        f"n = 5; refine with requested gap {gap:g} and limit {limit:g} s (whole solve); the grid optimum by "
        f"HiGHS at 1e-4; vehicles made here with trimesh (analysis/bench/bench_continuous.py: user_vehicles); "
        f"machine {platform.machine()}, {os.cpu_count()} cores.",
        header,
        rows,
    )


def pub4(out: Path, limit: float, names, runs: int) -> list[Path]:

    t1 = {r["instance"]: r for r in read_table("pub4_table1_continuous.csv")}
    t2 = read_table("pub4_table2_continuous_vs_discrete.csv")
    written = []
    for table, methods in ((1, ("fst-pso", "bo", "cma", "highs")), (2, ("fst-pso", "cma", "highs"))):
        rows = []
        for name in names:
            for validity in ("literal", "repair"):
                inst = cpo.instance(name, profile="pub4", table=table, validity=validity)
                n = inst.meta["params"]["n"]
                J = inst.n_points
                for m in methods:
                    if m == "highs" and validity == "repair":
                        continue  # the grid holds valid cameras only: the same under both rules
                    kw = {"runs": runs} if m == "fst-pso" else {}
                    t = time.perf_counter()
                    r = cpo.solve(inst, cpo.MaxCoverage(n=n, continuous=m != "highs"), m, time_limit=limit, **kw)
                    wall = time.perf_counter() - t
                    cov = f"{r.coverage_pct:.2f}" if r.has_solution else "no valid configuration"
                    rows.append(
                        [
                            name,
                            validity if m != "highs" else "valid grid",
                            m,
                            cov,
                            f"{wall:.0f}",
                            r.extra.get("evaluations", "-"),
                            J,
                        ]
                    )
                    print(f"table {table}: {rows[-1]}", flush=True)
        if table == 1:
            pub = t1.get("25", {})
            intro = (
                f"Pub4 Table I: N = 4, a 90 x 90 degree view. Published row 25 (8,986 triangles, heavy vehicle; "
                f"probably the public bulldozer mesh): FST-PSO {pub.get('coverage_FSTPSO')} % in "
                f"{pub.get('time_FSTPSO_s')} s, BO {pub.get('coverage_BO')} % in {pub.get('time_BO_s')} s. "
                f"Published over all 50 meshes: FST-PSO mean 93.2 %, BO mean 78.7 %. cpo: the bulldozer mesh "
                f"normalized to 6.5 m (r = sqrt(2) max of the full extents), control points every r/12 on the "
                f"annulus r..2r; FST-PSO {runs} runs of 30 x 100; BO 50 random + 300 guided steps or the limit; "
                f"highs = method B, the proven optimum over the model's grid of valid cameras (theta every 15, "
                f"phi every 15 degrees, 5 heights). literal = the paper's rule (a camera with a mesh vertex in "
                f"its view makes the configuration worth 0), repair = invalid cameras replaced by nearby valid "
                f"ones. Limit {limit:g} s per run; machine {platform.machine()}, {os.cpu_count()} cores."
            )
        else:
            cont = sum(float(r["coverage_continuous"]) for r in t2) / len(t2)
            disc = sum(float(r["coverage_discrete"]) for r in t2) / len(t2)
            intro = (
                f"Pub4 Table II: N = 5, a 75 x 56.25 degree view, continuous against discrete. Published means "
                f"over its meshes: continuous {cont:.1f} %, discrete {disc:.1f} % (its discrete model: Pub2's "
                f"voxel model with about 14 degree steps and LH-RPSO). cpo: the same camera model on both sides "
                f"(the discrete side is the exact MIP over the model's grid of valid cameras). Limit {limit:g} s."
            )
        written.append(
            _write(
                out,
                f"pub4_table{table}",
                f"Pub4 Table {'I' if table == 1 else 'II'} — the continuous model",
                intro,
                ["vehicle", "validity", "method", "coverage %", "time s", "evaluations", "J"],
                rows,
            )
        )
    return written


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--parts", nargs="*", default=["certified", "pub4"])
    ap.add_argument("--time-limit", type=float, default=600.0)
    ap.add_argument("--instances", nargs="*")
    ap.add_argument("--gap", type=float, default=0.01, help="refine's requested relative gap (certified part)")
    ap.add_argument("--runs", type=int, default=10, help="FST-PSO runs (best of)")
    ap.add_argument("--out", default=None)
    args = ap.parse_args(argv)
    os.environ.setdefault("CPO_PROGRESS", "0")

    out = Path(args.out) if args.out else results_dir() / "tables"
    out.mkdir(parents=True, exist_ok=True)
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores")
    if "certified" in args.parts:
        print(certified(out, args.time_limit, args.instances or CERTIFIED, args.gap))
    if "users" in args.parts:
        print(users(out, args.time_limit, args.gap))
    if "pub4" in args.parts:
        for p in pub4(out, args.time_limit, args.instances or PUB4, args.runs):
            print(p)
    return 0


if __name__ == "__main__":
    sys.exit(main())
