"""Benchmark grids on Dask distributed: the same cells as :func:`cpo.analysis.harness.run_grid`,
one Dask task each, on a laptop (a ``LocalCluster``) or on any cluster with a scheduler
address (``dask scheduler`` / ``dask worker ADDRESS``, or any deployment that gives one).

* Each distinct instance is built once, by a task the instance's cells depend on. The
  instance reaches the cells through the instance directory (``share="folder"``, the
  default: the build task returns the folder, each cell reads it; workers need the same
  ``CPO_DATA_DIR`` and ``CPO_INSTANCE_DIR``, e.g. on a shared filesystem, which a
  LocalCluster has) or through Dask itself (``share="dask"``: the Instance object travels
  to the workers; no shared filesystem needed).
* Only this process writes the JSONL file, one line per finished cell, so no line is
  written twice: a cell whose worker dies is re-run elsewhere by the scheduler (and after
  ``distributed.scheduler.allowed-failures`` deaths it is recorded as ``status=error``).
  A cell that raises is recorded as ``status=error`` with its message and the grid goes
  on; a resumed grid skips the cells already in the file. The lines are the serial run's
  (same keys and values, timings and start times aside), in completion order.
* Solver threads per cell: a worker runs as many cells at once as it has threads, so each
  cell gets the host's cores divided by the worker threads on that host (at least 1): a
  LocalCluster of one single-threaded worker per core gives every cell one thread.

    cpo bench analysis/grids/smoke.toml --dask                 # LocalCluster, one worker per core
    cpo bench analysis/grids/smoke.toml --dask tcp://host:8786 # that cluster
"""

from __future__ import annotations

import contextlib
import os
import uuid
from collections import defaultdict
from pathlib import Path

from cpo.core.errors import InputError
from cpo.core.instance import load_instance_folder
from cpo.core.progress import progress
from cpo.instances.build import build_instance

from .harness import Grid, append_line, build_request, failed_line, pending_runs, prepare_output, run_cell

SHARES = ("folder", "dask")


def _build(inst_name: str, profile: str | None, share: str, threads: dict):
    """The build task: the instance's folder (share="folder") or the Instance itself."""
    _limit_threads(threads)

    built = build_instance(**build_request(inst_name, profile))
    return str(built.folder) if share == "folder" else built.instance


_LOADED: dict[str, object] = {}  # this worker process's last instance read from a folder


def _cell(grid: Grid, inst_name: str, instance, method: str, seed: int, tl, threads: dict) -> dict:
    """The cell task: its JSON line."""
    n = _limit_threads(threads)
    if isinstance(instance, str):  # a folder: read once per worker process while its cells run
        if instance not in _LOADED:
            _LOADED.clear()
            _LOADED[instance] = load_instance_folder(instance)
        instance = _LOADED[instance]
    return run_cell(grid, inst_name, instance, method, seed, tl, threads=n)


def _limit_threads(threads: dict) -> int:
    """This worker's share of its host's cores (also for the compiled kernels)."""
    try:
        from distributed import get_worker

        n = int(threads.get(get_worker().address, 1))
    except ValueError:  # not on a worker (a test calling the task directly)
        n = 1
    import numba

    numba.set_num_threads(max(1, min(n, numba.config.NUMBA_NUM_THREADS)))
    return n


def threads_per_cell(client) -> dict[str, int]:
    """worker address -> solver threads per cell: the host's cores / worker threads on it."""
    info = client.scheduler_info(n_workers=-1)["workers"]
    cores = client.run(os.cpu_count)
    by_host: dict[str, int] = defaultdict(int)
    for w in info.values():
        by_host[w["host"]] += int(w["nthreads"])
    return {a: max(1, int(cores.get(a) or 1) // max(1, by_host[w["host"]])) for a, w in info.items()}


def local_cluster(n_workers: int | None = None):
    """A LocalCluster of single-threaded worker processes (default: one per core), quiet,
    reachable only by this process: TLS with temporary credentials (``security=True``: a
    client without them, from another process, is refused), every listener on 127.0.0.1,
    and the scheduler's HTTP routes (Dask always serves them) on a random loopback port."""
    from distributed import LocalCluster

    n = n_workers or os.cpu_count() or 1
    return LocalCluster(
        n_workers=n,
        threads_per_worker=1,
        processes=True,
        security=True,
        host="127.0.0.1",
        dashboard_address="127.0.0.1:0",
        silence_logs=40,
    )


@contextlib.contextmanager
def dask_client(address: str | None = None, n_workers: int | None = None, client=None):
    """``client`` as it is, else a Client of the cluster at ``address``, else of a new
    LocalCluster (:func:`local_cluster`); what this opened is closed on exit."""
    if client is not None:
        yield client
        return
    from distributed import Client

    cluster = None if address else local_cluster(n_workers)
    c = Client(address) if address else Client(cluster)
    try:
        yield c
    finally:
        c.close()
        if cluster is not None:
            cluster.close()


def run_grid_dask(
    grid: Grid,
    out: str | os.PathLike | None = None,
    address: str | None = None,
    client=None,
    n_workers: int | None = None,
    max_runs: int | None = None,
    show_progress: bool | None = None,
    share: str = "folder",
) -> Path:
    """Run (or resume) ``grid`` on Dask: ``client`` (a distributed.Client), else the cluster
    at ``address``, else a LocalCluster of ``n_workers`` single-threaded workers (default one
    per core), closed afterwards. Returns the results file (see the module docstring)."""
    if share not in SHARES:
        raise InputError(f"share must be one of {', '.join(SHARES)}, got {share!r}")
    from distributed import as_completed
    from distributed.client import FutureCancelledError
    from distributed.scheduler import KilledWorker

    path = prepare_output(grid, out)
    todo = pending_runs(grid, path, max_runs)
    with dask_client(address, n_workers, client) as client:
        threads = threads_per_cell(client)
        builds = {}
        for inst_name in dict.fromkeys(r[0] for r in todo):
            key = f"build-{inst_name}-{uuid.uuid4().hex[:12]}"
            builds[inst_name] = client.submit(_build, inst_name, grid.profile, share, threads, key=key, pure=False)
        cells = {}
        for inst_name, method, seed, tl in todo:
            f = client.submit(_cell, grid, inst_name, builds[inst_name], method, seed, tl, threads, pure=False)
            cells[f] = (inst_name, method, seed, tl)
        del builds  # the cells hold their instance's future
        failures = 0
        with progress(f"bench {grid.name} on Dask", len(cells), show_progress) as bar:
            for f in as_completed(list(cells)):
                inst_name, method, seed, tl = cells.pop(f)
                try:
                    line = f.result()
                except KilledWorker as e:
                    line = failed_line(grid, inst_name, method, seed, tl, e, "its worker died repeatedly")
                except FutureCancelledError as e:
                    line = failed_line(grid, inst_name, method, seed, tl, e, "cancelled")
                except Exception as e:  # the instance's build task raised
                    line = failed_line(grid, inst_name, method, seed, tl, e, "building the instance")
                append_line(path, line)
                failures += line["status"] == "error"
                bar.advance(1)
                if failures:
                    bar.describe(f"bench {grid.name} on Dask ({failures} failed)")
    return path
