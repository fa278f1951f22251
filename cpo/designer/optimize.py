"""Optimizing a design: the locked cameras stay, a method places or improves the others
(swap local search, the exact MIP warm-started from the design, the continuous refine)."""

from __future__ import annotations

import numpy as np

from cpo.api import solve
from cpo.core.errors import InputError
from cpo.models.specs import MaxCoverage, scene_model

from .poses import DesignCamera


def optimize(
    design,
    method: str = "local-search",
    n: int | None = None,
    keep_locked: bool = True,
    time_limit: float = 60.0,
    stop=None,
    progress=None,
):
    """Let a method fill or improve ``design`` (a :class:`cpo.designer.design.Design`): the locked cameras stay (when
    ``keep_locked``), the others are free; n cameras in all (default: as many as now).
    Methods: local-search (swap search from the current design), highs (the exact MIP
    warm-started from it), refine (continuous orientation, physical instances). On a
    scene, local-search and highs optimize the scene's k-coverage model. time_limit: seconds;
    stop: a threading.Event that ends the run from outside (the panel's "stop")."""

    n = n or max(len(design.cameras), 1)
    locked = [c for c in design.cameras if c.locked] if keep_locked else []
    if len(locked) > n:
        raise InputError(f"{len(locked)} cameras are locked, more than the n = {n} asked for")
    kw = {"time_limit": time_limit, "progress": progress or False, "stop": stop}
    if method == "refine" and not design.physical:
        raise InputError("refine turns cameras continuously: it needs a physical instance")
    scene = design.instance.meta.get("profile") == "scene"
    design.last_bound = None
    if scene:  # k-coverage: a locked camera's views still count twice, so it is fixed as its nearest pose
        return _optimize_fixed(design, method, n, locked, kw)
    # max coverage: the locked cameras, exactly as they are, see their points; the method
    # places the other n - len(locked) cameras on the points they miss, at the other mounts
    seen = np.zeros(design.instance.n_points, bool)
    for c in locked:
        seen[design.seen(c)] = True
    taken = {c.mount for c in locked}
    free = [m for m in range(design.instance.positions.num_rows) if m not in taken]
    pose_ids = np.flatnonzero(np.isin(design.instance.position_of_pose, free))
    sub = design.instance.cut(free, np.flatnonzero(~seen)) if locked else design.instance
    to_sub = {int(p): i for i, p in enumerate(pose_ids)} if locked else None
    k = n - len(locked)
    if k == 0:
        return design.to_result()
    if method == "refine":
        r = solve(sub, MaxCoverage(n=k, continuous=True), "refine", **kw)
        placed = [DesignCamera(free[c.position_id] if locked else c.position_id, c.yaw_offset_deg, c.pitch_deg)
                  for c in r.cameras]  # fmt: skip
    else:
        start = [design.nearest_pose(c) for c in design.cameras if c not in locked]
        start = [p for p in start if p is not None and (to_sub is None or p in to_sub)]
        start = [to_sub[p] for p in start] if to_sub is not None else start
        r = solve(sub, MaxCoverage(n=k), method, **kw, start=tuple(dict.fromkeys(start))[:k])
        placed = [_camera_of_pose(design, int(pose_ids[c.pose_id]) if locked else int(c.pose_id)) for c in r.cameras]
    design.change(list(locked) + placed)
    if r.bound is not None:  # on the whole design: what the locked cameras see, plus the bound on the rest
        design.last_bound = float(design.instance.weights[seen].sum()) + float(r.bound)
    return r


def _camera_of_pose(design, pose: int) -> DesignCamera:
    row = design.instance.pose(pose)
    if design.physical:
        return DesignCamera(int(row["position_id"]), float(row["yaw_offset_deg"]), float(row["pitch_deg"]))
    return DesignCamera(int(row["position_id"]), orientation=int(row["orientation"]))


def _optimize_fixed(design, method: str, n: int, locked: list, kw: dict):
    """A scene's k-coverage with the locked cameras fixed as their nearest poses."""
    start = [design.nearest_pose(c) for c in design.cameras]
    fixed = tuple(design.nearest_pose(c) for c in locked)
    opts = {"start": tuple(p for p in start if p is not None), "fixed": tuple(p for p in fixed if p is not None)}
    r = solve(design.instance, scene_model(design.instance, n=n), method, **kw, **opts)
    new = list(locked) + [_camera_of_pose(design, c.pose_id) for c in r.cameras if c.pose_id not in opts["fixed"]]
    design.change(new)
    return r
