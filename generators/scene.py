"""The ``scene`` profile: cameras placed in an environment (a room, a site, a machine) to see
an area of interest in 3-D (Bogaerts et al. 2019), rather than the ground around a vehicle.

A scene (:class:`SceneSpec`, from code or a TOML/JSON file, :func:`load_scene`) is:
* an environment mesh in metres, z up, made of closed, non-overlapping solids (walls and
  floors as slabs) so that "inside an obstacle" is well defined;
* mount regions (:class:`MountRegion`): plane patches (a ceiling), line segments (the beams
  of a crane) or surfaces of the mesh (faces inside a box, facing a direction), sampled
  regularly or at random; a mount sits ``offset_m`` off its surface along its normal, and
  a mount inside a solid (a ceiling mount in a wall, a lintel or a pillar) is dropped and
  counted (``n_mounts_in_solids``) when ``free_space``;
* orientations (:class:`OrientationSampling`): a grid of yaw x pitch (plus nadir), or
  random directions uniform over the directions not pointing upward (pitch within a range),
  a fresh draw at every mount; cameras are level (no roll);
* a camera (:class:`~cpo.generators.camera_model.CameraModel`; the paper: 90 deg, 2:1);
* the area of interest (:class:`AoiBox`): boxes sampled on a grid or at random in 3-D,
  each with a weight per point (denser boxes weigh more in total); samples inside the
  environment's solids are dropped when ``free_space``;
* a separate, denser evaluation sampling (``evaluation_spacing_m``; the paper evaluates on
  0.1 m samples), on which :func:`cpo.analysis.scene_eval.evaluate_dense` scores a design.

The visibility matrix: a pose sees a point when the point is in its field of view and range
and the segment between them does not hit the environment (ray cast only for the pairs in
view, in blocks of poses). The instance records the physical rule (same kernels), so every
Result is re-evaluated from its cameras' geometry.
"""

from __future__ import annotations

import math
from dataclasses import asdict, fields
from pathlib import Path

import numpy as np
import scipy.sparse as sp

from cpo.core.checksum import sha256_of
from cpo.core.errors import InputError
from cpo.core.instance import Instance, _thaw
from cpo.core.memory import check_memory, human, memory_budget
from cpo.core.timing import StepTimer

from .camera_model import CameraModel
from .field_of_view import count_all_in_view, list_all_in_view
from .mounts import mount_headings
from .orientations import normalize, view_from_yaw_pitch
from .raycast import RayCaster
from .scene_spec import (
    AoiBox,
    MountRegion,
    OrientationSampling,
    SceneSpec,
    load_scene,
    scene_from_dict,
)
from .scenes import builtin_mesh
from .tables import points_table, poses_table, positions_table

PAIRS_PER_BLOCK = 4_000_000  # in-view (pose, point) pairs ray cast at once

__all__ = [
    "AoiBox",
    "MountRegion",
    "OrientationSampling",
    "SceneSpec",
    "evaluation_points",
    "load_scene",
    "scene_instance",
]


def scene_mesh(spec: SceneSpec):
    """The environment mesh (trimesh.Trimesh, metres, z up) of a scene."""
    if spec.builtin is not None:
        return builtin_mesh(spec.builtin)
    import trimesh

    try:
        loaded = trimesh.load(spec.mesh, force="mesh", process=False)
    except Exception as e:
        raise InputError(f"{spec.mesh}: cannot read the environment mesh ({e})") from None
    if len(getattr(loaded, "faces", ())) == 0:
        raise InputError(f"{spec.mesh}: the environment mesh has no faces")
    return loaded


# ---------------------------------------------------------------- sampling


def _grid_1d(length: float, spacing: float) -> np.ndarray:
    """Cell centres in [0, 1] of a regular sampling of a length."""
    n = max(1, round(length / spacing))
    return (np.arange(n) + 0.5) / n


