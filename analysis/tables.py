"""The thesis's tables rebuilt from benchmark results, side by side with the published values.

Pub2 Tables 1-2 (simulated vehicles), 3-4 (real vehicles), 5 (step times), and Pub1 Tables
1-5, as markdown and CSV under results/tables/, plus plots (coverage against time per
method; multiresolution against single resolution). A cell shows the published value, ours
and the difference; where the thesis could not run a method (a blank cell) ours stands
alone and the note says so; published percentages that no integer count over the
instance's J rounds or truncates to are flagged (*).

Methods behind the columns: LP_SR = exact (highs), GH = greedy, MS = metropolis, RWLS =
rwls, LHRPSO = lh-rpso; each *_MR column shows two cpo numbers, labelled: multires:<method>
under cpo's rules (realizable cameras only) and multires:<method>@rules=thesis under the
thesis's rules (its K and l, m = 1, no carry, 6 % gap, cluster-centre cameras); the diff is
taken against the thesis-rule number, the fair comparison. Stochastic methods report the
best of their seeds, times are those of the first seed (as the thesis). Rows are grouped by
the instance's parameter digest: only the digest of the latest run of each instance counts.
"""

from __future__ import annotations

import csv
import io
import math
import os
from pathlib import Path

from cpo.core.atomic import atomic_write_text
from cpo.core.paths import results_dir
from cpo.instances.presets import PRESETS

from .harness import parse_instance_spec, read_results
from .thesis_results import read_table

_SR = {"LP": "highs", "GH": "greedy", "MS": "metropolis", "RWLS": "rwls", "LHRPSO": "lh-rpso"}
# published column -> [(label, method spec)]; the last entry is the one the diff compares with
COLUMN_METHOD: dict[str, list[tuple[str, str]]] = {}
for _c, _m in _SR.items():
    COLUMN_METHOD[f"{_c}_SR"] = [("", _m)]
    COLUMN_METHOD[f"{_c}_MR"] = [("cpo rules", f"multires:{_m}"), ("thesis rules", f"multires:{_m}@rules=thesis")]


def integer_consistent(pct: float, J: int) -> bool:
    """Whether some count c of J points rounds or truncates to the published one-decimal %."""
    for c in range(J + 1):
        v = 100.0 * c / J
        if abs(round(v, 1) - pct) < 1e-9 or abs(math.floor(v * 10 + 1e-9) / 10 - pct) < 1e-9:
            return True
    return False


def current_rows(rows: list[dict]) -> list[dict]:
    """The rows of each instance's latest parameter digest (rows of other builds are dropped)."""
    latest: dict[str, tuple[str, str | None]] = {}
    for r in rows:
        t = r.get("started_utc") or ""
        if r["instance"] not in latest or t >= latest[r["instance"]][0]:
            latest[r["instance"]] = (t, r.get("params_digest"))
    return [r for r in rows if r.get("params_digest") == latest[r["instance"]][1]]


def _index(rows: list[dict]) -> dict:
    """(instance, method) -> {"best": coverage %, "time": first seed's time, "row": best row},
    over the instances' current parameter digests."""
    out: dict = {}
    for r in current_rows(rows):
        if r.get("coverage_pct") is None or r.get("status") == "error":
            continue
        key = (r["instance"], r["method"])
        cur = out.setdefault(key, {"best": -1.0, "time": None, "seed0": None, "row": None, "runs": 0})
        cur["runs"] += 1
        if r["coverage_pct"] > cur["best"]:
            cur["best"], cur["row"] = r["coverage_pct"], r
        if cur["seed0"] is None or r.get("seed", 0) < cur["seed0"]:
            cur["seed0"], cur["time"] = r.get("seed", 0), r.get("time_s")
    return out


def _fmt(v, digits=1):
    return "" if v is None or v == "" else f"{float(v):.{digits}f}"


