"""Wall-clock bookkeeping: per-step timings and the deadline of a whole command."""

from __future__ import annotations

import os
import threading
import time
from dataclasses import dataclass, field

PROCESS_AGE_CAP_S = 10.0  # more is not cpo's own start-up (a wrapper that exec'd it late)


def process_start() -> float:
    """The perf_counter reading at which this process started (Linux: /proc/self/stat's
    start time), so that a command's time limit also covers the interpreter's start and
    the imports; now where that is unknown, at most PROCESS_AGE_CAP_S back."""
    now = time.perf_counter()
    try:
        with open("/proc/self/stat") as f:
            after_name = f.read().rsplit(")", 1)[1].split()
        age = time.clock_gettime(time.CLOCK_BOOTTIME) - int(after_name[19]) / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError, AttributeError):
        return now
    return now - min(max(age, 0.0), PROCESS_AGE_CAP_S)


@dataclass
class StepTimer:
    """Wall time per named step, in seconds: ``lap(name)`` adds the time since the last lap."""

    times: dict[str, float] = field(default_factory=dict)
    _t: float = field(default_factory=lambda: time.perf_counter())

    def lap(self, name: str) -> None:
        now = time.perf_counter()
        self.times[name] = round(self.times.get(name, 0.0) + now - self._t, 4)
        self._t = now


@dataclass(frozen=True)
class Deadline:
    """The end of a time limit that started at ``start`` (perf_counter seconds).

    One deadline is created when a command (or an API call) starts and handed down to every
    step, so that a limit covers the whole work: loading, reductions, warm start, model
    build, solve and verification. ``limit`` None means no limit. ``stop``: an event that
    ends it early when set (the designer's stop button); every part made by :meth:`sub`
    shares it."""

    limit: float | None
    start: float = field(default_factory=lambda: time.perf_counter())  # looked up at call time (clock hooks)
    outer: float | None = None  # the whole call's limit when this is a part of it (see :meth:`sub`)
    stop: threading.Event | None = field(default=None, compare=False, repr=False)

    def stopped(self) -> bool:
        return self.stop is not None and self.stop.is_set()

    @property
    def user_limit(self) -> float | None:
        """The limit the user gave for the whole call (what a Result records), not the part
        of it that a phase was given."""
        return self.outer if self.outer is not None else self.limit

    @classmethod
    def of(cls, limit: float | None, start: float | None = None) -> Deadline:
        """A deadline of ``limit`` seconds from ``start`` (a perf_counter reading; now)."""
        if start is None:
            return cls(None if limit is None else float(limit))
        return cls(None if limit is None else float(limit), start=float(start))

    def elapsed(self) -> float:
        return time.perf_counter() - self.start

    def remaining(self, floor: float = 0.0) -> float | None:
        """Seconds left (at least ``floor``), None without a limit (``floor`` once stopped)."""
        if self.stopped():
            return floor
        if self.limit is None:
            return None
        return max(self.limit - self.elapsed(), floor)

    def expired(self) -> bool:
        return self.stopped() or (self.limit is not None and self.elapsed() >= self.limit)

    def share(self, fraction: float, floor: float = 0.0) -> float | None:
        """A ``fraction`` of the time left (at least ``floor``), None without a limit."""
        left = self.remaining()
        return None if left is None else max(left * fraction, floor)

    def sub(self, limit: float | None) -> Deadline:
        """A deadline starting now that ends at ``limit`` seconds or at this one, whichever is first."""
        left = self.remaining()
        if limit is None:
            return Deadline(left, outer=self.user_limit, stop=self.stop)
        part = float(limit) if left is None else min(float(limit), left)
        return Deadline(part, outer=self.user_limit, stop=self.stop)
