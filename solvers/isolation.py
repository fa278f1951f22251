"""Running a solve in a child process, so that a crash of a solver library (PySCIPOpt's
wheel can abort the whole process with heap corruption inside SCIP's NLP heuristics,
scipopt/scip#211) becomes an error the caller can report instead of a dead command.

The child is started with the "spawn" method (a fresh interpreter: no inherited threads or
solver state); the function, its arguments and its result travel by pickling.
"""

from __future__ import annotations

import multiprocessing as mp
import signal
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class Outcome:
    """ok: the function returned ``value``; otherwise ``error`` says what happened (an
    exception in the child, a signal that killed it, or the wall-clock limit)."""

    ok: bool
    value: Any = None
    error: str = ""


def _child(conn, fn, args, kwargs):
    try:
        conn.send(Outcome(True, fn(*args, **kwargs)))
    except BaseException as e:
        conn.send(Outcome(False, error=f"{type(e).__name__}: {e}"))
    finally:
        conn.close()


def run_isolated(fn, *args, timeout: float | None = None, **kwargs) -> Outcome:
    """Call ``fn(*args, **kwargs)`` in a child process; never raises for the child's sake.
    timeout: seconds of wall clock after which the child is killed."""
    ctx = mp.get_context("spawn")
    parent, child = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=_child, args=(child, fn, args, kwargs), daemon=True)
    proc.start()
    child.close()
    try:
        if parent.poll(timeout):
            try:
                out = parent.recv()
            except EOFError:
                out = None
        else:
            out = None
        proc.join(timeout=5 if out is not None else 0.5)
        if out is not None:
            return out
        if proc.is_alive():
            proc.kill()
            proc.join()
            return Outcome(False, error=f"the child process ran past its {timeout:g} s limit and was stopped")
        code = proc.exitcode
        if code is not None and code < 0:
            try:
                name = signal.Signals(-code).name
            except ValueError:
                name = f"signal {-code}"
            return Outcome(
                False, error=f"the solver's process was killed by {name} (a crash inside the solver library)"
            )
        return Outcome(False, error=f"the solver's process exited with status {code} without a result")
    except KeyboardInterrupt:
        proc.kill()
        raise
    finally:
        parent.close()
