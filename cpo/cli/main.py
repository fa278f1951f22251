"""``cpo``'s entry point: parse, normalize, run one command (its module loads only then)
inside the command's memory budget, with Ctrl-C stopping it cleanly."""

from __future__ import annotations

import importlib
import os
import sys
import time

from cpo.core.errors import Error
from cpo.core.memory import memory_limit
from cpo.core.timing import process_start
from cpo.instances.catalog import DEFAULT_INSTANCE

from .interrupt import stop_on_ctrl_c
from .legacy import normalize
from .parser import build_parser


def _kernel_threads(n: int | None) -> None:
    if n:
        import numba

        numba.set_num_threads(max(1, min(int(n), numba.config.NUMBA_NUM_THREADS)))


def program() -> int:
    """The ``cpo`` program (console script and ``python -m cpo``): :func:`main` with the
    command's clock started at the process's start."""
    return main(started=process_start())


def main(argv: list[str] | None = None, started: float | None = None) -> int:
    """Run the command line ``argv`` (sys.argv's); ``started``: the perf_counter reading
    the command's time limit counts from (default: now)."""
    started = time.perf_counter() if started is None else started
    ap = build_parser()
    args = ap.parse_args(argv)
    args.started = started
    try:
        normalize(args)
    except Error as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    if args.command == "instance" and not (args.name or args.voxels or args.mesh or args.scene):
        ap.error("instance: give a catalog NAME, --voxels FILE, --mesh FILE or --scene FILE")
    if args.command in ("solve", "export") and not (args.name or args.voxels or args.mesh or args.scene or args.orlib):
        args.name = DEFAULT_INSTANCE
    if args.global_threads:
        print(
            f"cpo: cpo --threads N is deprecated (removed in 0.4); write cpo {args.command} ... --threads N",
            file=sys.stderr,
        )
    _kernel_threads(args.global_threads or (getattr(args, "threads", None) if args.command != "bench" else None))
    restore = stop_on_ctrl_c()
    try:
        # the commands (and with them numpy, scipy, numba and every layer) load when one
        # runs, so that --help, --version and a mistyped flag answer at once
        module, _, name = args.func.partition(":")
        run = getattr(importlib.import_module(f"cpo.cli.{module}"), name)
        args.entered = time.perf_counter()  # the interpreter's start and the imports end here
        with memory_limit(getattr(args, "max_memory", None)):  # the whole command, builds and solves
            return int(run(args) or 0)
    except Error as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # the reader of the output went away (`cpo list | head`): stop quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    finally:
        restore()