def mount_points(region: MountRegion, mesh, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """(N, 3) mount positions (already offset) and (N, 3) unit normals of a region."""
    nrm = normalize(np.asarray(region.normal, float))
    if region.kind == "patch":
        o, u, v = (np.asarray(x, float) for x in (region.origin, region.u, region.v))
        if region.sampling == "regular":
            a = _grid_1d(np.linalg.norm(u), region.spacing_m)
            b = _grid_1d(np.linalg.norm(v), region.spacing_m)
            aa, bb = np.meshgrid(a, b, indexing="ij")
            a, b = aa.ravel(), bb.ravel()
        else:
            a, b = rng.uniform(size=region.count), rng.uniform(size=region.count)
        pts = o + a[:, None] * u + b[:, None] * v
        normals = np.broadcast_to(nrm, pts.shape).copy()
    elif region.kind == "segment":
        s, e = np.asarray(region.start, float), np.asarray(region.end, float)
        t = _grid_1d(np.linalg.norm(e - s), region.spacing_m) if region.sampling == "regular" else None
        if t is None:
            t = np.sort(rng.uniform(size=region.count))
        pts = s + t[:, None] * (e - s)
        normals = np.broadcast_to(nrm, pts.shape).copy()
    else:
        tri = np.asarray(mesh.vertices, float)[np.asarray(mesh.faces)]
        cent = tri.mean(axis=1)
        fn = normalize(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]))
        lo, hi = np.asarray(region.lo), np.asarray(region.hi)
        ok = np.all((cent >= lo) & (cent <= hi), axis=1) & (fn @ nrm >= math.cos(math.radians(region.max_angle_deg)))
        faces = np.flatnonzero(ok)
        if len(faces) == 0:
            raise InputError(
                f"mount region {region.name!r}: no mesh face lies in the box {region.lo} .. {region.hi} facing "
                f"{region.normal} within {region.max_angle_deg} deg"
            )
        area = 0.5 * np.linalg.norm(np.cross(tri[faces, 1] - tri[faces, 0], tri[faces, 2] - tri[faces, 0]), axis=1)
        if region.sampling == "regular":  # stratified: counts per face by area, then random inside
            quota = np.floor(area / area.sum() * region.count + rng.uniform(size=len(faces))).astype(int)
            pick = np.repeat(faces, quota)
        else:
            pick = rng.choice(faces, size=region.count, p=area / area.sum())
        r1, r2 = rng.uniform(size=len(pick)), rng.uniform(size=len(pick))
        s1 = np.sqrt(r1)
        t3 = tri[pick]
        pts = (1 - s1)[:, None] * t3[:, 0] + (s1 * (1 - r2))[:, None] * t3[:, 1] + (s1 * r2)[:, None] * t3[:, 2]
        normals = fn[pick]
    return pts + region.offset_m * normals, normals


def orientation_frames(spec: OrientationSampling, n_mounts: int, rng: np.random.Generator):
    """views, rights, ups (N, K, 3) unit vectors of every mount's orientations; yaw and
    pitch (N, K) degrees."""
    if spec.kind == "grid":
        yaw = [y for y in spec.yaws_deg for _ in spec.pitches_deg]
        pitch = [p for _ in spec.yaws_deg for p in spec.pitches_deg]
        if spec.nadir:
            yaw.append(0.0)
            pitch.append(90.0)
        yaw = np.broadcast_to(np.asarray(yaw, float), (n_mounts, len(yaw)))
        pitch = np.broadcast_to(np.asarray(pitch, float), yaw.shape)
    else:
        lo, hi = np.radians(spec.pitch_range_deg)
        # uniform over the zone of the sphere: sin(pitch) uniform
        sinp = rng.uniform(math.sin(lo), math.sin(hi), size=(n_mounts, spec.count))
        pitch = np.degrees(np.arcsin(sinp))
        yaw = rng.uniform(0.0, 360.0, size=(n_mounts, spec.count))
    view, right, up = view_from_yaw_pitch(np.radians(yaw), np.radians(pitch))
    return view, right, up, np.asarray(yaw), np.asarray(pitch)


