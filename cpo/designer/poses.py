"""A design's cameras: mount, angles (or the thesis grid's orientation), locked. The poses
they are nearest to, and the poses of a saved Result: :mod:`cpo.solvers.starts`."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class DesignCamera:
    """mount: candidate position id; yaw, pitch: degrees (physical: offset from the
    mount's heading and angle below the horizon); orientation: thesis grid index (thesis
    instances); locked: kept by "optimize the rest"."""

    mount: int
    yaw: float = 0.0
    pitch: float = 30.0
    orientation: int = 0
    locked: bool = False
