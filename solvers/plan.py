"""One solve, planned once: :func:`plan` checks the model, the method spec with its
options, the gap and a Pareto front's size before any instance is built; :meth:`Plan.on`
binds the plan to an instance (a scene's own model when none was given, the instance's
room for n cameras, its sampling seed); :func:`execute` runs the bound plan against a
:class:`~cpo.core.timing.Deadline`. The Python API (:func:`cpo.solve`, :func:`cpo.pareto`),
the command line, the benchmark harness and the designer all go through these three."""

from __future__ import annotations

import dataclasses
import math
import numbers
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from cpo.core.errors import InputError
from cpo.core.params import apply_overrides
from cpo.core.progress import SolveProgress
from cpo.core.timing import Deadline
from cpo.generators.rules import rule_of
from cpo.models.problem import Model
from cpo.models.specs import MaxCoverage, as_model, scene_model

from . import registry
from .biobjective import Front, pareto
from .options import Context, ExactOptions
from .settle import spent


@dataclass(frozen=True)
class Plan:
    """A validated solve. method: the method spec as given ("multires:highs@k=95");
    model: the model; options: the method's options, validated; gap, seed, threads: the
    call's; pareto: n_max, the front n = 1..n_max with an exact method instead of one solve;
    scene_default: when the model was not named, the fields (strings or values) that a scene
    instance's own k-coverage model takes instead of ``model`` (with ``scene_quality``, a
    quality function's text); None once the plan is bound to an instance (:meth:`on`)."""

    method: str
    model: Model
    options: Any
    gap: float = 1e-4
    seed: int = 0
    threads: int | None = None
    pareto: int | None = None
    scene_default: Mapping[str, Any] | None = None
    scene_quality: str | None = None
    option_values: Mapping[str, Any] = field(default_factory=dict)  # the call's own options (the spec's are re-read)

    @property
    def name(self) -> str:
        """The registered name of the method that runs the model (the spec's, or for a
        bi-objective model the method that runs it with the spec's as its inner method)."""
        return registry.for_model(self.method, self.model.kind)[0].name

    def model_on(self, inst) -> Model:
        """The model this plan solves on ``inst``: on a scene without a named model, the
        scene's own; else :attr:`model`."""
        if self.scene_default is not None and inst.meta.get("profile") == "scene":
            return apply_overrides(scene_model(inst, quality=self.scene_quality), dict(self.scene_default))
        return self.model

    def on(self, inst) -> Plan:
        """This plan bound to ``inst``: its model decided and checked against the method, the
        instance's room for n cameras, its sampling seed and the method's distance rule."""
        spec = self.model_on(inst)
        m, values = registry.for_model(self.method, spec.kind)
        options = self.options
        if not isinstance(options, m.options):  # the instance's model is run by another method
            options = m.make_options(values | dict(self.option_values))
        registry.check_seed(inst.name, inst.sampling_seed, self.method, self.seed)
        if self.pareto is None:
            _check_n(inst, spec, getattr(m, "one_per_position", None) is not False)
        if getattr(spec, "min_distance_m", None) and not m.keeps_distance:
            keep = ", ".join(x.name for x in registry.methods() if x.keeps_distance and spec.kind in x.models)
            raise InputError(f"{m.name} does not keep a minimum distance between cameras (min_distance_m); use {keep}")
        return dataclasses.replace(self, model=spec, options=options, scene_default=None, scene_quality=None)


