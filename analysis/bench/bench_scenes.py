"""Benchmark (not a test): the two experiments of Bogaerts et al. 2019 rebuilt on cpo's own
scenes (:mod:`cpo.generators.scenes`) at the paper's scale, with greedy (the paper's method),
lazy greedy, swap local search and the exact MIP with its proven bound.

    python analysis/bench/bench_scenes.py [--parts office crane] [--variants bogaerts-office
        bogaerts-office-40k] [--mip-time 600] [--mip-qualities 60] [--crane-mip-time 120]
        [--out DIR]

office: for the 10,000- and the 40,000-viewpoint office, the whole command `cpo solve NAME
        --method greedy` in a fresh process with an empty instance cache (build from nothing,
        greedy, the dense 0.1 m evaluation, the outputs: wall and peak memory, the target 4
        GB), then greedy, lazy greedy, swap search and HiGHS (after --mip-time seconds, with
        its bound) on the optimization samples and on the dense evaluation sampling, side by
        side with the paper's greedy (74 % at 10 k, 77 % at 40 k);
crane:  60 random s_1 > ... > s_6 qualities; for each, greedy, lazy greedy and local search
        (value, time); the cross-evaluation table of the paper's Fig. 6 (the design found
        for quality i, scored under quality j, in % of the best design for j) and each
        design's coverage; the exact method (HiGHS) on the first --mip-qualities qualities
        (60), --crane-mip-time seconds each (120): status, bound, time and whether the LP
        bound alone or the MIP over the poses the LP fixing kept proved it.

Writes DIR/scenes.md (the tables), DIR/crane_cross.csv, DIR/scenes.json and pictures of the
office designs (swap search, HiGHS) and of the crane's first local-search design. The
instances are built once into DIR/instances (CPO_INSTANCE_DIR).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import cpo
from cpo.analysis.pictures import result_picture
from cpo.analysis.scene_eval import evaluate_dense
from cpo.core.atomic import atomic_write_text as write_text
from cpo.core.quality import random_decreasing
from cpo.generators.rules import rule_of
from cpo.generators.scene import evaluation_points, spec_of
from cpo.solvers.local_search import objective

PAPER_GREEDY = {"bogaerts-office": 74.0, "bogaerts-office-40k": 77.0}  # % of the dense samples seen by > 1


def _fresh_command(name: str) -> dict:
    """`cpo solve NAME --method greedy` in a new process with an empty instance cache: its
    wall time, peak memory (the child's maximum resident set) and Result."""
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ, CPO_INSTANCE_DIR=tmp, CPO_PROGRESS="0")
        out = Path(tmp) / "r.json"
        argv = ["cpo", "solve", name, "--method", "greedy", "--quiet", "--no-scene", "--out", tmp, "--json", str(out)]
        code = (  # the command itself, then its own peak resident memory on the last line
            "import runpy, sys\n"
            f"sys.argv = {argv!r}\n"
            "try:\n    runpy.run_module('cpo', run_name='__main__')\n"
            "finally:\n    from cpo.generators.pose_blocks import peak_rss  # VmHWM: this process's own\n"
            "    print('PEAK', peak_rss() // 2**20, flush=True)\n"
        )
        t = time.perf_counter()
        # run from the empty folder: a checkout's own cpo/ folder must not shadow the installed package
        p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, cwd=tmp)
        wall = time.perf_counter() - t
        peaks = [line.split()[1] for line in p.stdout.splitlines() if line.startswith("PEAK ")]
        peak_mb = int(peaks[-1]) if peaks else -1
        if p.returncode != 0 or not out.is_file():
            return {"error": (p.stdout + p.stderr)[-800:]}
        res = json.loads(out.read_text())
    return {
        "wall_s": round(wall, 1),
        "peak_mb": peak_mb,
        "objective": res["objective"],
        "dense": res["extra"].get("dense_evaluation"),
        "timings_s": res["timings_s"],
    }


def _row(cells) -> str:
    return "| " + " | ".join(str(c) for c in cells) + " |"