def _coverage_table(pub_rows, idx, instance_of, columns, J_of, what="coverage"):
    header = ["vehicle", "size"]
    for c in columns:
        header += [f"{c} thesis"] + [f"{c} cpo" + (f" ({label})" if label else "") for label, _ in COLUMN_METHOD[c]]
        header += [f"{c} diff"]
    header += ["notes"]
    lines = []
    for pr in pub_rows:
        inst = instance_of(pr)
        row = [pr["vehicle"], pr["size"]]
        notes = []
        for c in columns:
            pub = pr.get(c, "")
            vals = []
            for _, method in COLUMN_METHOD[c]:
                ours = idx.get((inst, method))
                vals.append(None if ours is None else (ours["best"] if what == "coverage" else ours["time"]))
            val = vals[-1]
            flag = ""
            if (
                what == "coverage"
                and pub not in ("", None)
                and J_of(inst)
                and not integer_consistent(float(pub), J_of(inst))
            ):
                flag = "*"
                notes.append(f"{c}: {pub} is no integer count over J = {J_of(inst)}")
            diff = "" if pub in ("", None) or val is None else _fmt(val - float(pub), 2)
            if pub in ("", None) and val is not None:
                notes.append(f"{c}: the thesis could not run it")
            row += [(pub or "—") + flag] + [_fmt(v, 2) for v in vals] + [diff]
        row.append("; ".join(notes))
        lines.append(row)
    return header, lines


def _write(name: str, header, lines, title: str, out: Path, intro: str = "") -> tuple[Path, Path]:
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(header)
    w.writerows(lines)
    csv_path = atomic_write_text(out / f"{name}.csv", buf.getvalue())
    md = [f"## {title}", ""]
    if intro:
        md += [intro, ""]
    md.append("| " + " | ".join(header) + " |")
    md.append("|" + "---|" * len(header))
    md += ["| " + " | ".join(str(c) for c in row) + " |" for row in lines]
    md_path = atomic_write_text(out / f"{name}.md", "\n".join(md) + "\n")
    return csv_path, md_path


def build_tables(
    results: list[str | os.PathLike] | None = None, out: str | os.PathLike | None = None, plots: bool = True
) -> list[Path]:
    """Rebuild every table from the results files (default: all of results/bench/*.jsonl)."""
    out = Path(out) if out else results_dir() / "tables"
    out.mkdir(parents=True, exist_ok=True)
    paths = list(results) if results else sorted((results_dir() / "bench").glob("*.jsonl"))
    rows = read_results(*paths)
    idx = _index(rows)
    J: dict[str, int] = {}
    for r in rows:
        if r.get("n_points"):
            J[r["instance"]] = int(r["n_points"])
    written: list[Path] = []
    cols_sim = ["LP_SR", "LP_MR", "GH_SR", "GH_MR", "MS_SR", "MS_MR", "RWLS_SR", "RWLS_MR", "LHRPSO_SR", "LHRPSO_MR"]
    cols_real = ["LP_SR", "LP_MR", "GH_SR", "GH_MR", "RWLS_SR", "RWLS_MR", "LHRPSO_SR", "LHRPSO_MR"]
    sim = read_table("pub2_table1_simulated_coverage.csv")
    real = read_table("pub2_table3_real_coverage.csv")
    for r in real:
        r.setdefault("LP_SR", "")
    t_sim = read_table("pub2_table2_simulated_time_s.csv")
    t_real = read_table("pub2_table4_real_time_s.csv")
    for r in t_real:
        r.setdefault("LP_SR", "")

    def name_of(pr):
        return f"{pr['vehicle']}-{pr['size']}"

    intro = (
        "Coverage in % of the sampled control points, n = 5. thesis = published, cpo = ours (best of the "
        "seeds), diff = cpo - thesis (for MR: cpo under the thesis's rules - thesis). MR under cpo rules uses only "
        "realizable cameras (instance poses), K swept 0.6-1.4 x the thesis's K, m = 2 and 1, carry; MR under "
        "thesis rules uses the thesis's K and l, m = 1, no carry, 6 % gap and its cluster-centre cameras. "
        "* marks a published value no integer count can give."
    )
    h, ls = _coverage_table(sim, idx, name_of, cols_sim, J.get)
    written += _write("pub2_table1", h, ls, "Pub2 Table 1 — simulated vehicles, coverage %", out, intro)
    h, ls = _coverage_table(t_sim, idx, name_of, cols_sim, J.get, what="time")
    written += _write(
        "pub2_table2",
        h,
        ls,
        "Pub2 Table 2 — simulated vehicles, time (s)",
        out,
        "Total wall seconds; thesis: i7-8700K, 12 threads, OpenCL; cpo: the machine of the results file.",
    )
    h, ls = _coverage_table(real, idx, name_of, cols_real, J.get)
    written += _write(
        "pub2_table3",
        h,
        ls,
        "Pub2 Table 3 — real vehicles, coverage %",
        out,
        intro + " LP_SR is cpo's exact single-resolution optimum (the thesis could not run it); "
        "128^3 and 256^3 runs are comparable, not identical, to the thesis's (spec section 9).",
    )
    h, ls = _coverage_table(t_real, idx, name_of, cols_real, J.get, what="time")
    written += _write("pub2_table4", h, ls, "Pub2 Table 4 — real vehicles, time (s)", out)
    written += _table5(idx, out)
    written += _pub1_tables(idx, out)
    if plots:
        written += _plots(rows, out)
    return written


