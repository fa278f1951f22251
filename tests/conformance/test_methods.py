"""The conformance suite: every registered method (from ``registry.methods()``, so a new
method is checked without editing this file), on every model kind it solves, keeps the
rules every Result must keep: re-verified from its cameras' geometry, a valid bound, a
status its bound supports, and a time limit honoured with the best solution found."""

from __future__ import annotations

import pytest
from method_cases import EXAMPLE_BACKEND, EXAMPLE_METHOD, build_instances, cases, instance_for, model_of, solve
from toys import ChecksDeadline

from cpo.solvers import registry
from cpo.solvers.options import Context, ExactOptions
from cpo.solvers.plan import execute, plan
from cpo.solvers.result import Status, Termination

EPS = 1e-6


@pytest.fixture(scope="module")
def instances(car_s):
    return build_instances(car_s)


def _rules(r, gap: float = 1e-4) -> None:
    assert r.status != Status.ERROR, r.extra.get("solver_message")
    if not r.has_solution:  # only a spent time limit (or a proof of infeasibility) excuses none
        assert r.status in (Status.TIME_LIMIT, Status.INFEASIBLE) and r.objective is None, r.status
        return
    assert r.verified, r.verification
    maximize = r.model != "set-cover"
    if r.bound is not None and r.objective is not None:
        assert (r.bound >= r.objective - EPS) if maximize else (r.bound <= r.objective + EPS), (r.bound, r.objective)
    if r.status == Status.OPTIMAL:
        assert r.bound is not None and r.gap is not None and r.gap <= gap + EPS, (r.bound, r.gap)
    if r.extra.get("time_limit_cut"):
        assert r.status in (Status.TIME_LIMIT, Status.OPTIMAL)


def _declared(method: str) -> set[str]:
    """The keys a method's details type (cpo.solvers.details) declares, its bases' too."""
    t = registry.get(method).details
    return set(t.__optional_keys__) | set(t.__required_keys__)


@pytest.mark.parametrize("method, kind", cases())
def test_a_result_keeps_the_rules(method, kind, instances):
    r = solve(instance_for(method, kind, instances), method, kind)
    _rules(r)
    if registry.builtin(registry.get(method)):  # what it writes in extra is declared in its details type
        assert set(r.extra) <= _declared(method), sorted(set(r.extra) - _declared(method))
    assert r.has_solution and r.method.split(":")[0] == method
    assert r.seed == 3 and r.params is not None and r.provenance.get("instance") == r.instance


@pytest.mark.parametrize("method, kind", cases())
def test_a_spent_time_limit_still_returns_a_verified_result(method, kind, instances):
    inst = instance_for(method, kind, instances)
    # runs out at the method's first look (the plan's look before it starts is the one allowed)
    r = solve(inst, method, kind, time_limit=None, deadline=ChecksDeadline(1))
    _rules(r)
    # a phase the limit cut is never reported as a finished search: with a cut the Result is
    # time-limit unless its bound proves it (optimal, or infeasible); time-limit names the cut
    cut = r.extra.get("time_limit_cut") or []
    if cut:
        assert r.status in (Status.TIME_LIMIT, Status.OPTIMAL, Status.INFEASIBLE), (r.status, cut)
    if r.status == Status.TIME_LIMIT:
        assert cut or not r.has_solution or r.termination == Termination.TIME_LIMIT, (r.termination, r.extra)


def test_every_registered_method_is_covered():
    assert {c.values[0] for c in cases()} == {m.name for m in registry.methods()}


def test_the_readme_example_backend_is_picked_up():
    """The README's backend example: one file, and the registry, the conformance cases, the
    backends' own checks and cpo.solve know its method; it is not one of cpo's own."""
    from cpo.solvers import backend as backends

    m = registry.get(EXAMPLE_BACKEND)
    assert m.family == "exact" and not registry.builtin(m) and m.summary.endswith("(an example backend)")
    assert {c.values[0] for c in cases() if c.values[0] == EXAMPLE_BACKEND} == {EXAMPLE_BACKEND}
    assert backends.paths(EXAMPLE_BACKEND) == ("matrix",)
    assert EXAMPLE_BACKEND not in registry.markdown_table()
    b = backends.first_backend(EXAMPLE_BACKEND)
    assert b.native_options(b.limits(Context()), ExactOptions())["mip_heuristic_effort"] == 0.3


def test_the_readme_example_method_is_picked_up():
    m = registry.get(EXAMPLE_METHOD)
    assert not registry.builtin(m) and m.family == "heuristic"
    assert EXAMPLE_METHOD in {c.values[0] for c in cases()}
    assert EXAMPLE_METHOD not in registry.markdown_table()  # the README's table lists cpo's own


# work budgets far beyond what any test can wait for: only the time limit can stop these
HUGE = {
    "highs": {"warm_restarts": 10**6, "lp_search_restarts": 10**6, "fixing": "off"},
    "ils": {"restarts": 10**6, "patience": 10**6},
    "annealing": {"iterations": 10**9},
    "lh-rpso": {"particles": 50, "iterations": 10**7},
    "rwls": {"iterations": 10**8},
    "fst-pso": {"swarm": 30, "iterations": 10**5, "runs": 10**3, "validity": "repair"},
    "bo": {"init_points": 8, "n_iter": 10**5, "validity": "repair"},
    "cma": {"restarts": 10**3, "validity": "repair"},
}


@pytest.mark.parametrize("method", sorted(HUGE))
def test_a_loop_looks_at_the_deadline_on_its_work_counter(method, instances):
    """With budgets no run could finish, a deadline on an injected clock (it runs out after
    a few looks, whatever the machine's speed) ends the run: the Result says the limit cut
    it. A loop that never looks would run its budget out (and this test would not end)."""
    kind = "max-coverage-continuous" if method in ("fst-pso", "bo", "cma") else "max-coverage"
    inst = instances["pub4"] if kind == "max-coverage-continuous" else instances["thesis"]
    m = registry.get(method)
    opts = m.make_options(HUGE[method], None)
    r = execute(plan(model_of(kind), method, seed=1, options=opts), inst, ChecksDeadline(5))
    _rules(r)
    # the cut is recorded; the status is time-limit unless a bound proves the design optimal anyway
    assert r.extra.get("time_limit_cut") and r.status in (Status.TIME_LIMIT, Status.OPTIMAL), r.status


def test_a_limit_spent_before_the_method_starts_returns_at_once(instances):
    """The start-up and loading took the whole limit: no method runs, the Result says so."""
    r = solve(instances["thesis"], "ils", "max-coverage", time_limit=None, deadline=ChecksDeadline(0))
    assert r.status == Status.TIME_LIMIT and not r.has_solution and r.cameras == ()
    assert "before the first step" in r.extra["status_note"] and r.extra["time_limit_cut"] == ["start"]
