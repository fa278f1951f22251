"""What a scene's design is worth beyond its instance, and what a person reads of a scene:
the dense evaluation (the scene's evaluation sampling, scored with the instance's rule), its
time estimate, and the summary lines of ``cpo info`` and the instance reports."""

from __future__ import annotations

import numpy as np

from cpo.core.quality import parse
from cpo.generators.rules import rule_of
from cpo.generators.scene import box_count, evaluation_points, spec_of
from cpo.generators.scene_spec import PAPER_VFOV_DEG, AoiBox, SceneSpec


def evaluate_dense(instance, cameras, quality=None, points=None) -> dict:
    """A design's score on the scene's dense evaluation sampling, with the instance's rule
    (same camera model, same ray casts): the quality's value as a share of its maximum
    (every sample at f(K)), and the shares seen by >= 1 and >= 2 cameras.

    quality: a :class:`cpo.core.quality.Quality` (default: the scene's); points: a
    precomputed (points, weights) pair from :func:`evaluation_points` (reused across designs).
    The samples are scored in blocks (:meth:`PhysicalRule.view_counts`), so the memory is
    the samples' own (checked before they are drawn) plus one block."""

    spec = spec_of(instance)
    q = parse(spec.quality) if quality is None else quality
    rule = rule_of(instance)
    if points is None:
        points = evaluation_points(spec, rule.caster)
    pts, w = points
    views = rule.view_counts(list(cameras), pts)
    top = float(q.value(np.array([len(q.marginals)]))[0])
    total = float(w.sum())
    return {
        "n_points": len(pts),
        "spacing_m": spec.evaluation_spacing_m,
        "quality": q.name,
        "value_pct": round(100.0 * float((w * q.value(views)).sum()) / (top * total), 4),
        "seen_1_pct": round(100.0 * float(w[views >= 1].sum()) / total, 4),
        "seen_2_pct": round(100.0 * float(w[views >= 2].sum()) / total, 4),
    }


# Measured on the 2-core development machine (the 1,600 m2 office, 4.69 M samples, 25
# cameras): drawing and testing the samples about 0.9 us per sample, scoring about 90 ns per
# (camera, sample) pair. Only to leave a command's time limit room for it.
DENSE_S_PER_SAMPLE, DENSE_S_PER_PAIR = 1.0e-6, 1.0e-7


def dense_seconds(spec: SceneSpec, n_cameras: int) -> float:
    """About how long :func:`evaluate_dense` takes for a design of ``n_cameras`` (0 when
    the scene has no evaluation sampling)."""
    if spec.evaluation_spacing_m is None:
        return 0.0
    n = sum(box_count(box, spec.evaluation_spacing_m) for box in spec.aoi)
    return n * (DENSE_S_PER_SAMPLE + n_cameras * DENSE_S_PER_PAIR)


def scene_lines(spec: SceneSpec, counts: dict | None = None) -> list[str]:
    """What a person needs to know about a scene (``cpo info``, instance summaries): the area
    of interest's extent and floor area, the camera and its reading of the paper's, the
    viewpoints (and those dropped inside solids), the quality and the evaluation sampling."""
    counts = counts or {}
    lo = np.min([b.lo for b in spec.aoi], axis=0)
    hi = np.max([b.hi for b in spec.aoi], axis=0)
    floor = sum((b.hi[0] - b.lo[0]) * (b.hi[1] - b.lo[1]) for b in _footprints(spec.aoi))
    cam = spec.camera
    paper = abs(cam.hfov_deg - 90.0) < 1e-9 and abs(cam.vfov_deg - PAPER_VFOV_DEG) < 1e-6
    lines = [
        f"area of interest: {hi[0] - lo[0]:g} x {hi[1] - lo[1]:g} x {hi[2] - lo[2]:g} m (x by y by z), "
        f"{floor:,.0f} m2 of floor under its boxes",
        f"camera: {cam.hfov_deg:g} x {cam.vfov_deg:.2f} deg"
        + (" (the paper's 90 deg at 2:1, read as 90 deg horizontal)" if paper else "")
        + f", range {cam.near_m:g}-{cam.far_m:g} m",
    ]
    sampled, dropped = counts.get("n_mounts_sampled"), counts.get("n_mounts_in_solids")
    where = f" ({dropped:,} of {sampled:,} sampled lie inside solids and are dropped)" if dropped else ""
    if "n_positions" in counts:
        lines.append(
            f"viewpoints: {counts['n_positions']:,} mounts x {counts.get('n_orientations', 1)} orientations{where}"
        )
    ev = f"; dense evaluation on a {spec.evaluation_spacing_m:g} m grid" if spec.evaluation_spacing_m else ""
    lines.append(f"model: {spec.n_cameras} cameras, quality {parse(spec.quality).name}{ev}")
    return lines


def _footprints(boxes) -> list[AoiBox]:
    """The boxes whose floor is not inside an earlier box's (overlapping layers count once)."""
    out = []
    for b in boxes:
        inside = any(
            o.lo[0] <= b.lo[0] and o.lo[1] <= b.lo[1] and b.hi[0] <= o.hi[0] and b.hi[1] <= o.hi[1] for o in out
        )
        if not inside:
            out.append(b)
    return out
