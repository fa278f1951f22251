"""What the command line prints: instance summaries, results with their cameras, fronts."""

from __future__ import annotations

from pathlib import Path

from cpo.analysis.scene_eval import scene_lines
from cpo.core.quality import quality_label
from cpo.generators.scene import spec_of


def instance_summary(inst, folder: Path | None, cache_hit: bool) -> str:
    meta = inst.meta
    c = inst.summary()
    lines = [
        f"instance {inst.name}  profile={meta.get('profile')} ({meta.get('variant')})"
        + (f"  preset={meta['preset']}" if meta.get("preset") else "")
        + ("  [cached]" if cache_hit else "")
    ]
    if meta.get("description"):
        lines.append(f"  {meta['description']}")
    src = meta.get("source", {})
    digest = str(meta.get("cache_key") or "-")[:10]
    lines.append(
        f"  source: {src.get('file') or src.get('shape')}  sha256={str(src.get('sha256', '-'))[:16]}  "
        f"parameters={digest}"
    )
    if meta.get("overrides"):
        lines.append("  overrides: " + ", ".join(f"{k}={v}" for k, v in meta["overrides"].items()))
    keys = ["n_positions", "n_orientations", "n_candidate_poses", "n_poses", "n_points", "nnz", "n_coverable_points"]
    lines.append("  counts: " + ", ".join(f"{k}={c[k]}" for k in keys if k in c))
    rest = {k: v for k, v in c.items() if k not in keys}
    if rest:
        lines.append("          " + ", ".join(f"{k}={v}" for k, v in rest.items()))
    if meta.get("profile") == "scene":
        lines += [f"  {line}" for line in scene_lines(spec_of(inst), c)]
    t = meta.get("timings_s", {})
    if t:
        lines.append("  time (s): " + ", ".join(f"{k}={v:.3f}" for k, v in t.items()))
    rep = src.get("mesh_report") or {}
    if rep.get("extents"):
        units = meta.get("frame", {}).get("units") or "units"
        ext = " x ".join(f"{e:.3g}" for e in rep["extents"])
        lines.append(
            f"  vehicle: {ext} {units} (x by y by z, z up), {rep.get('scale', 1.0):.4g} {units} per file unit, "
            f"up axis {rep.get('up_axis', '?')}" + ("" if rep.get("up_reason", "given") == "given" else " (auto)")
        )
    mp = meta.get("mount_parts") or {}
    if len(mp.get("parts", [])) > 1:
        on = [p["name"] for p in mp["parts"] if p["mountable"]]
        lines.append(
            f"  parts: {len(mp['parts'])}, cameras on {len(on)}: {', '.join(on[:8])}" + (" ..." if len(on) > 8 else "")
        )
    for n in [*rep.get("notes", []), *mp.get("notes", [])]:
        lines.append(f"  note: {n}")
    if folder is not None:
        lines.append(f"  files: {folder}/")
    return "\n".join(lines)


def _num(v, fmt=".6g") -> str:
    return "-" if v is None else format(v, fmt)


