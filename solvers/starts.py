"""Instance poses to start a method from: the pose of an orientation nearest at a mount,
and the poses of a saved Result's cameras (``cpo solve --start``, the designer)."""

from __future__ import annotations

import numpy as np

from cpo.core.errors import InputError


def nearest_pose(instance, mount: int, yaw: float | None, pitch: float | None, orientation: int | None) -> int | None:
    """The instance pose at a mount closest to an orientation (thesis: the same grid index,
    else the mount's first pose; physical: the nearest yaw, measured from the mount's
    heading, and pitch); None without poses."""
    ids = np.flatnonzero(instance.position_of_pose == mount)
    if len(ids) == 0:
        return None
    cols = instance.poses.column_names
    if "yaw_offset_deg" not in cols or yaw is None or pitch is None:
        o = instance.column("poses", "orientation")[ids]
        exact = ids[o == orientation] if orientation is not None else ids[:0]
        return int(exact[0]) if len(exact) else int(ids[0])
    y = instance.column("poses", "yaw_offset_deg")[ids]
    p = instance.column("poses", "pitch_deg")[ids]
    return int(ids[int(np.argmin((y - yaw) ** 2 + (p - pitch) ** 2))])


def start_poses(instance, result) -> tuple[int, ...]:
    """Instance pose ids to start a method from: each camera of a Result (its pose, or the
    nearest pose at its mount)."""
    out, off = [], []
    for k, c in enumerate(result.cameras):
        p = None
        if c.pose_id is not None:
            p = int(c.pose_id)
            if p >= instance.n_poses:
                raise InputError(
                    f"camera {k} of the start is pose {p}, but {instance.name!r} has poses 0..{instance.n_poses - 1}"
                )
        elif c.position_id is not None:
            p = nearest_pose(instance, c.position_id, c.yaw_offset_deg, c.pitch_deg, c.orientation)
        if p is None:
            off.append(f"camera {k} ({c.source})")
        else:
            out.append(p)
    if off:
        raise InputError(
            "a start needs cameras at the instance's mounts; these are not: "
            + ", ".join(off)
            + " (a multiresolution cluster-centre camera, or another instance's)"
        )
    return tuple(dict.fromkeys(out))
