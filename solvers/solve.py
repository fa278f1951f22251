"""Running one method: the one place where a model, a method spec and the call's limits
become a :class:`~cpo.solvers.options.Context` and a verified Result. The Python API
(:func:`cpo.solve`), the benchmark harness and the designer all call :func:`run_method`."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from cpo.core.errors import InputError
from cpo.core.progress import SolveProgress
from cpo.core.timing import Deadline
from cpo.generators.rules import rule_of
from cpo.models.specs import MaxCoverage, as_model, scene_model

from . import registry
from .options import Context, ExactOptions


def context(
    time_limit: float | None = None,
    gap: float = 1e-4,
    seed: int = 0,
    threads: int | None = None,
    progress: bool | SolveProgress | None = False,
    *,
    label: str = "",
    maximize: bool = True,
    deadline: Deadline | None = None,
) -> Context:
    """The Context of one call: its deadline (``time_limit`` seconds from now, or the given
    ``deadline``; with both, whichever ends first, keeping the deadline's stop event), seed,
    threads, gap and progress display."""
    if time_limit is not None and not time_limit > 0:
        raise InputError(f"time_limit must be positive (seconds), got {time_limit}")
    if isinstance(progress, SolveProgress):
        prog = progress
    else:
        prog = SolveProgress(label, show=progress, maximize=maximize)
    ctx = Context(deadline=Deadline.of(time_limit), seed=int(seed), threads=threads, gap=float(gap), progress=prog)
    if deadline is None:
        return ctx
    left = deadline.remaining()
    if time_limit is not None and (left is None or time_limit < left):  # the call's own limit ends first
        deadline = Deadline(float(time_limit), stop=deadline.stop)
    return dataclasses.replace(ctx, deadline=deadline)


def _check_n(inst, spec, per_mount_rule: bool) -> None:
    """Refuse exactly n cameras where the instance cannot hold n: more than its poses, or
    (one camera per mount, when the method keeps that rule -- the thesis's heuristics do
    not) more than its mounts with a pose."""
    n = getattr(spec, "n", None)
    if n is None or not getattr(spec, "exact_n", False):
        return
    if per_mount_rule and getattr(spec, "one_per_position", False):
        room, what = len(np.unique(inst.position_of_pose)), "mounts with a candidate pose (one camera per mount)"
    else:
        room, what = inst.n_poses, "candidate poses"
    if n > room:
        raise InputError(
            f"n = {n:,} cameras: {inst.name} has {room:,} {what}, so at most n = {room:,} "
            "(or -p exact_n=false for at most n)"
        )


def run_method(
    inst,
    model=None,
    method: str = "highs",
    *,
    n: int | None = None,
    time_limit: float | None = None,
    gap: float = 1e-4,
    seed: int = 0,
    threads: int | None = None,
    progress: bool | SolveProgress | None = False,
    options=None,
    deadline: Deadline | None = None,
    **method_options: Any,
):
    """:func:`cpo.solve` on an Instance (see its docstring)."""
    ctx = context(time_limit, gap, seed, threads, progress, label=str(method), deadline=deadline)
    if model is None:
        model = scene_model(inst, n=n) if inst.meta.get("profile") == "scene" else MaxCoverage(n=5 if n is None else n)
    elif n is not None:
        raise InputError("give the number of cameras either as n= or in the model, not both")
    spec = as_model(model)
    m, values = registry.for_model(method, spec.kind)
    registry.check_seed(inst.name, inst.sampling_seed, str(method), ctx.seed)
    _check_n(inst, spec, getattr(m, "one_per_position", None) is not False)
    if spec.min_distance_m and not m.keeps_distance:
        keep = ", ".join(x.name for x in registry.methods() if x.keeps_distance and spec.kind in x.models)
        raise InputError(f"{m.name} does not keep a minimum distance between cameras (min_distance_m); use {keep}")
    values = values | method_options
    if type(options) is ExactOptions and m.options is not ExactOptions and issubclass(m.options, ExactOptions):
        options = m.options(**vars(options))  # a meta method's inner exact options, given as ExactOptions
    opts = m.make_options(values, options)
    rule_of(inst, prepared=True)  # paid before the method shares out its time, not after it
    try:
        return m.run(inst, spec, opts, ctx)
    finally:
        ctx.progress.close()