def _table5(idx, out: Path):
    pub = read_table("pub2_table5_step_times_s.csv")
    header = ["instance", "strategy", "step", "thesis s", "cpo s"]
    lines = []
    for pr in pub:
        inst = pr["instance"]
        mr = pr["strategy"] == "MR"
        for step, method in (("preprocessing", None), ("GH", "greedy"), ("RWLS", "rwls"), ("LHRPSO", "lh-rpso")):
            key = (inst, f"multires:{method}" if mr and method else method)
            ours = None
            if method is None:
                any_row = next((v["row"] for (i, m), v in idx.items() if i == inst), None)
                if any_row is not None:
                    if mr:
                        mr_row = next(
                            (v["row"] for (i, m), v in idx.items() if i == inst and m.startswith("multires")), None
                        )
                        if mr_row is not None:
                            lv = mr_row.get("extra", {}).get("levels", [])
                            ours = sum(x.get("time_build_s", 0) + x.get("time_clustering_s", 0) for x in lv)
                    else:
                        ours = any_row.get("instance_timings_s", {}).get("generate_total")
            elif key in idx:
                row = idx[key]["row"]
                if mr:
                    ours = sum(x.get("time_solve_s", 0) for x in row.get("extra", {}).get("levels", []))
                else:
                    ours = idx[key]["time"]
            lines.append([inst, pr["strategy"], step, pr[step], _fmt(ours, 3)])
    return _write(
        "pub2_table5",
        header,
        lines,
        "Pub2 Table 5 — step times (s)",
        out,
        "Preprocessing = visibility (SR: the whole instance; MR: clustering and the levels' visibility).",
    )


PUB1_VEHICLE = {
    "bulldozer": "pub1-bulldozer",
    "excavator": "pub1-excavator",
    "lift-crane": "pub1-lift-truck",
    "mining-truck": "pub1-mining-truck",
    "tractor-scraper": "pub1-tractor-scraper",
}


def pub1_method(table: str, method: str) -> str:
    """The grid's method spec behind a published Pub1 row."""
    if table == "1":
        return "highs@gap=0.05"
    if table == "2":
        return "greedy-position"
    if table == "4":
        return "highs" if "single" in method else "biobjective:highs"
    return "biobjective:highs@gap=0.06"  # Tables 3 and 5: the thesis's ~6 % gap


