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

from cpo.errors import InputError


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
    from cpo.instances.build import build_instance, open_instance
    from cpo.instances.parameters import overrides_from

    if max_memory is not None:
        from cpo.guards import parse_size

        os.environ["CPO_MAX_MEMORY"] = str(parse_size(max_memory))
    overrides = overrides_from(params)
    if sum(x is not None for x in (name, mesh, voxels, scene)) != 1:
        raise InputError("cpo.instance: give exactly one of a name, mesh=FILE, voxels=FILE or scene=FILE")
    common = {"profile": profile, "overrides": overrides, "preset": preset}
    build = {**common, "instance_name": folder, "force": force, "client": client}
    if name is not None:
        from cpo.instances.catalog import CATALOG

        if str(name) in CATALOG:
            return build_instance(str(name), **build).instance
        return open_instance(name, **common).instance
    return build_instance(mesh=mesh, voxels=voxels, scene=scene, **build).instance


def _context(time_limit, gap, seed, threads, progress, maximize=True, label=""):
    from cpo.progress import SolveProgress
    from cpo.solvers.options import Context
    from cpo.timing import Deadline

    if time_limit is not None and not time_limit > 0:
        raise InputError(f"time_limit must be positive (seconds), got {time_limit}")
    if isinstance(progress, SolveProgress):
        prog = progress
    else:
        prog = SolveProgress(label, show=progress, maximize=maximize)
    return Context(deadline=Deadline.of(time_limit), seed=int(seed), threads=threads, gap=float(gap), progress=prog)


def scene_model(inst, n: int | None = None, quality=None, view_values=None, **kw):
    """The k-coverage model of a scene instance: its number of cameras and quality
    function (see :mod:`cpo.models.quality`), unless ``n``, ``quality`` (a Quality or its
    text, e.g. "at-least:2") or ``view_values`` say otherwise; kw: other KCoverage fields."""
    from cpo.models.quality import Quality, parse
    from cpo.models.specs import KCoverage

    scene = inst.meta.get("scene") or {}
    if not scene:
        raise InputError(f"instance {inst.name!r} is not a scene; give the model explicitly")
    if quality is not None:
        view_values = (quality if isinstance(quality, Quality) else parse(str(quality))).values
    elif view_values is None:
        view_values = parse(scene["quality"]).values
    return KCoverage(n=int(scene["n_cameras"] if n is None else n), view_values=tuple(view_values), **kw)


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
    deadline=None,
    **method_options: Any,
):
    """Solve ``model`` (default: cpo.MaxCoverage(n=5), or with ``n`` cameras; on a scene, its
    k-coverage, :func:`scene_model`) on ``inst``
    (an Instance or anything :func:`instance` takes) with a registered ``method`` (a name or
    a method spec like "multires:highs"). time_limit covers the whole call; gap: the
    relative gap at which a result is optimal; seed, threads: for stochastic methods and
    solvers; progress: report incumbent and bound on stderr (None: on a terminal); options:
    the method's options dataclass; method_options: its fields by name (e.g. inner="highs",
    k=(95,) for multires). Returns a verified :class:`cpo.Result`."""
    from cpo.models.specs import Biobjective, MaxCoverage, as_spec
    from cpo.solvers import registry

    ctx = _context(time_limit, gap, seed, threads, progress, label=str(method))
    if deadline is not None:
        import dataclasses

        ctx = dataclasses.replace(ctx, deadline=deadline)
    if not hasattr(inst, "visibility"):
        inst = instance(inst)
    if model is None:
        model = scene_model(inst, n=n) if inst.meta.get("profile") == "scene" else MaxCoverage(n=5 if n is None else n)
    elif n is not None:
        raise InputError("give the number of cameras either as n= or in the model, not both")
    m, values = registry.parse(method)
    values = values | method_options
    if isinstance(model, Biobjective):
        from cpo.solvers.biobjective import lexicographic

        opts = m.make_options(values, options) if m.family == "exact" else None
        return lexicographic(inst, model.p, m.name, ctx, model.one_per_position, opts)
    spec = as_spec(model)
    registry.check_model(m, spec.kind)
    opts = m.make_options(values, options)
    try:
        return m.run(inst, spec, opts, ctx)
    finally:
        ctx.progress.close()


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
    deadline=None,
):
    """The best coverage for n = 1 .. n_max with an exact method, each with its proof or gap
    (a :class:`cpo.solvers.biobjective.Front`; the time limit is shared)."""
    import dataclasses

    from cpo.solvers.biobjective import pareto as _pareto

    ctx = _context(time_limit, gap, seed, threads, progress, label="pareto")
    if deadline is not None:
        ctx = dataclasses.replace(ctx, deadline=deadline)
    if not hasattr(inst, "visibility"):
        inst = instance(inst)
    return _pareto(inst, n_max, method, ctx, one_per_position)


def export(inst, path: str | os.PathLike, model=None, format: str | None = None, modelling: str = "auto"):
    """Write ``model`` (default cpo.MaxCoverage(n=5)) on ``inst`` as MPS or LP (format from
    the suffix by default); modelling: "pyomo", "matrix" or "auto" as in solving. Returns
    (model file, sidecar mapping variable names to pose ids)."""
    from cpo.models.export import export_model
    from cpo.models.specs import MaxCoverage, as_spec

    if not hasattr(inst, "visibility"):
        inst = instance(inst)
    return export_model(inst, as_spec(model or MaxCoverage()), Path(path), format, modelling)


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
    from cpo.analysis.harness import Grid, load_grid, run_grid

    g = grid if isinstance(grid, Grid) else load_grid(grid)
    if client is None and dask is None:
        if workers is not None:
            raise InputError("workers sizes the LocalCluster of a Dask run: give dask='local' too")
        return run_grid(g, out, max_runs, show_progress=progress, threads=threads)
    from cpo.analysis.dask_grid import run_grid_dask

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
    from cpo.solvers import registry

    return [m.describe() for m in registry.methods(family)]


def catalog() -> list[dict]:
    """The named instances: name, default profile, description."""
    from cpo.instances.catalog import CATALOG

    return [{"name": e.name, "profile": e.default_profile, "description": e.description} for e in CATALOG.values()]


def presets() -> list[dict]:
    from cpo.instances.presets import PRESETS

    return [
        {"name": p.name, "profile": p.profile, "overrides": p.overrides, "description": p.description}
        for p in PRESETS.values()
    ]


def load_result(path: str | os.PathLike):
    """A Result saved with ``Result.to_json(path)``."""
    from cpo.solvers.result import load_result as _load

    return _load(path)
