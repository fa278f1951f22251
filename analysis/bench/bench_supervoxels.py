"""Benchmark (not a test): the experiment of Pub3 (Puligandla & Loncaric 2022) on cpo's
labelled RGB-D scans (:mod:`cpo.generators.rgbd_scans`; NYU Depth V2 cannot be downloaded
here): the four metrics against the number of supervoxels for the Pub3 method, VCCS (PCL)
and SLIC-3D at the paper's supervoxel resolutions, with their run times.

    python analysis/bench/bench_supervoxels.py [--scans 120] [--size 320x240] [--workers 2]
        [--resolutions 0.10 0.11 ...] [--out DIR] [--replot]

(about 21 minutes on a 2-core machine with the defaults; ``--size 640x480 --scans 40``, the
paper's image size, about 34 minutes)

For every scan and resolution r: VCCS with seed resolution r (PCL's defaults otherwise,
voxel 0.008 m); its supervoxel count K' is given as K to Pub3 (both distance readings,
"squared" -- cpo's default -- and "as-written", see :mod:`cpo.generators.supervoxels`)
and to SLIC-3D, as the paper gives VCCS's count to its method. Normals for Pub3 and SLIC-3D
are estimated with open3d (30 neighbours) and their time is counted in Pub3's; VCCS
estimates its own. Each worker process runs single-threaded (NUMBA_NUM_THREADS=1), so the
times compare one core each.

Writes DIR/runs.jsonl (one line per scan, resolution and method), DIR/supervoxels.md (the
table by resolution, the binned table as the paper plots it -- counts rounded to the
nearest 100, a bin shown when >= 30 scans contribute -- and the paper's claims checked),
DIR/fig4.png (four panels: recall, undersegmentation error, compactness, contour density
against the number of supervoxels) and DIR/fig5.png (one scan's supervoxels by method).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import numpy as np

from cpo.analysis.supervoxel_baselines import vccs, vccs_program
from cpo.analysis.supervoxel_metrics import boundary_map, graph, metrics_2d, metrics_3d
from cpo.core.atomic import atomic_write_text as write_text
from cpo.generators import rgbd_scans
from cpo.generators.supervoxels import estimate_normals, supervoxels

RESOLUTIONS = (0.10, 0.11, 0.12, 0.13, 0.14, 0.16, 0.18, 0.20, 0.25, 0.35)  # the paper's, metres
METHODS = ("pub3", "pub3-as-written", "vccs", "slic3d")
METRICS = ("recall", "ue", "compactness", "contour_density")
LABELS = {"recall": "boundary recall", "ue": "undersegmentation error", "compactness": "compactness",
          "contour_density": "contour density"}  # fmt: skip
MIN_SCANS_PER_BIN = 30
_WARM: list = []


def _one(args: tuple) -> list[dict]:
    """Every method at every resolution on one scan (run in a worker)."""
    scan, resolutions = args
    xyz, col, _, _ = scan.cloud()
    if not _WARM:  # compile (or load) the numba kernels before anything is timed
        supervoxels(xyz[:2000], col[:2000], None, k=10)
        _WARM.append(True)
    g = graph(xyz)
    t = time.perf_counter()
    nrm = estimate_normals(xyz)
    t_normals = time.perf_counter() - t
    rows = []
    for r in resolutions:
        v = vccs(xyz, col, r)
        k = max(v.n_clusters, 1)
        runs = {"vccs": (v.labels, v.seconds)}
        t = time.perf_counter()
        p = supervoxels(xyz, col, nrm, k=k, seed=0)
        runs["pub3"] = (p.labels, time.perf_counter() - t + t_normals)
        t = time.perf_counter()
        q = supervoxels(xyz, col, nrm, k=k, seed=0, normalizers="as-written")
        runs["pub3-as-written"] = (q.labels, time.perf_counter() - t + t_normals)
        t = time.perf_counter()
        s = supervoxels(xyz, None, nrm, k=k, variant="slic3d")
        runs["slic3d"] = (s.labels, time.perf_counter() - t)
        for name, (labels, secs) in runs.items():
            m = metrics_2d(scan.labels, scan.image(labels), scan.valid)
            m3 = metrics_3d(g, scan.labels[scan.valid], labels)
            rows.append({
                "scan": scan.name, "points": len(xyz), "resolution": r, "method": name, "k_asked": k,
                **m, "outliers": int((labels < 0).sum()), "seconds": secs,
                **{f"{key}_3d": m3[key] for key in METRICS},
            })  # fmt: skip
    return rows


def _mean(rows, key):
    vals = [x[key] for x in rows if np.isfinite(x[key])]
    return float(np.mean(vals)) if vals else float("nan")


def _table_by_resolution(rows: list[dict]) -> list[str]:
    head = "| resolution m | method | supervoxels | recall | UE | compactness | contour density | outliers | seconds |"
    out = [head + " points/s |", "|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for r in sorted({x["resolution"] for x in rows}):
        for m in METHODS:
            sel = [x for x in rows if x["resolution"] == r and x["method"] == m]
            if not sel:
                continue
            pps = np.mean([x["points"] / x["seconds"] for x in sel])
            cells = [f"{r:.2f}", m, f"{_mean(sel, 'supervoxels'):.0f}"]
            cells += [f"{_mean(sel, key):.4f}" for key in METRICS]
            cells += [f"{_mean(sel, 'outliers'):.0f}", f"{_mean(sel, 'seconds'):.2f}", f"{pps:,.0f}"]
            out.append("| " + " | ".join(cells) + " |")
    return out


def _bins(rows: list[dict]) -> dict:
    """method -> bin (supervoxels rounded to 100) -> rows, bins with >= MIN_SCANS_PER_BIN scans."""
    out: dict = {}
    for m in METHODS:
        by: dict = {}
        for x in rows:
            if x["method"] == m:
                by.setdefault(int(round(x["supervoxels"] / 100.0) * 100), []).append(x)
        out[m] = {b: sel for b, sel in sorted(by.items()) if len({x["scan"] for x in sel}) >= MIN_SCANS_PER_BIN}
    return out


def _claims(rows: list[dict]) -> list[str]:
    """The paper's qualitative claims, checked on the paired runs (same scan and resolution)."""
    key = {(x["scan"], x["resolution"], x["method"]): x for x in rows}
    pairs = sorted({(x["scan"], x["resolution"]) for x in rows})
    lines = []

    def share(metric, better):
        wins = {o: 0 for o in METHODS if o != "pub3"}
        for p in pairs:
            a = key[(*p, "pub3")][metric]
            for o in wins:
                wins[o] += better(a, key[(*p, o)][metric])
        return ", ".join(f"{o} in {100.0 * w / len(pairs):.0f} %" for o, w in wins.items())

    means = {m: {k: _mean([x for x in rows if x["method"] == m], k) for k in (*METRICS, "seconds")} for m in METHODS}

    def verdict(ok):
        return "holds" if ok else "does not hold"

    ue_best = all(means["pub3"]["ue"] <= means[m]["ue"] for m in ("vccs", "slic3d"))
    c_best = all(means["pub3"]["compactness"] >= means[m]["compactness"] for m in ("vccs", "slic3d"))
    r_rel = (means["pub3"]["recall"] - means["vccs"]["recall"]) / means["vccs"]["recall"]
    r_word = "holds" if abs(r_rel) <= 0.05 else ("Pub3 is better" if r_rel > 0 else "Pub3 is worse")
    slower = means["pub3"]["seconds"] > means["vccs"]["seconds"]
    lines.append(f"* Best undersegmentation error: {verdict(ue_best)} (mean UE pub3 {means['pub3']['ue']:.4f}, "
                 f"VCCS {means['vccs']['ue']:.4f}, SLIC-3D {means['slic3d']['ue']:.4f}; pub3 lower than "
                 f"{share('ue', lambda a, b: a < b)} of the paired runs).")  # fmt: skip
    lines.append(f"* Best compactness: {verdict(c_best)} (mean C pub3 {means['pub3']['compactness']:.4f}, "
                 f"VCCS {means['vccs']['compactness']:.4f}, SLIC-3D {means['slic3d']['compactness']:.4f}; "
                 f"pub3 higher than {share('compactness', lambda a, b: a > b)}).")  # fmt: skip
    lines.append(f"* Boundary recall comparable: relative difference to VCCS {r_rel:+.4f} (the paper: 0.0086 to SSP); "
                 f"at 5 %: {r_word}.")  # fmt: skip
    cd_low = means["vccs"]["contour_density"] <= min(means[m]["contour_density"] for m in METHODS)
    lines.append(f"* VCCS lowest contour density: {verdict(cd_low)} "
                 f"(VCCS {means['vccs']['contour_density']:.4f}, pub3 {means['pub3']['contour_density']:.4f}, "
                 f"SLIC-3D {means['slic3d']['contour_density']:.4f}).")  # fmt: skip
    lines.append(f"* Pub3 slower: {verdict(slower)} (mean {means['pub3']['seconds']:.2f} s with normals against "
                 f"VCCS {means['vccs']['seconds']:.2f} s, one core each).")  # fmt: skip
    lines.append(
        f"* The as-written distance: mean C {means['pub3-as-written']['compactness']:.4f}, CD "
        f"{means['pub3-as-written']['contour_density']:.4f}, UE {means['pub3-as-written']['ue']:.4f}."
    )
    return lines


