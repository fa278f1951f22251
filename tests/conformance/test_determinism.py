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

import pytest
from method_cases import build_instances, cases, instance_for, solve

import cpo
from cpo.solvers import registry
from cpo.solvers.result import differences

SLOWDOWN = 50.0  # the slow run's clock runs this many times faster than the real one
LIMIT = 1e5  # the same generous outer limit on both runs (so that deadline shares are exercised)


@pytest.fixture(scope="module")
def instances(car_s):
    return build_instances(car_s)


class SlowClock:
    """time.perf_counter / time.monotonic / time.time running ``factor`` times faster from
    now on: to the process every step takes ``factor`` times longer, as on a slower machine."""

    def __init__(self, monkeypatch, factor: float):
        for name in ("perf_counter", "monotonic", "time"):
            real = getattr(time, name)
            t0 = real()
            monkeypatch.setattr(time, name, lambda real=real, t0=t0: t0 + factor * (real() - t0))


def _solve(inst, method, kind, seed=3):
    return solve(inst, method, kind, seed, time_limit=LIMIT)


def test_the_slow_clock_slows_the_process(monkeypatch):
    from cpo.core.timing import Deadline

    SlowClock(monkeypatch, SLOWDOWN)
    d = Deadline(1.0)
    time.sleep(0.05)  # 2.5 s on the hooked clock
    assert d.expired() and d.elapsed() > 2.0


@pytest.mark.parametrize("method, kind", cases())
def test_same_result_on_a_fast_and_a_slow_machine(method, kind, instances, monkeypatch):
    inst = instance_for(method, kind, instances)
    quiet = _solve(inst, method, kind)
    with monkeypatch.context() as mp:
        SlowClock(mp, SLOWDOWN)
        slow = _solve(inst, method, kind)
    assert quiet.verified and slow.verified, (quiet.verification, slow.verification)
    assert "time_limit_cut" not in quiet.extra and "time_limit_cut" not in slow.extra
    assert differences(quiet.untimed(), slow.untimed()) == []


def test_every_registered_method_is_checked():
    checked = {c.values[0] for c in cases()}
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