def plan(
    model=None,
    method: str = "highs",
    *,
    n: int | None = None,
    gap: float = 1e-4,
    seed: int = 0,
    threads: int | None = None,
    options=None,
    pareto: int | None = None,
    scene_default: Mapping[str, Any] | None = None,
    scene_quality: str | None = None,
    **method_options: Any,
) -> Plan:
    """A :class:`Plan`, every part checked that needs no instance: the model (a Model; None:
    MaxCoverage with ``n`` cameras, default 5, or on a scene the scene's own model), the
    method spec and its options (``options``: its options dataclass; ``method_options``:
    its fields by name), the gap in [0, 1), pareto's n_max >= 1 with an exact method.
    scene_default, scene_quality: see :class:`Plan` (the command line's unnamed model)."""
    if isinstance(gap, bool) or not (isinstance(gap, int | float) and math.isfinite(gap) and 0 <= gap < 1):
        raise InputError(f"gap: the relative gap must be in [0, 1), got {gap!r}")
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral) or not 0 <= int(seed) < 2**63:
        raise InputError(f"seed: expected a whole number from 0 to 2**63 - 1, got {seed!r}")
    if model is None:
        model = MaxCoverage(n=5 if n is None else n)
        scene_default = {**(scene_default or {}), **({} if n is None else {"n": n})}
    elif n is not None:
        raise InputError("give the number of cameras either as n= or in the model, not both")
    spec = as_model(model)
    m, values = registry.for_model(str(method), spec.kind)
    if type(options) is ExactOptions and m.options is not ExactOptions and issubclass(m.options, ExactOptions):
        options = m.options(**vars(options))  # a meta method's inner exact options, given as ExactOptions
    opts = m.make_options(values | method_options, options)
    if pareto is not None:
        if m.family != "exact":
            raise InputError(f"the Pareto front needs an exact method, got {m.name}")
        if isinstance(pareto, bool) or not isinstance(pareto, int) or pareto < 1:
            raise InputError(f"pareto: n_max must be an integer >= 1, got {pareto!r}")
    return Plan(
        str(method), spec, opts, float(gap), int(seed), threads, pareto, scene_default, scene_quality, method_options
    )


def deadline_of(time_limit: float | None, start: float | None = None, stop=None) -> Deadline:
    """The Deadline of a call's ``time_limit`` (seconds, positive and finite; None: none)
    from ``start`` (a perf_counter reading; now), ended early by the event ``stop``."""
    if time_limit is not None and (
        isinstance(time_limit, bool) or not isinstance(time_limit, int | float) or not (0 < time_limit < math.inf)
    ):
        raise InputError(f"time_limit: expected a positive number of seconds, got {time_limit!r}")
    d = Deadline.of(time_limit, start)
    return dataclasses.replace(d, stop=stop) if stop is not None else d


def context(deadline: Deadline | None, p: Plan, progress=False, *, label: str = "") -> Context:
    """The Context of one run of ``p`` (its seed, threads and gap) under ``deadline``, with
    a progress display (``progress``: a SolveProgress, or show it: True, False, None on a
    terminal)."""
    show = SolveProgress(label, show=progress, maximize=p.model.maximize)
    prog = progress if isinstance(progress, SolveProgress) else show
    return Context(deadline=deadline or Deadline(None), seed=p.seed, threads=p.threads, gap=p.gap, progress=prog)


def execute(p: Plan, inst, deadline: Deadline | None = None, progress=False) -> Any:
    """Run plan ``p`` (bound to ``inst`` here when it is not yet) on ``inst`` within
    ``deadline``: a verified Result, or with ``p.pareto`` a :class:`Front`."""
    p = p.on(inst)
    ctx = context(deadline, p, progress, label="pareto" if p.pareto is not None else p.method)
    try:
        if p.pareto is not None:
            opts = p.options if isinstance(p.options, ExactOptions) else None
            return pareto(inst, p.pareto, p.name, ctx, p.model.one_per_position, opts)
        m, _ = registry.for_model(p.method, p.model.kind)
        if ctx.deadline.expired():  # the start-up and loading took the whole limit: no method runs
            return spent(inst, p.model, m.name, ctx)
        rule_of(inst, prepared=True)  # paid before the method shares out its time, not after it
        return m.run(inst, p.model, p.options, ctx)
    finally:
        ctx.progress.close()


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


__all__ = ["Front", "Plan", "context", "deadline_of", "execute", "plan"]