def office(args, out: list[str], record: dict) -> None:

    out.append("\n## Office: 25 ceiling cameras, free space seen by >= 2 cameras (the paper: by more than one)\n")
    out.append(
        "cpo's reconstruction of a partitioned 40 x 40 x 3 m office (1,600 m2; the paper publishes its floor plan "
        "only as a figure, so the walls, rooms and furniture are cpo's own and the numbers follow the paper's "
        "experiment without being its figures). Camera: 90 deg horizontal at 2:1 (53.13 deg vertical), range "
        "0.1-60 m (no cap inside the office). Optimization samples: the free space on a 0.4 m grid; evaluation: "
        "the paper's 0.1 m grid.\n"
    )
    out.append(
        "| viewpoints | method | status | seen >= 2, opt. samples % | bound % | gap % | bound from "
        "| seen >= 2, dense grid % | seen >= 1, dense % | the paper's greedy % | solve s | total s |"
    )
    out.append("|---|---|---|---|---|---|---|---|---|---|---|---|")
    rows, notes = [], []
    for name in args.variants:
        fresh = _fresh_command(name)
        record.setdefault("office_fresh", {})[name] = fresh
        inst = cpo.instance(name)
        c = inst.meta["counts"]
        dense = fresh.get("dense") or {}
        notes.append(
            f"* `{name}`: {c['n_positions']:,} viewpoints ({c['n_mounts_in_solids']:,} of {c['n_mounts_sampled']:,} "
            f"sampled inside walls, lintels or pillars dropped) x {c['n_points']:,} optimization samples, "
            f"{c['nnz']:,} visible pairs ({c['n_pairs_occluded']:,} of {c['n_pairs_in_view']:,} pairs in view "
            f"occluded). The whole command `cpo solve {name} --method greedy` in a fresh process with an empty "
            f"cache (build, greedy, the dense evaluation of {dense.get('n_points', 0):,} samples at "
            f"{dense.get('spacing_m')} m, the JSON and the "
            f"picture): **{fresh.get('wall_s')} s wall, peak {fresh.get('peak_mb')} MB** (target 4 GB)"
            + (f"; error: {fresh['error']}" if "error" in fresh else "")
            + "."
        )
        print(notes[-1], flush=True)
        model = cpo.api.scene_model(inst)
        dense_pts = evaluation_points(spec_of(inst), rule_of(inst).caster)
        total = float(inst.weights.sum())
        for method in args.methods:
            kw = {"params": {"mip_lp_solver": "ipm"}} if method == "highs" else {}
            limit = args.mip_time if method == "highs" else 600.0
            r = cpo.solve(inst, model, method, time_limit=limit, **kw)
            d = evaluate_dense(inst, r.cameras, points=dense_pts)
            row = [
                f"{c['n_positions']:,}",
                method,
                r.status,
                f"{100 * r.objective / total:.2f}",
                f"{100 * r.bound / total:.2f}" if r.bound is not None else "-",
                "-" if r.gap is None else f"{100 * r.gap:.2f}",
                r.bound_source or "-",
                f"**{d['seen_2_pct']:.2f}**",
                f"{d['seen_1_pct']:.2f}",
                (f"{PAPER_GREEDY[name]:g}" if name in PAPER_GREEDY else "-") if method == "greedy" else "",
                f"{r.timings_s.get('solve', r.time_s):.1f}",
                f"{r.time_s:.1f}",
            ]
            rows.append(_row(row))
            print(rows[-1], flush=True)
            if method in ("local-search", "highs"):
                result_picture(inst, r, Path(args.out) / f"{name}-{method}.png")
            record.setdefault("office", []).append(
                {
                    "instance": name,
                    "method": method,
                    "result": {k: v for k, v in r.to_dict().items() if k != "cameras"},
                    "dense": d,
                }
            )
    out += [*rows, "", *notes]


def _crane_exact(args, inst, qs, ls, out: list[str], record: dict) -> None:
    """The crane's exact rows: HiGHS on the first qualities beside the local search's values ``ls``."""
    Q = len(qs)
    out.append(
        f"\nExact (HiGHS, IPM for the MIP's LPs; gap 1e-4, {args.crane_mip_time:.0f} s each) on the first "
        f"{min(args.mip_qualities, Q)} qualities; 'proof': the LP bound by cutting planes alone, or the MIP over "
        "the poses the LP fixing kept:\n"
    )
    out.append("| quality | local search | exact | bound | gap % | status | time s | proof | poses kept |")
    out.append("|---|---|---|---|---|---|---|---|---|")
    exact_t, proven = [], 0
    for i in range(min(args.mip_qualities, Q)):
        model = cpo.KCoverage(n=10, view_values=qs[i].values)
        r = cpo.solve(inst, model, "highs", time_limit=args.crane_mip_time, params={"mip_lp_solver": "ipm"})
        fixing = r.extra.get("reductions", {}).get("lp_fixing") or {}
        proof = "MIP" if "solve" in r.timings_s else "LP bound"
        exact_t.append(r.time_s)
        proven += r.status == "optimal"
        cells = [qs[i].name, f"{ls[i]:.1f}", f"{r.objective:.1f}", f"{r.bound:.1f}", f"{100 * (r.gap or 0):.4f}"]
        cells += [r.status, f"{r.time_s:.1f}", proof, f"{fixing.get('kept_poses', '-')} / {fixing.get('of', '-')}"]
        out.append(_row(cells))
        print(out[-1], flush=True)
        record.setdefault("crane_mip", []).append({k: v for k, v in r.to_dict().items() if k != "cameras"})
    if exact_t:
        out.append(
            f"\nProven optimal: {proven} of {len(exact_t)}; time per quality: mean {np.mean(exact_t):.1f} s, "
            f"median {np.median(exact_t):.1f} s, max {max(exact_t):.1f} s."
        )


