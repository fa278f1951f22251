"""Running a solve in a child process, so that a crash of a solver library (PySCIPOpt's
wheel can abort the whole process with heap corruption inside SCIP's NLP heuristics,
scipopt/scip#211) becomes an error the caller can report instead of a dead command.

The child is a fresh interpreter (``python -m cpo.solvers.isolation IN OUT``) that imports
only the called function's module, so it works whatever the caller's main script does;
the function (a module-level one), its arguments and its result travel as pickles through
temporary files.
"""

from __future__ import annotations

import importlib
import os
import pickle
import signal
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class Outcome:
    """ok: the function returned ``value``; otherwise ``error`` says what happened (an
    exception in the child, a signal that killed it, or the wall-clock limit)."""

    ok: bool
    value: Any = None
    error: str = ""


def run_isolated(fn, *args, timeout: float | None = None, **kwargs) -> Outcome:
    """Call the module-level function ``fn(*args, **kwargs)`` in a child process; never
    raises for the child's sake. timeout: seconds of wall clock after which it is killed."""
    with tempfile.TemporaryDirectory(prefix="cpo-child-") as tmp:
        src, dst = os.path.join(tmp, "in.pkl"), os.path.join(tmp, "out.pkl")
        with open(src, "wb") as fh:
            pickle.dump((fn.__module__, fn.__qualname__, args, kwargs), fh)
        proc = subprocess.Popen(
            [sys.executable, "-m", "cpo.solvers.isolation", src, dst], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE
        )
        try:
            _, err = proc.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.communicate()
            return Outcome(False, error=f"the child process ran past its {timeout:g} s limit and was stopped")
        except KeyboardInterrupt:
            proc.kill()
            raise
        if os.path.exists(dst):
            with open(dst, "rb") as fh:
                return pickle.load(fh)
        code = proc.returncode
        tail = err.decode(errors="replace").strip().splitlines()[-3:]
        if code < 0:
            try:
                name = signal.Signals(-code).name
            except ValueError:
                name = f"signal {-code}"
            return Outcome(
                False,
                error=f"the solver's process was killed by {name} (a crash inside the solver "
                f"library){': ' + ' / '.join(tail) if tail else ''}",
            )
        return Outcome(
            False, error=f"the solver's process exited with status {code} without a result: {' / '.join(tail)}"
        )


def _main(src: str, dst: str) -> None:

    with open(src, "rb") as fh:
        module, name, args, kwargs = pickle.load(fh)
    fn = importlib.import_module(module)
    for part in name.split("."):
        fn = getattr(fn, part)
    try:
        out = Outcome(True, fn(*args, **kwargs))
    except Exception as e:  # reported to the parent
        out = Outcome(False, error=f"{type(e).__name__}: {e}")
    tmp = dst + ".tmp"
    with open(tmp, "wb") as fh:
        pickle.dump(out, fh)
    os.replace(tmp, dst)


if __name__ == "__main__":
    # run the importable module's _main, so that the Outcome pickled is cpo.solvers.isolation's
    importlib.import_module("cpo.solvers.isolation")._main(sys.argv[1], sys.argv[2])