# Measured on the office's 0.1 m evaluation grid (4,689,643 samples kept of 4.8 M): a
# traced peak of 286 MB, 64 B per kept sample (points and weights, 32 B, twice while the
# blocks are joined), and 307 MB of resident memory, the rest a block's working memory
# (the free-space rays and open3d's answers) well under 100 B per sample of a block.
SAMPLE_BYTES = 64
SAMPLE_BLOCK = 500_000  # samples generated and tested for free space at once
BLOCK_SAMPLE_BYTES = 100


def _guard(count: int, what: str, per_item: int, key: str = "use a coarser sampling") -> None:
    """Refuse, before allocating, a sampling whose arrays would exceed the memory budget."""

    need = count * per_item + min(count, SAMPLE_BLOCK) * BLOCK_SAMPLE_BYTES
    check_memory(need, what, f"{count:,} samples", memory_budget(), key)


def box_count(box: AoiBox, spacing: float | None) -> int:
    if spacing is None and box.count is not None:
        return int(box.count)
    step = spacing if spacing is not None else box.spacing_m
    return int(np.prod([max(1, round((box.hi[i] - box.lo[i]) / step)) for i in range(3)], dtype=np.int64))


def _box_blocks(box: AoiBox, spacing: float | None, rng: np.random.Generator):
    """The samples of one box in blocks of about SAMPLE_BLOCK (M, 3): grid cell centres (x
    slowest, z fastest) or ``box.count`` uniform random points (one draw)."""
    lo, hi = np.asarray(box.lo), np.asarray(box.hi)
    if spacing is None and box.count is not None:
        yield lo + rng.uniform(size=(box.count, 3)) * (hi - lo)
        return
    step = spacing if spacing is not None else box.spacing_m
    axes = [lo[i] + _grid_1d(hi[i] - lo[i], step) * (hi[i] - lo[i]) for i in range(3)]
    per_x = len(axes[1]) * len(axes[2])
    yz = np.stack([a.ravel() for a in np.meshgrid(axes[1], axes[2], indexing="ij")], axis=1)
    rows = max(1, SAMPLE_BLOCK // per_x)
    for a in range(0, len(axes[0]), rows):
        xs = axes[0][a : a + rows]
        block = np.empty((len(xs) * per_x, 3))
        block[:, 0] = np.repeat(xs, per_x)
        block[:, 1:] = np.tile(yz, (len(xs), 1))
        yield block


def sample_aoi(spec: SceneSpec, caster, spacing: float | None = None, seed_offset: int = 0):
    """The area of interest's samples (J, 3) and weights (J,); ``spacing`` resamples every
    box on that grid (the evaluation sampling), else each box's own sampling. Samples
    inside the environment's solids are dropped when ``spec.free_space``. Generated and
    tested in blocks; the memory is checked (SAMPLE_BYTES per sample) before any block."""
    rng = np.random.default_rng([spec.seed, 2, seed_offset])
    total = sum(box_count(box, spacing) for box in spec.aoi)
    what = "the evaluation sampling" if spacing is not None else "the area-of-interest sampling"
    key = "raise evaluation_spacing_m" if spacing is not None else "raise the boxes' spacing_m or lower their count"
    _guard(total, f"{what} of scene {spec.name!r}", SAMPLE_BYTES, key)
    pts, wts = [], []
    for box in spec.aoi:
        for q in _box_blocks(box, spacing, rng):
            if spec.free_space and len(q):
                q = q[~caster.inside(q)]
            pts.append(q)
            wts.append(np.full(len(q), box.weight))
    points, weights = np.concatenate(pts), np.concatenate(wts)
    if len(points) == 0:
        raise InputError(
            f"scene {spec.name!r}: no area-of-interest sample lies in free space; is the mesh in metres with z up "
            "(-s unit=, -s up=), and do its faces face into the rooms? (a room exported as one closed box has "
            "its normals outwards, so its inside reads as solid: flip them, or set free_space = false)"
        )
    return np.ascontiguousarray(points), weights


def evaluation_points(spec: SceneSpec, caster) -> tuple[np.ndarray, np.ndarray]:
    """The dense evaluation sampling (every AoI box on a grid of evaluation_spacing_m)."""
    if spec.evaluation_spacing_m is None:
        raise InputError(f"scene {spec.name!r} has no evaluation sampling (evaluation_spacing_m)")
    return sample_aoi(spec, caster, spec.evaluation_spacing_m, seed_offset=1)


# ---------------------------------------------------------------- visibility


# Counted: a visible pair costs 4 B in the blocks' kept indices, 4 B in the joined array and
# 1 B of matrix data, and the instance's checks and its parquet copy add about as much
# again (14 B are counted); a pair of a block being listed and cast about 120 B (indices,
# owners, both ends, the rays). Checked on the 40,000-viewpoint office: 49.7 M visible
# pairs, 14 x 49.7 M + 120 x 4 M = 1.18 GB estimated, a peak resident memory of 1.12 GB
# for the whole build.
VISIBLE_PAIR_BYTES = 14
BLOCK_PAIR_BYTES = 120
ESTIMATE_ABOVE = 50_000_000  # pose x point pairs above which the pass is estimated first
ESTIMATE_POSES, ESTIMATE_POINTS, ESTIMATE_RAYS = 256, 50_000, 200_000


def _visibility_need(visible: float, in_view: float) -> float:
    return VISIBLE_PAIR_BYTES * visible + BLOCK_PAIR_BYTES * min(in_view, PAIRS_PER_BLOCK)


def estimate_visibility(positions, views, rights, ups, points, camera: CameraModel, caster, occlusion=True) -> dict:
    """What the visibility pass would take, from a sample before any full pass: up to
    ESTIMATE_POSES poses (evenly spaced) x ESTIMATE_POINTS points (evenly spaced) through the
    field-of-view test, and up to ESTIMATE_RAYS of their pairs in view ray cast (a fixed
    subset). Returns the estimated pairs in view and visible pairs, the memory
    (:func:`_visibility_need`) and the seconds the full pass would take on this machine
    (for messages only; nothing depends on it)."""
    import time

    f = np.float64
    P, J = len(positions), len(points)
    pi = np.unique(np.linspace(0, P - 1, min(P, ESTIMATE_POSES)).astype(np.int64))
    ji = np.unique(np.linspace(0, J - 1, min(J, ESTIMATE_POINTS)).astype(np.int64))
    arrs = [np.ascontiguousarray(np.asarray(a, f)[pi]) for a in (positions, views, rights, ups)]
    q = np.ascontiguousarray(np.asarray(points, f)[ji])
    cam = camera.as_array()
    counts = np.empty(len(pi), np.int64)
    count_all_in_view(*(a[:1] for a in arrs), q[:1], cam, counts[:1])  # loads the compiled test: not timed
    t0 = time.perf_counter()
    count_all_in_view(*arrs, q, cam, counts)
    fov_s = (time.perf_counter() - t0) / max(1, len(pi) * len(ji))
    share_in_view = counts.sum() / max(1, len(pi) * len(ji))
    share_visible, ray_s = share_in_view, 0.0
    if occlusion and counts.sum():
        ptr = np.zeros(len(pi) + 1, np.int64)
        np.cumsum(counts, out=ptr[1:])
        idx = np.empty(int(ptr[-1]), np.int64)
        list_all_in_view(*arrs, q, cam, ptr, idx)
        owner = np.repeat(np.arange(len(pi)), counts)
        sel = np.unique(np.linspace(0, len(idx) - 1, min(len(idx), ESTIMATE_RAYS)).astype(np.int64))
        t0 = time.perf_counter()
        blocked = caster.segment_blocked(arrs[0][owner[sel]], q[idx[sel]])
        ray_s = (time.perf_counter() - t0) / len(sel)
        share_visible = share_in_view * (1.0 - float(blocked.mean()))
    in_view, visible = share_in_view * P * J, share_visible * P * J
    return {
        "pairs": P * J,
        "pairs_in_view": in_view,
        "visible_pairs": visible,
        "bytes": _visibility_need(visible, in_view),
        "seconds": 2 * fov_s * P * J + ray_s * in_view,
    }


def visibility(
    positions,
    views,
    rights,
    ups,
    points,
    camera: CameraModel,
    caster,
    occlusion=True,
    progress=None,
    budget=None,
    estimate: dict | None = None,
):
    """(J, P) CSC bool: pose p sees point j (in view and range, free line of sight).

    positions, views, rights, ups: (P, 3); points: (J, 3). The memory is checked against
    ``budget`` (bytes; default :func:`cpo.core.memory.memory_budget`) before any full pass, from
    ``estimate`` (:func:`estimate_visibility`, computed here when the pass is large), again
    after the field-of-view test has counted the pairs in view, and while the blocks are
    cast. The field-of-view test runs over all pairs (compiled, counting first); rays are
    cast only for the pairs in view, in blocks of poses of about PAIRS_PER_BLOCK pairs.
    Returns the matrix and counts of the pairs."""

    f = np.float64
    P, J = len(positions), len(points)
    cam = camera.as_array()
    budget = memory_budget() if budget is None else budget
    hint = "use fewer mounts or orientations, or a coarser area-of-interest sampling"
    if estimate is None and P * J > ESTIMATE_ABOVE:
        estimate = estimate_visibility(positions, views, rights, ups, points, camera, caster, occlusion)
    if estimate is not None:
        what = f"{P:,} poses x {J:,} points, about {estimate['visible_pairs']:,.0f} visible pairs estimated"
        check_memory(estimate["bytes"], "the visibility matrix", what + " from a sample of them", budget, hint)
    arrs = [np.ascontiguousarray(a, f) for a in (positions, views, rights, ups, points)]
    counts = np.empty(P, np.int64)
    count_all_in_view(*arrs[:4], arrs[4], cam, counts)
    in_view = int(counts.sum())
    share = (
        1.0
        if estimate is None or not estimate["pairs_in_view"]
        else estimate["visible_pairs"] / estimate["pairs_in_view"]
    )
    check_memory(
        _visibility_need(min(1.0, 1.25 * share) * in_view, in_view),
        "the visibility matrix",
        f"{P:,} poses x {J:,} points, {in_view:,} pairs in view",
        budget,
        hint,
    )
    indptr_parts, index_parts = [np.zeros(1, np.int64)], []
    total = 0
    a = 0
    cum = np.cumsum(counts)
    while a < P:
        base = cum[a - 1] if a else 0
        b = int(np.searchsorted(cum, base + PAIRS_PER_BLOCK, side="right"))
        b = min(max(b, a + 1), P)
        idx, kept = _visible_block(arrs, cam, counts, a, b, caster if occlusion else None)
        index_parts.append(idx.astype(np.int32))
        indptr_parts.append(total + np.cumsum(kept))
        total += int(kept.sum())
        # the visible pairs so far, extrapolated over the pairs in view still to cast
        done = int(cum[b - 1])
        check_memory(
            _visibility_need(total * in_view / max(1, done), in_view),
            "the visibility matrix",
            f"{P:,} poses x {J:,} points: {total:,} visible pairs in the first {b:,} poses",
            budget,
            hint,
        )
        if progress is not None:
            progress(b, P)
        a = b
    indptr = np.concatenate(indptr_parts)
    indices = np.concatenate(index_parts) if index_parts else np.zeros(0, np.int32)
    A = sp.csc_matrix((np.ones(len(indices), bool), indices, indptr), shape=(len(points), P))
    return A, {"n_pairs_in_view": in_view, "n_pairs_occluded": in_view - int(A.nnz)}


def _visible_block(arrs: list, cam, counts: np.ndarray, a: int, b: int, caster):
    """Poses a..b-1: the points each sees, in pose order ((K,) point ids) and how many per
    pose ((b - a,)); the pairs in view are listed (compiled), then the occluded ones
    dropped by casting their segments (``caster``; None: no occlusion)."""
    c = counts[a:b]
    ptr = np.zeros(b - a + 1, np.int64)
    np.cumsum(c, out=ptr[1:])
    idx = np.empty(int(ptr[-1]), np.int64)
    list_all_in_view(*(x[a:b] for x in arrs[:4]), arrs[4], cam, ptr, idx)
    if caster is None or not len(idx):
        return idx, c
    owner = np.repeat(np.arange(b - a), c)
    free = ~caster.segment_blocked(arrs[0][a:b][owner], arrs[4][idx])
    return idx[free], np.bincount(owner[free], minlength=b - a)


# ---------------------------------------------------------------- the instance


def scene_instance(spec: SceneSpec, mesh=None, timer: StepTimer | None = None, progress=None):
    """The instance of a scene: every (mount, orientation) a candidate pose; points: the
    area of interest's optimization sampling. mesh: the environment (default: the spec's)."""

    timer = timer or StepTimer()
    mesh = scene_mesh(spec) if mesh is None else mesh
    verts = np.asarray(mesh.vertices, np.float64)
    faces = np.asarray(mesh.faces, np.int64)
    caster = RayCaster(verts, faces, backend=spec.ray_backend)
    rng = np.random.default_rng([spec.seed, 1])
    positions, normals, region_of = _mounts(spec, mesh, rng)
    n_sampled = len(positions)
    if spec.free_space:  # a camera cannot hang inside a wall, a lintel or a pillar
        keep = ~caster.inside(positions)
        positions, normals, region_of = positions[keep], normals[keep], region_of[keep]
        if len(positions) == 0:
            raise InputError(
                f"scene {spec.name!r}: every one of the {n_sampled:,} mounts lies inside a solid of the "
                "environment; check the mount regions' offset_m and normal, and the mesh's units and up axis"
            )
    timer.lap("mounts")
    view, right, up, yaw, pitch = orientation_frames(spec.orientations, len(positions), rng)
    timer.lap("orientations")
    points, weights = sample_aoi(spec, caster)
    timer.lap("points")
    N, K = view.shape[:2]
    P = N * K
    # pose p = mount p // K, orientation p % K (mount-major)
    mount = np.repeat(np.arange(N), K)
    kk = np.tile(np.arange(K), N)
    frames = (positions[mount], view.reshape(-1, 3), right.reshape(-1, 3), up.reshape(-1, 3), points)
    estimate = None
    if P * len(points) > min(ESTIMATE_ABOVE, spec.max_pairs):
        estimate = estimate_visibility(*frames, spec.camera, caster, spec.occlusion)
    if P * len(points) > spec.max_pairs:
        raise InputError(_max_pairs_message(spec, P, len(points), estimate))
    A, pair_counts = visibility(*frames, spec.camera, caster, spec.occlusion, progress, estimate=estimate)
    timer.lap("visibility")
    cols, extra = _pose_columns(positions, normals, region_of, mount, kk, view, right, up, yaw, pitch)
    counts = {
        "n_mounts_sampled": int(n_sampled),
        "n_mounts_in_solids": int(n_sampled - N),
        "n_positions": int(N),
        "n_orientations": int(K),
        "n_candidate_poses": int(P),
        "n_poses": int(P),
        "n_points": len(points),
        "nnz": int(A.nnz),
        "n_coverable_points": int((np.bincount(A.indices, minlength=len(points)) > 0).sum()),  # no row-wise copy
        "total_weight": float(weights.sum()),
        **pair_counts,
    }
    meta = _meta(spec, caster, counts, timer)
    return Instance(
        poses_table(cols, A, extra),
        points_table(points, weights),
        A,
        positions_table(positions, normals),
        meta,
        (verts, faces),
    )


def _max_pairs_message(spec: SceneSpec, P: int, J: int, estimate: dict) -> str:
    return (
        f"scene {spec.name!r}: {P:,} poses x {J:,} points = {P * J:,} pairs to test, more than max_pairs = "
        f"{spec.max_pairs:,}; use fewer mounts or a coarser area-of-interest sampling, or raise the limit "
        f"(-s max_pairs={P * J}, or max_pairs = {P * J} in the scene file): from a sample of the pairs the build "
        f"would take about {estimate['seconds']:,.0f} s on this machine and its matrix about "
        f"{human(estimate['bytes'])} of memory ({estimate['visible_pairs']:,.0f} visible pairs)"
    )


def _mounts(spec: SceneSpec, mesh, rng: np.random.Generator):
    """Every mount region's mounts: positions (N, 3), normals (N, 3), region index (N,)."""
    for region in spec.mounts:
        if region.sampling == "random" or region.kind == "surface":
            _guard(region.count * spec.orientations.per_mount, f"mount region {region.name!r}", 8 * 3 * 8)
    pos, nrm, region_of = [], [], []
    for i, region in enumerate(spec.mounts):
        p, n = mount_points(region, mesh, rng)
        pos.append(p)
        nrm.append(n)
        region_of.append(np.full(len(p), i, np.int32))
    return np.concatenate(pos), np.concatenate(nrm), np.concatenate(region_of)


def _pose_columns(positions, normals, region_of, mount, kk, view, right, up, yaw, pitch) -> tuple[dict, dict]:
    """The poses table's geometry and extra columns; pose p = mount p // K, orientation p % K."""
    cols = {
        "candidate_id": np.arange(len(mount)),
        "position_id": mount,
        "orientation": kk,
        "pos": positions[mount],
        "view": view.reshape(-1, 3),
        "up": up.reshape(-1, 3),
        "right": right.reshape(-1, 3),
        "normal": normals[mount],
    }
    # yaw from the mount's heading, as physical poses and the continuous model measure it
    # (the designer and the refine method turn cameras by it)
    heading = np.degrees(mount_headings(positions, normals))[mount]
    offset = (yaw.reshape(-1) - heading + 180.0) % 360.0 - 180.0
    extra = {
        "yaw_deg": yaw.reshape(-1),
        "yaw_offset_deg": offset,
        "pitch_deg": pitch.reshape(-1),
        "region": region_of[mount],
    }
    return cols, extra


def _meta(spec: SceneSpec, caster, counts: dict, timer: StepTimer) -> dict:
    """The metadata of a scene instance: its spec, scene summary, rule, frame and counts."""
    source = {"builtin": spec.builtin} if spec.builtin else {"mesh": spec.mesh, "sha256": sha256_of(Path(spec.mesh))}
    return {
        "profile": "scene",
        "variant": "scene",
        "params": asdict(spec),
        "scene": {
            "name": spec.name,
            "quality": spec.quality,
            "n_cameras": spec.n_cameras,
            "regions": [r.name or f"{r.kind} {i}" for i, r in enumerate(spec.mounts)],
            "source": source,
        },
        "rule": {
            "kind": "physical-raycast",
            "camera": asdict(spec.camera),
            "occlusion": bool(spec.occlusion),
            "ray_backend": caster.backend,
        },
        "frame": {"units": "m", "up_axis": "z", "metres_per_unit": 1.0, "ray_backend": caster.backend},
        "counts": counts,
        "timings_s": dict(timer.times),
    }


def spec_of(instance) -> SceneSpec:
    """The SceneSpec a scene instance was built from (its metadata)."""
    meta = instance.meta
    if meta.get("profile") != "scene":
        raise InputError(f"instance {instance.name!r} is not a scene (profile {meta.get('profile')!r})")

    d = _thaw(meta["params"])
    d = {k: v for k, v in d.items() if k in {f.name for f in fields(SceneSpec)}}
    return scene_from_dict(d)