def crane(args, out: list[str], record: dict) -> None:

    inst = cpo.instance("bogaerts-crane")
    A, w = inst.visibility, inst.weights
    c = inst.meta["counts"]
    out.append("\n## Crane: 10 cameras on 2 beams x 20 mounts x 15 orientations, 60 random qualities\n")
    out.append(
        f"Instance: {c['n_poses']} candidates, {c['n_points']:,} samples (the yard on a 0.55 m grid + 16,000 "
        "drawn at random in the aisles), "
        f"{c['nnz']:,} visible pairs."
    )
    qs = [random_decreasing(i) for i in range(args.qualities)]
    designs, times = [], {"greedy": [], "greedy-lazy": [], "local-search": []}
    vals = {k: [] for k in times}
    bound_s: list[float] = []
    gaps = {k: [] for k in times}
    for q in qs:
        model = cpo.KCoverage(n=10, view_values=q.values)
        for method in times:
            r = cpo.solve(inst, model, method, time_limit=60.0)
            times[method].append(r.timings_s.get("solve", r.time_s))
            gaps[method].append(100.0 * (r.gap or 0.0))
            bound_s.append(r.timings_s.get("bound", 0.0))
            vals[method].append(r.objective)
            if method == "local-search":
                designs.append([cam.pose_id for cam in r.cameras])
                if not designs[:-1]:
                    result_picture(inst, r, Path(args.out) / "crane-local-search-q0.png")
    Q = len(qs)
    cross = np.array([[objective(A, w, designs[i], qs[j].marginals) for j in range(Q)] for i in range(Q)])
    best = cross.max(axis=0)  # the best design found for quality j, over all designs
    rel = 100.0 * cross / best[None, :]
    cover = [100.0 * float(w[np.asarray(A[:, d].sum(axis=1)).ravel() > 0].sum()) / float(w.sum()) for d in designs]
    out_dir = Path(args.out)
    np.savetxt(out_dir / "crane_cross.csv", rel, delimiter=",", fmt="%.4f")
    g, lz, ls = (np.asarray(vals[k]) for k in ("greedy", "greedy-lazy", "local-search"))
    out.append(
        "\n| method | mean solve s | max solve s | value vs local search: mean % | min % "
        "| gap to the tightest bound (LP by cutting planes, Lagrangian) %: mean | max |"
    )
    out.append("|---|---|---|---|---|---|---|")
    for k, v in (("greedy", g), ("greedy-lazy", lz), ("local-search", ls)):
        t, gp = np.asarray(times[k]), np.asarray(gaps[k])
        cells = [k, f"{t.mean():.2f}", f"{t.max():.2f}", f"{100 * (v / ls).mean():.3f}", f"{100 * (v / ls).min():.3f}"]
        out.append(_row([*cells, f"{gp.mean():.3f}", f"{gp.max():.3f}"]))
    out.append(
        f"\n(solve time only; each quality's heuristic bound, computed once and shared by the three, took "
        f"{max(bound_s):.1f} s at most.)"
    )
    off = rel[~np.eye(Q, dtype=bool)]
    out.append(
        f"\nCross-evaluation (Fig. 6; {Q} x {Q}, crane_cross.csv): the local-search design for quality i scored "
        f"under quality j, in % of the best design for j: diagonal min {rel.diagonal().min():.3f} %, off-diagonal "
        f"mean {off.mean():.3f} %, min {off.min():.3f} %. Coverage (seen by >= 1) of the {Q} designs: "
        f"{min(cover):.2f} .. {max(cover):.2f} %; designs that differ: {len({tuple(sorted(d)) for d in designs})}."
    )
    _crane_exact(args, inst, qs, ls, out, record)
    record["crane"] = {"values": {k: list(map(float, v)) for k, v in vals.items()}, "times": times, "coverage": cover}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--parts", nargs="*", default=["office", "crane"], choices=["office", "crane"])
    ap.add_argument("--variants", nargs="*", default=list(PAPER_GREEDY), help="office: the catalog's office entries")
    ap.add_argument("--methods", nargs="*", default=["greedy", "greedy-lazy", "local-search", "highs"])
    ap.add_argument("--mip-time", type=float, default=600.0, help="office: seconds for each exact MIP")
    ap.add_argument("--qualities", type=int, default=60, help="crane: number of random qualities")
    ap.add_argument("--mip-qualities", type=int, default=60, help="crane: qualities also solved exactly")
    ap.add_argument("--crane-mip-time", type=float, default=120.0, help="crane: seconds for each exact solve")
    ap.add_argument("--out", default="results/bench-scenes")
    args = ap.parse_args(argv)
    os.environ.setdefault("CPO_PROGRESS", "0")
    Path(args.out).mkdir(parents=True, exist_ok=True)
    os.environ.setdefault("CPO_INSTANCE_DIR", str(Path(args.out).resolve() / "instances"))
    out = [
        "# Scenes of Bogaerts et al. 2019, rebuilt",
        f"\nmachine: {platform.machine()}, {os.cpu_count()} cores; {time.strftime('%Y-%m-%d %H:%M')}",
    ]
    record: dict = {}
    if "office" in args.parts:
        office(args, out, record)
    if "crane" in args.parts:
        crane(args, out, record)
    text = "\n".join(out) + "\n"

    write_text(Path(args.out) / "scenes.md", text)
    write_text(Path(args.out) / "scenes.json", json.dumps(record, indent=1, default=str))
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
