"""Every registered MIP backend: it can run here, its native options come from the call's
context (gap, seed, threads, the time left) with the user's raw params winning, and its
status table maps to known statuses and terminations."""

from __future__ import annotations

import pytest

from cpo.core.timing import Deadline
from cpo.solvers import backend as backends
from cpo.solvers import exact, registry  # noqa: F401 (exact registers every backend)
from cpo.solvers.backend import Limits
from cpo.solvers.options import Context, ExactOptions
from cpo.solvers.result import Status, Termination

KEYS = sorted(backends._BACKENDS)


def _flat(v) -> list:
    if isinstance(v, dict):
        return [x for k, y in v.items() for x in [k, *_flat(y)]]
    if isinstance(v, list | tuple):
        return [x for y in v for x in _flat(y)]
    return [v]


def test_every_backend_makes_one_exact_method_and_every_exact_method_has_a_backend():
    assert {m.name for m in registry.methods("exact")} == set(backends.solvers())
    for m in registry.methods("exact"):
        assert (m.name, "matrix") in backends._BACKENDS
    for name in ("highs", "scip", "cbc"):  # cpo's own solvers have a Pyomo path too
        assert set(backends.paths(name)) == {"matrix", "pyomo"}
    assert backends.paths("cvxpy-highs") == ("matrix",)


@pytest.mark.parametrize("key", KEYS, ids=[f"{s}-{p}" for s, p in KEYS])
def test_every_backend_keeps_the_same_reserve_back(key):
    """The limits of a run are computed once, by one rule: every backend gives its solver the
    time left less the reserve (5 % of it), so that verification fits the whole call."""
    b = backends._BACKENDS[key]
    ctx = Context(deadline=Deadline.of(100.0), seed=1, threads=None, gap=0.01)
    before = ctx.deadline.remaining()
    lim = b.limits(ctx)
    after = ctx.deadline.remaining()
    assert 0.05 * after <= lim.reserve_s <= 0.05 * before  # 5 % of what was left when it was computed
    assert after - 0.05 * before <= lim.time_s <= before - 0.05 * after
    assert Limits.of(Context(), b.time_floor).time_s is None  # no limit: none given
    nearly_out = b.limits(Context(deadline=Deadline.of(0.001)))
    assert nearly_out.time_s == b.time_floor  # never a zero or negative limit
    long = b.limits(Context(deadline=Deadline.of(6000.0)))
    assert long.reserve_s == 30.0  # at most 30 s kept back


@pytest.mark.parametrize("key", KEYS, ids=[f"{s}-{p}" for s, p in KEYS])
def test_a_backend_builds_its_options_from_the_context(key):
    b = backends._BACKENDS[key]
    assert b.unavailable() is None
    ctx = Context(deadline=Deadline.of(123.0), seed=4321, threads=2, gap=0.0375)
    raw = {"cpo_test_param": 7}
    native = b.options(ctx, ExactOptions(params=raw))
    text = " ".join(str(x) for x in _flat(native))
    assert "0.0375" in text and "4321" in text, native  # the gap and the seed
    assert any(isinstance(x, float) and 100 < x <= 123.0 for x in _flat(native)), native  # the time left
    assert "cpo_test_param" in text, native  # the user's raw params reach the solver


@pytest.mark.parametrize("module", ["highs_backend", "scip_backend"])
def test_status_tables_map_to_known_statuses(module):
    table = __import__(f"cpo.solvers.{module}", fromlist=["STATUS"]).STATUS
    for status, term in table.values():
        assert Status(status) and (term is None or Termination(term))
    assert table.get("kIterationLimit", table.get("nodelimit"))[1] in ("work-limit", "node-limit")
