"""Candidate-pose filters shared by the profiles."""

from __future__ import annotations


def cov_min_rule(n_points: int, n_cameras: int, factor: float = 0.7) -> int:
    """The thesis's minimum coverage of a candidate pose: int(factor * J / n), for J control
    points and n cameras (factor 0.7 in the thesis; the physical profile uses 0.25)."""
    return int(factor * n_points / n_cameras)
