"""Reproducible by construction: every registered method, solved twice with the same seed,
once as on a quiet machine and once as on a machine 50 times slower (a clock hook makes
every clock reading in the process run 50 times faster), gives the same Result apart from
its timings. A method whose phase stops on a number of seconds instead of a work budget
fails here: its slow run does less work.

The methods come from the registry (not a hand list), each on every model kind it solves,
so a newly registered method is checked without editing this file.
"""

from __future__ import annotations

import time

import numpy as np
import pytest

import cpo
from cpo.solvers import registry
from cpo.solvers.result import differences

SLOWDOWN = 50.0  # the slow run's clock runs this many times faster than the real one
LIMIT = 1e5  # the same generous outer limit on both runs (so that deadline shares are exercised)

# smaller work budgets for the methods whose defaults (the papers' settings) take minutes
SMALL = {
    "fst-pso": {"runs": 2, "iterations": 15, "swarm": 10, "validity": "repair"},
    "bo": {"init_points": 8, "n_iter": 6, "validity": "repair"},
    "cma": {"restarts": 0, "max_evals": 200, "validity": "repair"},
    "rwls": {"steps": 50_000},
    "multires": {"k": (40, 60)},
    "annealing": {"iterations": 20_000},
    "lh-rpso": {"particles": 10, "iterations": 60},
}


def _models(kind: str):
    return {
        "max-coverage": cpo.MaxCoverage(n=3),
        "max-coverage-linearized": cpo.MaxCoverage(n=2, form="linearized", products="seen"),
        "set-cover": cpo.SetCover(),
        "k-coverage": cpo.KCoverage(n=3, view_values=(1.0, 1.5)),
        "max-coverage-continuous": cpo.MaxCoverage(n=2, continuous=True),
    }[kind]


def _cases():
    out = []
    for m in registry.methods():
        for kind in m.models:
            if m.family == "continuous" and kind != "max-coverage-continuous":
                continue  # a continuous method on a grid model is the same run
            out.append(pytest.param(m.name, kind, id=f"{m.name}-{kind}"))
    return out


@pytest.fixture(scope="module")
def instances(car_s):
    """The instances a method may need: the thesis car-S, a toy cut from the physical car-S
    (continuous orientation), the embedded dozer in the Pub4 profile (its black boxes)."""
    phys = cpo.instance("car-S", profile="physical")
    rng = np.random.default_rng(0)
    toy = phys.cut(rng.choice(phys.positions.num_rows, 6, replace=False), rng.choice(phys.n_points, 40, replace=False))
    small = car_s.cut(rng.choice(car_s.positions.num_rows, 30, replace=False), rng.choice(car_s.n_points, 120, False))
    return {"thesis": car_s, "small": small, "toy": toy, "pub4": cpo.instance("dozer", profile="pub4")}


class SlowClock:
    """time.perf_counter / time.monotonic / time.time running ``factor`` times faster from
    now on: to the process every step takes ``factor`` times longer, as on a slower machine."""

    def __init__(self, monkeypatch, factor: float):
        for name in ("perf_counter", "monotonic", "time"):
            real = getattr(time, name)
            t0 = real()
            monkeypatch.setattr(time, name, lambda real=real, t0=t0: t0 + factor * (real() - t0))


def _solve(inst, method, kind, seed=3):
    return cpo.solve(inst, _models(kind), method, time_limit=LIMIT, seed=seed, **SMALL.get(method, {}))


def _instance_for(method, kind, instances):
    if kind == "max-coverage-linearized":
        return instances["small"]  # the product variables make a large MIP of the whole car
    if kind != "max-coverage-continuous":
        return instances["thesis"]
    for key in ("toy", "pub4"):
        try:
            _solve(instances[key], method, kind)
        except cpo.InputError:
            continue
        return instances[key]
    pytest.fail(f"{method} solves {kind} on none of the test instances")


def test_the_slow_clock_slows_the_process(monkeypatch):
    from cpo.timing import Deadline

    SlowClock(monkeypatch, SLOWDOWN)
    d = Deadline(1.0)
    time.sleep(0.05)  # 2.5 s on the hooked clock
    assert d.expired() and d.elapsed() > 2.0


@pytest.mark.parametrize("method, kind", _cases())
def test_same_result_on_a_fast_and_a_slow_machine(method, kind, instances, monkeypatch):
    inst = _instance_for(method, kind, instances)
    quiet = _solve(inst, method, kind)
    with monkeypatch.context() as mp:
        SlowClock(mp, SLOWDOWN)
        slow = _solve(inst, method, kind)
    assert quiet.verified and slow.verified, (quiet.verification, slow.verification)
    assert "time_limit_cut" not in quiet.extra and "time_limit_cut" not in slow.extra
    assert differences(quiet.untimed(), slow.untimed()) == []


def test_every_registered_method_is_checked():
    checked = {c.values[0] for c in _cases()}
    assert checked == {m.name for m in registry.methods()}


def test_pareto_and_biobjective_on_a_slow_machine(car_s, monkeypatch):
    quiet = cpo.pareto(car_s, n_max=3, time_limit=LIMIT)
    bi = cpo.solve(car_s, cpo.Biobjective(p=0.9), time_limit=LIMIT)
    with monkeypatch.context() as mp:
        SlowClock(mp, SLOWDOWN)
        slow = cpo.pareto(car_s, n_max=3, time_limit=LIMIT)
        bi_slow = cpo.solve(car_s, cpo.Biobjective(p=0.9), time_limit=LIMIT)
    assert [r.untimed() for r in quiet.results] == [r.untimed() for r in slow.results]
    assert differences(bi.untimed(), bi_slow.untimed()) == []
