"""Resource guards: estimate what a build will need from its inputs, and refuse clearly
before allocating instead of being killed by the kernel.

The memory budget is ``--max-memory`` (``CPO_MAX_MEMORY``; e.g. ``8G``, ``512M``), by default
60 % of the machine's physical memory. A vehicle whose extents are implausible for a
vehicle in metres (outside 0.5-60 m) is refused unless its length or its file's unit is
given.
"""

from __future__ import annotations

import contextlib
import contextvars
import math
import os
import re

from cpo.errors import InputError, ResourceError

PLAUSIBLE_M = (0.5, 60.0)
UNIT_GUESSES = (("mm", 1e-3), ("cm", 1e-2), ("dm", 0.1), ("in", 0.0254), ("ft", 0.3048))
DEFAULT_SHARE = 0.6
_UNITS = {"": 1, "B": 1, "K": 2**10, "KB": 2**10, "M": 2**20, "MB": 2**20, "G": 2**30, "GB": 2**30, "T": 2**40}


def physical_memory() -> int:
    """Bytes of physical memory of this machine (0 if unknown)."""
    try:
        return int(os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):
        return 0


def parse_size(text: str | int | float) -> int:
    """'8G', '512M', '1.5GB' or a number of bytes -> bytes."""
    if isinstance(text, int | float):
        if not text > 0:
            raise InputError(f"memory limit must be positive, got {text}")
        return int(text)
    m = re.fullmatch(r"\s*([0-9]*\.?[0-9]+)\s*([KMGT]?B?)\s*", str(text).upper())
    if not m:
        raise InputError(f"memory limit: expected a size like 8G or 512M, got {text!r}")
    value = float(m.group(1)) * _UNITS[m.group(2)]
    if not value > 0:
        raise InputError(f"memory limit must be positive, got {text!r}")
    return int(value)


_LIMIT: contextvars.ContextVar[int | None] = contextvars.ContextVar("cpo_max_memory", default=None)


@contextlib.contextmanager
def memory_limit(limit: str | int | float | None):
    """Within this block, builds use the memory budget ``limit`` ("8G"; None: unchanged),
    e.g. ``cpo.instance(..., max_memory="8G")`` and ``--max-memory``; the library never
    writes the environment variable."""
    if limit is None:
        yield
        return
    token = _LIMIT.set(parse_size(limit))
    try:
        yield
    finally:
        _LIMIT.reset(token)


def memory_budget(limit: str | int | float | None = None) -> int:
    """The memory budget in bytes: ``limit``, else the enclosing :func:`memory_limit`, else
    $CPO_MAX_MEMORY (read here, at the edge), else 60 % of RAM."""
    if limit is None:
        limit = _LIMIT.get() or os.environ.get("CPO_MAX_MEMORY") or None
    if limit is not None:
        return parse_size(limit)
    ram = physical_memory()
    return int(DEFAULT_SHARE * ram) if ram else 8 * 2**30


def human(n: float) -> str:
    for unit in ("B", "KiB", "MiB", "GiB", "TiB"):
        if abs(n) < 1024 or unit == "TiB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1024
    return f"{n:.1f} TiB"


def check_memory(estimate: float, what: str, detail: str, budget: int, hint: str) -> None:
    """Refuse with a ResourceError when ``estimate`` bytes exceed ``budget``."""
    if estimate > budget:
        raise ResourceError(
            f"{what} would need about {human(estimate)} of memory ({detail}), more than the allowed "
            f"{human(budget)} (--max-memory); {hint}"
        )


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
    if fits:
        _, unit, f = min(fits)
        guess = f"; read in {unit} it would be {longest * f:.3g} m long: -s unit={unit}"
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
