"""solvers/plan.py: one solve planned once. Everything that needs no instance is refused
before one is built; the plan binds to an instance (a scene's own model when none was
named); only a Deadline travels below the API (the API takes time_limit, and stop)."""

from __future__ import annotations

import inspect
import threading

import pytest
from toys import tiny

import cpo
from cpo.core.errors import InputError
from cpo.models.specs import KCoverage, MaxCoverage, SetCover
from cpo.solvers.options import ExactOptions
from cpo.solvers.plan import context, deadline_of, execute, plan


def test_what_needs_no_instance_is_refused_at_once():
    with pytest.raises(InputError, match="relative gap must be in"):
        plan(gap=1.0)
    with pytest.raises(InputError, match="either as n= or in the model"):
        plan(MaxCoverage(n=3), n=4)
    with pytest.raises(InputError, match="Pareto front needs an exact method"):
        plan(method="greedy", pareto=4)
    with pytest.raises(InputError, match="n_max must be an integer >= 1"):
        plan(pareto=0)
    with pytest.raises(InputError):  # an option the method does not have
        plan(method="highs", no_such_option=1)
    with pytest.raises(InputError):  # a model the method does not solve
        plan(SetCover(), "fst-pso")


def test_the_plan_holds_validated_options_and_the_call_s_numbers():
    p = plan(MaxCoverage(n=3), "highs@warm_restarts=7", seed=4, threads=1, gap=0.01)
    assert isinstance(p.options, ExactOptions) and p.options.warm_restarts == 7
    ctx = context(deadline_of(30.0), p)
    assert (ctx.seed, ctx.threads, ctx.gap, ctx.deadline.limit) == (4, 1, 0.01, 30.0)
    assert plan().model == MaxCoverage(n=5) and plan(n=2).model == MaxCoverage(n=2)


def test_deadline_of_checks_the_limit_and_keeps_the_stop_event():
    stop = threading.Event()
    d = deadline_of(600.0, stop=stop)
    assert d.limit == 600.0 and not d.expired()
    stop.set()
    assert d.expired()
    assert deadline_of(None).limit is None
    for bad in (0.0, -1.0, float("inf"), float("nan"), True, "5"):
        with pytest.raises(InputError, match="positive number of seconds"):
            deadline_of(bad)


BASE = [[0, 1], [1, 2], [2, 3], [3, 4], [4, 5]]  # five poses at five mounts, six points


def test_binding_decides_the_model_and_checks_the_instance():
    inst = tiny(BASE, 6)
    with pytest.raises(InputError, match="cameras"):  # more cameras than the instance has mounts
        plan(n=inst.n_poses + 1).on(inst)
    bound = plan(n=2).on(inst)
    assert bound.model == MaxCoverage(n=2) and bound.scene_default is None
    r = execute(bound, inst, deadline_of(60.0))
    assert r.verified and len(r.cameras) == 2


def test_an_unnamed_model_on_a_scene_is_the_scene_s_own():
    inst = tiny(BASE, 6).with_meta(profile="scene", scene={"n_cameras": 3, "quality": "at-least:2"})
    p = plan(scene_default={"n": "2"}, scene_quality="at-least:2")
    m = p.model_on(inst)
    assert isinstance(m, KCoverage) and m.n == 2 and m.view_values == (0.0, 1.0)
    assert plan().model_on(inst).n == 3  # the scene's own number of cameras
    assert plan(MaxCoverage(n=2)).model_on(inst) == MaxCoverage(n=2)  # a named model stays
    assert plan().model_on(tiny(BASE, 6)) == MaxCoverage(n=5)  # not a scene: the plan's model


def test_the_api_takes_a_time_limit_and_a_stop_not_a_deadline():
    for f in (cpo.solve, cpo.pareto):
        params = inspect.signature(f).parameters
        assert "time_limit" in params and "stop" in params and "deadline" not in params
    params = inspect.signature(cpo.Design.optimize).parameters
    assert "deadline" not in params and "stop" in params