# Why a Pub1 row does or does not match, per vehicle (README, "Pub1's rows"): what cpo
# reproduces (the public code, rule for rule), what it cannot, and the measured reasons.
PUB1_NOTES = {
    "bulldozer": "matches: greedy and the proven optimum lie in cpo's seed range (the public code's constants "
    "are the bulldozer's: sphere radius 43 = 12 m for it)",
    "excavator": "matches: the greedy lies in cpo's seed range",
    "lift-crane": "greedy above Table 2 beyond the seed spread: the file is z-up and lies on its side (as in the "
    "code); read z-up (-s source.up_axis=z) the greedy's range holds Table 2 (86.45 mean, 20 seeds), and so does a "
    "radius of 45 (84.07)",
    "mining-truck": "greedy above Table 2 beyond the seed spread: the public code's radius 43 is the bulldozer's; "
    "--preset pub1-radius-48 (12 m at 0.25 m/voxel) matches Table 2 but puts the BIP optimum below Table 1's "
    "91.73 (at most 88.93 over 20 seeds): Tables 1 and 2 were not run in one setting; no J in 1,100-1,400 makes "
    "both % counts",
    "tractor-scraper": "greedy above Table 2 beyond the seed spread: --preset pub1-radius-48 matches Table 2, its "
    "BIP optimum (at most 91.19 over 20 seeds) is below Table 1's 95.62; Table 3's 94.94 lies below its own 95 % "
    "constraint",
}


def _preset_of(inst_name: str) -> str:
    """The preset a grid's instance entry names (``NAME@preset=P,seed=3``), "" for none."""
    return parse_instance_spec(inst_name)[1].get("preset", "")


def _inside(pub: float, lo: float, hi: float) -> str:
    if lo - 1e-9 <= pub <= hi + 1e-9:
        return "yes"
    return f"no: {pub - hi:+.2f} above the max" if pub > hi else f"no: {lo - pub:.2f} below the min"


def _pub1_row(pr: dict, m: str, preset: str, runs: list[dict]) -> list:
    """One row of the Pub1 tables: the published row beside cpo's runs of one preset."""
    covs = [v["best"] for v in runs]
    cams = sorted({len(v["row"].get("selected") or v["row"].get("cameras") or []) for v in runs})
    times = [v["time"] for v in runs if v["time"] is not None]
    proven = sum(1 for v in runs if v["row"].get("status") == "optimal")
    row = [pr["table"], pr["vehicle"], pr["method"], pr["n_cameras"], pr["coverage_pct"], pr["time_s"], m, preset]
    if covs:
        lo, hi = min(covs), max(covs)
        inside = _inside(float(pr["coverage_pct"]), lo, hi) if pr["coverage_pct"] not in ("", None) else ""
        cam = "" if not cams else (str(cams[0]) if len(cams) == 1 else f"{cams[0]}-{cams[-1]}")
        row += [len(covs), cam, _fmt(sum(covs) / len(covs), 2), _fmt(lo, 2), _fmt(hi, 2), inside]
        row += [f"{proven}/{len(runs)}", _fmt(sum(times) / len(times) if times else None, 1)]
    else:
        row += [0, "", "", "", "", "", "", ""]
    why = f"preset {preset}: {PRESETS[preset].description}" if preset in PRESETS else preset
    note = "; ".join(x for x in (pr.get("note", ""), why or PUB1_NOTES.get(pr["vehicle"], "")) if x)
    row.append(note)
    return row


