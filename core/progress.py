"""Progress display for long work (rich), silent when asked or when nothing is listening."""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Iterator
from typing import Protocol

from cpo.core.errors import InputError


class Progress(Protocol):
    def advance(self, n: float = 1) -> None: ...

    def describe(self, text: str) -> None: ...


class _Silent:
    def advance(self, n: float = 1) -> None:
        pass

    def describe(self, text: str) -> None:
        pass


class _Rich:
    def __init__(self, bar, task):
        self._bar = bar
        self._task = task

    def advance(self, n: float = 1) -> None:
        self._bar.advance(self._task, n)

    def describe(self, text: str) -> None:
        self._bar.update(self._task, description=text)


def enabled() -> bool:
    """Progress bars show on a terminal unless CPO_PROGRESS=0; CPO_PROGRESS=1 forces them."""
    flag = os.environ.get("CPO_PROGRESS", "")
    if flag.lower() in ("0", "false", "no", "off"):
        return False
    if flag.lower() in ("1", "true", "yes", "on"):
        return True
    if flag:
        raise InputError(f"CPO_PROGRESS={flag[:40]!r}: expected 0 (no progress bars) or 1 (always), or unset")
    return sys.stderr.isatty()


@contextlib.contextmanager
def progress(description: str, total: float | None, show: bool | None = None) -> Iterator[Progress]:
    """A progress bar on stderr for ``total`` units of work."""
    if not (enabled() if show is None else show):
        yield _Silent()
        return
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, TextColumn, TimeElapsedColumn, TimeRemainingColumn
    from rich.progress import Progress as RichProgress

    bar = RichProgress(
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
        console=Console(stderr=True),
        transient=False,
    )
    with bar:
        task = bar.add_task(description, total=total)
        yield _Rich(bar, task)


class SolveProgress:
    """Progress of a long solve on stderr: elapsed time, incumbent, bound and gap, at most
    every ``every`` seconds (a line each time; one line rewritten in place on a terminal).
    Methods call :meth:`update` as often as they like; :meth:`silent` reports nothing."""

    def __init__(self, label: str = "", show: bool | None = None, every: float = 5.0, maximize: bool = True):
        import time

        self.label = label
        self.show = enabled() if show is None else bool(show)
        self.every = float(every)
        self.maximize = maximize
        self._t0 = time.perf_counter()
        self._last = -1e9
        self._tty = sys.stderr.isatty()
        self.incumbent: float | None = None
        self.bound: float | None = None
        self.note = ""

    @classmethod
    def silent(cls) -> SolveProgress:
        return cls(show=False)

    def update(
        self, incumbent: float | None = None, bound: float | None = None, note: str | None = None, force: bool = False
    ) -> None:
        import math
        import time

        if incumbent is not None and math.isfinite(incumbent):
            better = self.incumbent is None or (
                incumbent > self.incumbent if self.maximize else incumbent < self.incumbent
            )
            if better:
                self.incumbent = float(incumbent)
        if bound is not None and math.isfinite(bound):
            self.bound = float(bound)
        if note is not None:
            self.note = note
        if not self.show:
            return
        now = time.perf_counter()
        if not force and now - self._last < self.every:
            return
        self._last = now
        self._print(now - self._t0)

    def _print(self, elapsed: float) -> None:
        inc = "-" if self.incumbent is None else f"{self.incumbent:.6g}"
        bnd = "-" if self.bound is None else f"{self.bound:.6g}"
        gap = "-"
        if self.incumbent is not None and self.bound is not None:
            gap = f"{100 * abs(self.bound - self.incumbent) / max(abs(self.incumbent), 1e-9):.3f} %"
        line = f"  {self.label} {elapsed:7.1f} s  incumbent {inc}  bound {bnd}  gap {gap}  {self.note}".rstrip()
        if self._tty:
            sys.stderr.write("\r" + line[:150].ljust(150))
        else:
            sys.stderr.write(line + "\n")
        sys.stderr.flush()

    def close(self) -> None:
        if self.show and self._tty and self._last > -1e9:
            sys.stderr.write("\n")
            sys.stderr.flush()
