"""The Python API: one call per task. The command line, the benchmark harness and the
designer are thin layers over these functions.

    import cpo
    inst = cpo.instance("bulldozer-128")                        # catalog name, folder, or built name
    inst = cpo.instance(mesh="truck.glb", length=9.5, up="y")   # a mesh / voxel file + parameters
    res = cpo.solve(inst, n=5, method="highs", time_limit=60)   # any registered method
    res = cpo.solve(inst, model=cpo.SetCover(p=0.95), method="greedy-lazy")
    front = cpo.pareto(inst, n_max=8)
    cpo.export(inst, "bd128.mps", model=cpo.MaxCoverage(n=5))
    cpo.methods()                                               # the registry
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from cpo.analysis.dask_grid import run_grid_dask
from cpo.analysis.harness import Grid, load_grid, run_grid
from cpo.core.errors import InputError
from cpo.core.memory import memory_limit
from cpo.generators.point_clouds import read_cloud
from cpo.generators.supervoxels import supervoxels as _supervoxels
from cpo.instances.build import build_instance, model_parts, open_instance
from cpo.instances.catalog import CATALOG
from cpo.instances.parameters import overrides_from
from cpo.instances.presets import PRESETS
from cpo.models.export import check_target, export_model
from cpo.models.specs import MaxCoverage, as_model, scene_model
from cpo.solvers import registry
from cpo.solvers.exact import fixed_problem
from cpo.solvers.options import Context
from cpo.solvers.plan import deadline_of, execute, plan
from cpo.solvers.result import load_result as _load

__all__ = [
    "bench",
    "catalog",
    "export",
    "instance",
    "load_result",
    "methods",
    "pareto",
    "presets",
    "scene_model",
    "solve",
    "supervoxels",
]


def instance(
    name: str | os.PathLike | None = None,
    *,
    mesh: str | os.PathLike | None = None,
    voxels: str | os.PathLike | None = None,
    scene: str | os.PathLike | None = None,
    profile: str | None = None,
    preset: str | None = None,
    folder: str | None = None,
    force: bool = False,
    max_memory: str | int | None = None,
    client=None,
    **params: Any,
):
    """Build or load an instance.

    name: a catalog name (``cpo.catalog()``), the path of an instance folder, or the name of
    an instance built earlier; or mesh / voxels: a file of your own; or scene: a scene
    description (TOML/JSON, the scene profile). profile: "thesis", "physical", "pub4" or
    "scene"; preset: a named parameter set (``cpo.presets()``); folder: the instance
    folder's name; force: rebuild; max_memory: refuse builds estimated above this ("8G");
    client: a distributed.Client on which a physical build computes its poses in blocks of
    mounts (the same instance as a serial build).
    params: generator parameters by short name (length, up, unit, spacing, hfov, far, ...;
    see :data:`cpo.instances.parameters.SHORTCUTS`) or dotted key as a dict entry
    (``**{"camera.far_m": 15}``)."""

    overrides = overrides_from(params)
    if sum(x is not None for x in (name, mesh, voxels, scene)) != 1:
        raise InputError("cpo.instance: give exactly one of a name, mesh=FILE, voxels=FILE or scene=FILE")
    common = {"profile": profile, "overrides": overrides, "preset": preset}
    build = {**common, "instance_name": folder, "force": force, "client": client}
    if name is not None:
        if str(name) in CATALOG:
            with memory_limit(max_memory):
                return build_instance(str(name), **build).instance
        return open_instance(name, **common).instance
    with memory_limit(max_memory):
        return build_instance(mesh=mesh, voxels=voxels, scene=scene, **build).instance


def parts(mesh: str | os.PathLike, max_memory: str | int | None = None, **params: Any) -> list[dict]:
    """The parts of a vehicle model (a file or a folder of part files) before building:
    one dict per part with name, material, triangles, extents (metres, after the physical
    profile's normalization) and whether cameras may be mounted on it under ``params``
    (unit, up, length, mount_parts, no_mount_parts, ... as for :func:`instance`)."""
    with memory_limit(max_memory):
        rows, _ = model_parts(mesh, overrides_from(params))
    return rows


def solve(
    inst,
    model=None,
    method: str = "highs",
    *,
    n: int | None = None,
    time_limit: float | None = None,
    gap: float = 1e-4,
    seed: int = 0,
    threads: int | None = None,
    progress: bool | None = False,
    options=None,
    stop=None,
    **method_options: Any,
):
    """Solve ``model`` (default: cpo.MaxCoverage(n=5), or with ``n`` cameras; on a scene, its
    k-coverage, :func:`scene_model`) on ``inst``
    (an Instance or anything :func:`instance` takes) with a registered ``method`` (a name or
    a method spec like "multires:highs"). time_limit covers the whole call (seconds); stop:
    a threading.Event that ends it early from outside (the best solution found is kept);
    gap: the relative gap at which a result is optimal; seed, threads: for stochastic
    methods and solvers; progress: report incumbent and bound on stderr (None: on a
    terminal); options: the method's options dataclass; method_options: its fields by name
    (e.g. inner="highs", k=(95,) for multires). Everything but the instance is checked
    before the instance is built (:func:`cpo.solvers.plan.plan`). Returns a verified
    :class:`cpo.Result`."""
    deadline = deadline_of(time_limit, stop=stop)
    p = plan(model, method, n=n, gap=gap, seed=seed, threads=threads, options=options, **method_options)
    if not hasattr(inst, "visibility"):
        inst = instance(inst)
    return execute(p, inst, deadline, progress)


def pareto(
    inst,
    n_max: int = 10,
    method: str = "highs",
    *,
    time_limit: float | None = None,
    gap: float = 1e-4,
    seed: int = 0,
    threads: int | None = None,
    one_per_position: bool = True,
    progress: bool | None = False,
    stop=None,
):
    """The best coverage for n = 1 .. n_max with an exact method, each with its proof or gap
    (a :class:`cpo.solvers.biobjective.Front`; the time limit is shared; stop: as for
    :func:`solve`)."""

    deadline = deadline_of(time_limit, stop=stop)
    model = MaxCoverage(one_per_position=one_per_position)
    p = plan(model, method, gap=gap, seed=seed, threads=threads, pareto=n_max)
    if not hasattr(inst, "visibility"):
        inst = instance(inst)
    return execute(p, inst, deadline, progress)


def export(
    inst,
    path: str | os.PathLike,
    model=None,
    format: str | None = None,
    modelling: str = "auto",
    *,
    reduced: bool = False,
    seed: int = 0,
):
    """Write ``model`` (default cpo.MaxCoverage(n=5)) on ``inst`` as MPS or LP (format from
    the suffix by default); modelling: "pyomo", "matrix" or "auto" as in solving; reduced:
    max coverage after cpo's LP reduced-cost fixing against its warm start (``seed``), the
    model its MIP solves (the same optimum; the names file says what was fixed). Returns an
    :class:`cpo.models.export.Exported`: the model file, the names file (variable names ->
    pose ids), the rows, columns and nonzeros read back from the file, and its size."""

    check_target(path)  # before the instance is built and the reductions run
    if not hasattr(inst, "visibility"):
        inst = instance(inst)
    spec = as_model(model or MaxCoverage())
    fixed = fixed_problem(inst, spec, Context(seed=int(seed))) if reduced else None
    return export_model(inst, spec, Path(path), format, modelling, reduced=fixed)


def bench(
    grid,
    out: str | os.PathLike | None = None,
    *,
    client=None,
    dask: str | None = None,
    workers: int | None = None,
    share: str = "folder",
    max_runs: int | None = None,
    threads: int | None = None,
    progress: bool | None = None,
) -> Path:
    """Run (or resume) a benchmark grid (a file or a loaded Grid) and return its JSONL file.

    Serially by default (``threads``: solver threads per cell); on Dask with ``client`` (a
    distributed.Client), ``dask=ADDRESS`` (a scheduler) or ``dask="local"`` (a LocalCluster
    of ``workers`` single-threaded workers, default one per core); see
    :mod:`cpo.analysis.dask_grid`."""

    if max_runs is not None and (isinstance(max_runs, bool) or not isinstance(max_runs, int) or max_runs < 0):
        raise InputError(f"max_runs: expected a whole number of runs >= 0 (or none for all), got {max_runs!r}")
    g = grid if isinstance(grid, Grid) else load_grid(grid)
    if client is None and dask is None:
        if workers is not None:
            raise InputError("workers sizes the LocalCluster of a Dask run: give dask='local' too")
        return run_grid(g, out, max_runs, show_progress=progress, threads=threads)

    return run_grid_dask(
        g,
        out,
        address=None if dask in (None, "local") else dask,
        client=client,
        n_workers=workers,
        max_runs=max_runs,
        show_progress=progress,
        share=share,
    )


def methods(family: str | None = None) -> list[dict]:
    """The registry: one dict per method (name, family, models, options with defaults,
    stochastic, one_per_position, summary)."""

    return [m.describe() for m in registry.methods(family)]


def catalog() -> list[dict]:
    """The named instances: name, default profile, description."""

    return [{"name": e.name, "profile": e.default_profile, "description": e.description} for e in CATALOG.values()]


def presets() -> list[dict]:

    return [
        {"name": p.name, "profile": p.profile, "overrides": p.overrides, "description": p.description}
        for p in PRESETS.values()
    ]


def supervoxels(points, colors=None, normals=None, k: int = 100, **options: Any):
    """Supervoxels of a point cloud with the thesis's Pub3 method (position, colour and
    normal; adaptive seeds from a Fibonacci histogram of the normals; dynamic re-seeding;
    outliers left unassigned as label -1). ``points``: (N, 3) array, an open3d PointCloud,
    or a point cloud file (PLY, PCD, XYZ...: its colours and normals are used); colors:
    (N, 3) RGB 0..255; normals: (N, 3), estimated with open3d when None. options: variant
    ("pub3", "slic3d", "thesis-cpo"), radius (the search radius S in the cloud's units),
    seed, normalizers ("squared" or "as-written"), max_iter, m -- see
    :func:`cpo.generators.supervoxels.supervoxels`. Returns a ``Supervoxels`` (labels (N,),
    centres, normals, colors, sizes, radius, history)."""
    if isinstance(points, (str, os.PathLike)):
        with memory_limit(options.pop("max_memory", None)):
            pts, col, nrm = read_cloud(points)
        colors = col if colors is None else colors
        normals = nrm if normals is None else normals
        points = pts
    return _supervoxels(points, colors, normals, k, **options)


def load_result(path: str | os.PathLike):
    """A Result saved with ``Result.to_json(path)``."""

    return _load(path)