def _pub1_tables(idx, out: Path, published: list[dict] | None = None):
    """Pub1 Tables 1-5 against cpo's distribution over the sampling seeds (instances
    NAME@seed=k): the original's clock-seeded draws cannot be repeated, so each row shows
    the mean, min and max over the seeds and whether the published value lies in that range.
    published: the rows of pub1_tables.csv (default: read from the thesis results folder)."""
    pub = published if published is not None else read_table("pub1_tables.csv")
    header = [
        "table",
        "vehicle",
        "method",
        "thesis cameras",
        "thesis %",
        "thesis s",
        "cpo method",
        "cpo preset",
        "seeds",
        "cpo cameras",
        "cpo % mean",
        "cpo % min",
        "cpo % max",
        "thesis in range",
        "cpo proven",
        "cpo s mean",
        "note",
    ]
    lines = []
    for pr in pub:
        inst = PUB1_VEHICLE.get(pr["vehicle"], pr["vehicle"])
        m = pub1_method(pr["table"], pr["method"])
        mine = [(i, v) for (i, mm), v in sorted(idx.items()) if mm == m and (i == inst or i.startswith(inst + "@"))]
        presets = sorted({_preset_of(i) for i, _ in mine}) or [""]  # the plain rules first, then each preset
        for preset in presets:
            runs = [v for i, v in mine if _preset_of(i) == preset]
            lines.append(_pub1_row(pr, m, preset, runs))
    return _write(
        "pub1_tables",
        header,
        lines,
        "Pub1 Tables 1-5 — binvox models, the Pub1 code's rules (spec section 13)",
        out,
        "cpo: one instance per sampling seed (NAME@seed=k: Bernoulli 5 % of the boundary entries, 1 % of the "
        "background voxels), each solved once; mean, min and max over the seeds. Tables 1: HiGHS stopped at a "
        "5 % gap (as the thesis's BIP); 2: the Pub1 greedy (position-major first maximum, the chosen entry "
        "removed); 3 and 5: the lexicographic bi-objective (fewest cameras reaching 95 %, then the best coverage "
        "with that count) at a 6 % gap, as the thesis; 4: HiGHS and the bi-objective proven optimal. "
        "The thesis's Table 5 is a mean over 5 subsamples, cpo's over all its seeds.",
    )


def _plots(rows: list[dict], out: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    written = []
    ok = [r for r in rows if r.get("coverage_pct") is not None and r.get("time_s")]
    if not ok:
        return written
    fig, ax = plt.subplots(figsize=(8, 5))
    methods = sorted({r["method"] for r in ok})
    for m in methods:
        pts = [(r["time_s"], r["coverage_pct"]) for r in ok if r["method"] == m]
        ax.scatter([p[0] for p in pts], [p[1] for p in pts], label=m, s=18)
    ax.set_xscale("log")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("coverage (% of points)")
    ax.set_title("coverage against time, per method (all instances)")
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    p = out / "coverage_vs_time.png"
    fig.savefig(p, dpi=120)
    plt.close(fig)
    written.append(p)
    idx = _index(ok)
    pairs = []
    for (inst, m), v in idx.items():
        if not m.startswith("multires:") or "@" in m:
            continue
        sr = idx.get((inst, m.split(":", 1)[1]))
        if sr is not None:
            pairs.append((f"{inst}\n{m.split(':', 1)[1]}", sr["best"], v["best"]))
    if pairs:
        fig, ax = plt.subplots(figsize=(max(6, 0.6 * len(pairs)), 4.5))
        xs = range(len(pairs))
        ax.bar([x - 0.2 for x in xs], [p[1] for p in pairs], width=0.4, label="single resolution")
        ax.bar([x + 0.2 for x in xs], [p[2] for p in pairs], width=0.4, label="multiresolution (cpo rules)")
        ax.set_xticks(list(xs))
        ax.set_xticklabels([p[0] for p in pairs], fontsize=6, rotation=60, ha="right")
        lo = min(min(p[1], p[2]) for p in pairs)
        ax.set_ylim(max(0, lo - 5), 100)
        ax.set_ylabel("coverage (% of points)")
        ax.set_title("multiresolution against single resolution")
        ax.legend()
        fig.tight_layout()
        p = out / "mr_vs_sr.png"
        fig.savefig(p, dpi=120)
        plt.close(fig)
        written.append(p)
    return written
