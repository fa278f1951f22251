"""A vehicle's size, checked: the extents a mesh reads as (metres unless its length or unit
is given) against what a vehicle measures, and the memory a physical-profile build of it
will need (estimated from its extents and the profile's parameters, before any allocation).

A vehicle whose longest horizontal side is implausible in metres (outside 0.5-60 m) is
refused unless its length or its file's unit is given, naming the unit that would make it
the size of a typical vehicle.
"""

from __future__ import annotations

import math

from cpo.core.errors import InputError

PLAUSIBLE_M = (0.5, 60.0)
UNIT_GUESSES = (("mm", 1e-3), ("cm", 1e-2), ("dm", 0.1), ("in", 0.0254), ("ft", 0.3048))


def check_vehicle_extents(extents, length_given: bool, unit_given: bool, source: str, up: str = "") -> None:
    """Refuse a vehicle whose longest horizontal side is outside PLAUSIBLE_M metres when
    neither its length nor its file's unit was given, naming the unit that would make it
    about the size of a typical vehicle; ``up``: how the up axis was chosen."""
    longest = max(float(extents[0]), float(extents[1]))
    lo, hi = PLAUSIBLE_M
    if length_given or unit_given or lo <= longest <= hi:
        return
    ext = " x ".join(f"{e:.4g}" for e in extents)
    fits = [
        (abs(math.log(longest * f / 6.0)), unit, f) for unit, f in UNIT_GUESSES if lo <= longest * f <= hi
    ]  # the unit that makes it the size of a typical vehicle (about 6 m)
    guess = ""
    if fits:  # every unit that gives a vehicle's size, the likeliest (nearest 6 m) first: a 12 m fire
        # truck in dm and a 3 m car in inches read alike, so none is chosen for the user
        said = {"in": "inches", "ft": "feet"}
        shown = [f"in {said.get(unit, unit)} {longest * f:.3g} m (-s unit={unit})" for _, unit, f in sorted(fits)]
        guess = "; it would be " + ", ".join(shown) + " long"
    raise InputError(
        f"{source}: the vehicle measures {ext} units; read as metres its longest side would be {longest:.4g} m, "
        f"outside the plausible {lo:g}-{hi:g} m: give its length (-s length=METRES) or the file's unit "
        f"(-s unit=mm|cm|dm|m|in|ft){guess}" + (f" (up axis: {up})" if up and up != "given" else "")
    )


TYPICAL_M = (2.5, 25.0)  # from a small car to an articulated bus or a large mining truck


def size_notes(extents) -> list[str]:
    """A note when a plausible size is still unusual for a vehicle (e.g. a 1 m tractor)."""
    longest = max(float(extents[0]), float(extents[1]))
    lo, hi = TYPICAL_M
    if lo <= longest <= hi:
        return []
    return [
        f"the vehicle is {longest:.3g} m long, unusual for a vehicle (cars 3.5-5.5 m, vans and trucks 5-12 m, "
        "buses 10-18 m, mining trucks up to 15 m): if that is not its size, give -s length=METRES or -s unit="
    ]


def physical_estimate(extents, area: float, params) -> tuple[float, str]:
    """(bytes, what) a physical-profile build of a vehicle with ``extents`` (m) and surface
    ``area`` (m^2) will need at its peak: the voxel grid of the mounts, the mount-point
    line-of-sight pairs, the orientation arrays and the visibility matrix."""
    pitch = params.mounts.spacing_m
    dims = [math.ceil(e / pitch) + 6 for e in extents]
    voxels = float(dims[0]) * dims[1] * dims[2]
    grid = 24.0 * voxels  # bool grids, the int32 dilation and three int32 Sobel gradients
    mounts = 2.0 * area / pitch**2
    pts = params.points
    half_x, half_y = extents[0] / 2, extents[1] / 2
    if pts.layout == "bowl":
        ring_area = math.pi * pts.ground_radius_m**2
        n_points = (
            ring_area / pts.spacing_m**2 + 2 * math.pi * pts.top_radius_m * (pts.height_m or 3.0) / pts.spacing_m**2
        )
    else:
        ring_area = math.pi * (max(half_x, half_y) + pts.outer_m) ** 2 - 4 * half_x * half_y
        n_points = max(ring_area, 1.0) / pts.spacing_m**2
    far = params.camera.far_m
    near_share = min(1.0, math.pi * far**2 / max(ring_area, 1e-9))
    pairs = mounts * n_points * near_share
    k = params.orientations.count()
    fov = min(1.0, math.radians(params.camera.hfov_deg) * math.radians(params.camera.vfov_deg) / math.pi)
    nnz = pairs * k * fov * 0.5
    total = grid + 24.0 * pairs + 96.0 * mounts * k + 13.0 * nnz
    detail = (
        f"voxel grid {dims[0]} x {dims[1]} x {dims[2]} at {pitch:g} m, about {mounts:.3g} mounts x {k} "
        f"orientations, {n_points:.3g} control points, {pairs:.3g} line-of-sight pairs, visibility about "
        f"{nnz:.3g} nonzeros"
    )
    return total, detail