def result_summary(inst, r) -> str:
    prov = r.provenance or {}
    lines = [
        f"{r.model} with {r.method} on {r.instance} (profile {prov.get('profile')}, parameters "
        f"{str(prov.get('params_digest') or '-')[:10]}): status={r.status.value}  verified={r.verified}"
    ]
    gap = "-" if r.gap is None else f"{100 * r.gap:.3f} %"
    lines.append(f"  objective={_num(r.objective)}  bound={_num(r.bound)} ({r.bound_source or '-'})  gap={gap}")
    lines.append(f"  coverage: {r.coverage_pct:.2f} % of the point weight ({r.n_covered} of {r.n_points} points)")
    if prov.get("sampling_seed") is not None:  # two seeds: say which is which
        lines.append(
            f"  seeds: the method's {r.seed} (--seed), the instance's sampling {prov['sampling_seed']} (-s seed=)"
        )
    values = r.params.get("view_values") if r.model == "k-coverage" else None
    total = float(inst.weights.sum()) if inst is not None and inst.n_points else 0.0
    if values and values[-1] and total > 0 and r.objective is not None:  # the objective beside "seen at all"
        share = 100 * r.objective / (values[-1] * total)
        label = quality_label(values)
        if label:
            lines.append(
                f"  objective, {label}: {share:.2f} % of the point weight; seen by >= 1: {r.coverage_pct:.2f} %"
            )
        else:
            lines.append(
                f"  quality: {r.objective:.6g} = {share:.2f} % of its most (every point at f's top value "
                f"{values[-1]:g}; f = {', '.join(f'{v:g}' for v in values)}); seen by >= 1: {r.coverage_pct:.2f} %"
            )
    dense = r.extra.get("dense_evaluation")
    if dense:
        label = quality_label(values) if values else None
        parts = [f"{label} {dense['value_pct']:.2f} %" if label else f"quality {dense['value_pct']:.2f} % of its most"]
        parts += [f"seen by >= {k} {dense[f'seen_{k}_pct']:.2f} %" for k in (1, 2) if label != f"seen by >= {k}"]
        lines.append(
            f"  dense evaluation ({dense['n_points']:,} samples at {dense['spacing_m']:g} m): " + ", ".join(parts)
        )
    elif r.extra.get("dense_note"):
        lines.append(f"  dense evaluation: {r.extra['dense_note']}")
    if not r.verified:
        lines.append(f"  verification: {r.verification}")
    if r.extra.get("status_note"):
        lines.append(f"  note: {r.extra['status_note']}")
    if r.extra.get("bound_note"):
        lines.append(f"  bound: {r.extra['bound_note']}")
    if r.cameras and not inst.has_geometry:  # e.g. an OR-Library file: the file's columns
        cols = " ".join(str(p + 1) for p in r.selected)
        lines.append(f"  columns ({len(r.selected)}; numbered from 1 as in the file): {cols}")
    elif r.cameras:
        units = inst.meta.get("frame", {}).get("units", "")
        lines.append(f"  cameras ({len(r.cameras)}; position and view in {units or 'instance units'}):")
        lines.append("      pose     mount orient        x        y        z   view dx     dy     dz  source")
        names = [p["name"] for p in (inst.meta.get("mount_parts") or {}).get("parts", [])]
        part_of = inst.positions.column("part").to_pylist() if "part" in inst.positions.column_names else None
        for c in r.cameras:
            pose = "-" if c.pose_id is None else str(c.pose_id)
            pos = "-" if c.position_id is None else str(c.position_id)
            ori = "-" if c.orientation is None else str(c.orientation)
            x, y, z = c.position
            dx, dy, dz = c.view
            source = c.source
            if part_of is not None and c.position_id is not None and 0 <= part_of[c.position_id] < len(names):
                source += f", on {names[part_of[c.position_id]]}"
            if c.yaw_deg is not None and c.orientation is None:
                off = "" if c.yaw_offset_deg is None else f" = mount heading {c.yaw_offset_deg:+.3f}"
                source += f" (yaw {c.yaw_deg:.3f}{off}, pitch {c.pitch_deg:.3f} deg)"
            lines.append(
                f"  {pose:>8} {pos:>9} {ori:>6} {x:8.3f} {y:8.3f} {z:8.3f}  {dx:6.3f} {dy:6.3f} {dz:6.3f}  {source}"
            )
    red = r.extra.get("reductions", {})
    if red:
        lines.append("  reductions: " + reductions_chain(red))
    lines.append("  time (s): " + ", ".join(f"{k}={v:.3f}" for k, v in r.timings_s.items()) + f", total={r.time_s:.3f}")
    return "\n".join(lines)


def reductions_chain(red: dict) -> str:
    """The poses and points as each reduction leaves them, at a glance: ``poses 75,683 ->
    67,000 exact -> 2,080 LP fixing -> 969 dominated; points ...`` (bulldozer-64: ``... -> 6,219
    dominated -> 2,560 central duals -> 2,031 dominated``)."""
    fix = red.get("lp_fixing")
    after = red.get("after_fixing") or {}
    exact = fix["of"] if fix else red.get("n_poses_out", 0)  # n_poses_out: after every step
    steps = [f"poses {red.get('n_poses_in', 0):,}", f"{exact:,} exact"]
    if fix:
        steps.append(f"{fix['kept_poses']:,} LP fixing")
        if after.get("dominated_across_positions"):
            steps.append(f"{fix['kept_poses'] - after['dominated_across_positions']:,} dominated")
        central = red.get("central_fixing")
        if central:
            steps.append(f"{central['kept_poses']:,} central duals")
            if central["n_poses_out"] < central["kept_poses"]:
                steps.append(f"{central['n_poses_out']:,} dominated")
    points_out = after.get("n_points_out", red.get("n_points_out", 0))
    text = " -> ".join(steps) + f"; points {red.get('n_points_in', 0):,} -> {points_out:,}"
    text += f" ({red.get('uncoverable_points', 0):,} uncoverable)"
    if fix:
        how = "the cutting-plane LP's potentials" if "stopped" in fix else "reduced cost"
        text += f"; LP fixing by {how} against {fix['against']:.6g} (LP bound {fix['lp_bound']:.6g})"
    return text


def front_table(front) -> str:
    """The Pareto front as one table: n, status, coverage, objective, bound, gap, time."""
    lines = ["|  n | status | coverage % | objective | bound | gap % | time s |", "|---|---|---|---|---|---|---|"]
    for row in front.rows():
        gap = "-" if row["gap"] is None else f"{100 * row['gap']:.3f}"
        lines.append(
            f"| {row['n']:2} | {row['status']} | {row['coverage_pct']:.2f} | {_num(row['objective'])} | "
            f"{_num(row['bound'])} | {gap} | {row['time_s']:.1f} |"
        )
    return "\n".join(lines)


def parts_table(rows: list[dict], mountable: list[bool], units: str) -> str:
    """The parts of a model, one line each: name, material, triangles, extents, cameras."""
    width = max([len(r["name"]) for r in rows] + [4])
    lines = [f"  {'part':<{width}}  {'triangles':>9}  {'extents (' + units + ')':>22}  cameras  material"]
    for r, ok in zip(rows, mountable, strict=True):
        ext = " x ".join(f"{e:.3g}" for e in r["extents"])
        cams = "yes" if ok else "no"
        lines.append(f"  {r['name']:<{width}}  {r['triangles']:>9}  {ext:>22}  {cams:>7}  {r['material'] or '-'}")
    return "\n".join(lines)
