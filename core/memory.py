"""The memory budget: how much a build or a solve may allocate, and the one refusal when an
estimate (made from the inputs, before allocating) is above it, instead of being killed by
the kernel.

The budget is ``--max-memory`` (``CPO_MAX_MEMORY``; e.g. ``8G``, ``512M``), by default 60 % of
the machine's physical memory. The estimates themselves live with the code that knows the
sizes (the generators, the OR-Library reader, the solvers).
"""

from __future__ import annotations

import contextlib
import contextvars
import os
import re

from cpo.core.errors import InputError, ResourceError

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