def _figures(rows: list[dict], scan, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    bins = _bins(rows)
    colours = {"pub3": "tab:red", "pub3-as-written": "tab:orange", "vccs": "tab:blue", "slic3d": "tab:green"}
    fig, axes = plt.subplots(2, 2, figsize=(11, 8))
    for ax, metric in zip(axes.ravel(), METRICS, strict=True):
        for m in METHODS:
            b = bins[m]
            if b:
                xs = list(b)
                ax.plot(xs, [_mean(b[x], metric) for x in xs], "o-", ms=3, color=colours[m], label=m)
        ax.set_xlabel("number of supervoxels")
        ax.set_ylabel(LABELS[metric])
        ax.set_title(LABELS[metric])
        ax.grid(alpha=0.3)
    axes[0, 0].legend(loc="lower right")
    n_scans = len({x["scan"] for x in rows})
    fig.suptitle(f"Pub3 vs VCCS vs SLIC-3D on {n_scans} labelled RGB-D scans (bins with >= {MIN_SCANS_PER_BIN} scans)")
    fig.tight_layout()
    fig.savefig(out / "fig4.png", dpi=110)
    plt.close(fig)
    # Fig. 5: one scan, each method's boundaries at 0.20 m (or the nearest resolution run)
    xyz, col, _, _ = scan.cloud()
    nrm = estimate_normals(xyz)
    r = min({x["resolution"] for x in rows}, key=lambda v: abs(v - 0.20))
    v = vccs(xyz, col, r)
    k = max(v.n_clusters, 1)
    panels = [("colour", None), ("ground truth", scan.labels[scan.valid]), ("VCCS", v.labels),
              ("Pub3", supervoxels(xyz, col, nrm, k=k, seed=0).labels),
              ("Pub3 as written", supervoxels(xyz, col, nrm, k=k, seed=0, normalizers="as-written").labels),
              ("SLIC-3D", supervoxels(xyz, None, nrm, k=k, variant="slic3d").labels)]  # fmt: skip
    fig, axes = plt.subplots(2, 3, figsize=(15, 8))
    for ax, (title, labels) in zip(axes.ravel(), panels, strict=True):
        img = scan.color.copy()
        if labels is not None:
            lab = scan.image(labels)
            img[boundary_map(lab, scan.valid)] = (255, 0, 0)
            img[(lab == -1)] = (255, 255, 0)
            m = metrics_2d(scan.labels, lab, scan.valid)
            title += f": {m['supervoxels']} sv, R {m['recall']:.3f}, UE {m['ue']:.3f}, C {m['compactness']:.3f}"
        ax.imshow(img)
        ax.set_title(title, fontsize=9)
        ax.axis("off")
    fig.suptitle(f"{scan.name} ({len(xyz):,} points), resolution {r:.2f} m: boundaries red, unassigned yellow")
    fig.tight_layout(h_pad=2.0)
    fig.savefig(out / "fig5.png", dpi=80)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scans", type=int, default=120)
    ap.add_argument("--size", default="320x240", help="scan width x height in pixels (NYU's: 640x480)")
    ap.add_argument("--resolutions", type=float, nargs="+", default=list(RESOLUTIONS))
    ap.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1))
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default="results/supervoxels")
    ap.add_argument("--replot", action="store_true", help="rewrite the tables and figures from DIR/runs.jsonl")
    a = ap.parse_args(argv)
    if vccs_program() is None:
        print("VCCS is missing: install Debian's libpcl-dev and run make setup (builds .venv/bin/cpo-vccs)")
        return 2
    w, h = (int(x) for x in a.size.lower().split("x"))
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    scans = rgbd_scans.scan_set(a.scans, seed=a.seed, size=(w, h))
    t_scans = time.perf_counter() - t0
    print(f"{len(scans)} scans of {w} x {h} rendered in {t_scans:.1f} s", flush=True)
    rows: list[dict] = []
    jobs = [(s, tuple(a.resolutions)) for s in scans]
    t1 = time.perf_counter()
    if a.replot:
        rows = [json.loads(line) for line in (out / "runs.jsonl").read_text().splitlines()]
    elif a.workers > 1:
        from multiprocessing import get_context

        with get_context("spawn").Pool(a.workers) as pool:
            for i, r in enumerate(pool.imap(_one, jobs), 1):
                rows += r
                print(f"  {i}/{len(jobs)} scans, {time.perf_counter() - t1:.0f} s", flush=True)
    else:
        for i, job in enumerate(jobs, 1):
            rows += _one(job)
            print(f"  {i}/{len(jobs)} scans, {time.perf_counter() - t1:.0f} s", flush=True)
    if not a.replot:
        write_text(out / "runs.jsonl", "".join(json.dumps(x) + "\n" for x in rows))
    bins = _bins(rows)
    md = [f"# Pub3 supervoxels vs VCCS vs SLIC-3D on {len(scans)} labelled RGB-D scans ({w} x {h})", "",
          f"Machine: {platform.machine()}, {os.cpu_count()} cores, Python {sys.version.split()[0]}; "
          f"{a.workers} worker processes, one thread each; metrics: cpo.analysis.supervoxel_metrics "
          f"(2-D, eps = 2 px); wall {time.perf_counter() - t0:.0f} s{' (replotted)' if a.replot else ''}.", "",
          "## By resolution (means over the scans)", "", *_table_by_resolution(rows), "",
          "## As the paper plots them (supervoxel counts rounded to 100, bins with >= 30 scans)", "",
          "| method | supervoxels | scans | recall | UE | compactness | contour density |",
          "|---|---:|---:|---:|---:|---:|---:|"]  # fmt: skip
    for m in METHODS:
        for b, sel in bins[m].items():
            cells = [m, str(b), str(len({x["scan"] for x in sel}))] + [f"{_mean(sel, key):.4f}" for key in METRICS]
            md.append("| " + " | ".join(cells) + " |")
    md += ["", "## 3-D versions (means over all runs)", "", "| method | recall | UE | compactness | contour density |",
           "|---|---:|---:|---:|---:|"]  # fmt: skip
    for m in METHODS:
        sel = [x for x in rows if x["method"] == m]
        md.append("| " + m + " | " + " | ".join(f"{_mean(sel, k + '_3d'):.4f}" for k in METRICS) + " |")
    md += ["", "## The paper's claims on these scans", "", *_claims(rows), ""]
    # Fig. 5's scan: the one with the most ground-truth labels among the first 24
    _figures(rows, max(scans[:24], key=lambda s: len(np.unique(s.labels[s.valid]))), out)
    write_text(out / "supervoxels.md", "\n".join(md))
    print("\n".join(md))
    print(f"wrote {out / 'supervoxels.md'}, {out / 'runs.jsonl'}, {out / 'fig4.png'}, {out / 'fig5.png'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
