"""Short names for the common generator parameters, shared by the command line's flags and
the Python API's keyword arguments (``cpo.instance(mesh=..., length=9.5, up="y")``); any
parameter can also be set by its dotted key (``camera.far_m``)."""

from __future__ import annotations

from typing import Any

SHORTCUTS = {
    # every profile
    "n_cameras": "n_cameras",
    "cov_min": "cov_min",
    "length": "source.length_m",
    "unit": "source.unit",
    "up": "source.up_axis",
    "size": "source.cube_size",
    "remove_ground": "source.remove_ground",
    "centre": "source.centre",
    "front": "source.front",
    # physical profile
    "spacing": "mounts.spacing_m",
    "min_height": "mounts.min_height_m",
    "mount_parts": "mounts.parts",
    "no_mount_parts": "mounts.exclude_parts",
    "keep_out": "mounts.keep_out",
    "mount_surface": "mounts.surface",
    "camera": "camera.model",
    "hfov": "camera.hfov_deg",
    "vfov": "camera.vfov_deg",
    "near": "camera.near_m",
    "far": "camera.far_m",
    "intrinsics": "camera.intrinsics",
    "yaw_range": "orientations.yaw_range_deg",
    "yaw_step": "orientations.yaw_step_deg",
    "pitch_min": "orientations.pitch_min_deg",
    "pitch_max": "orientations.pitch_max_deg",
    "pitch_step": "orientations.pitch_step_deg",
    "points": "points.layout",
    "point_spacing": "points.spacing_m",
    "ring_outer": "points.outer_m",
    "ring_inner": "points.inner_m",
    "zones": "points.zones",
    "self_max": "self_max_fraction",
    "ray_backend": "ray_backend",
    # thesis profile
    "step": "step_deg",
    "steps": "steps",
    "seed": "seed",
    "on_plane": "on_plane",
}


def overrides_from(values: dict[str, Any]) -> dict[str, Any]:
    """Dotted-key overrides from short names or parameter keys (None values are skipped;
    unknown keys are refused when the parameters are applied)."""
    return {SHORTCUTS.get(k, k): v for k, v in values.items() if v is not None}
