"""Which model and instance each registered method is checked on (shared by the
conformance tests)."""

from __future__ import annotations

import numpy as np
import pytest

import cpo
from cpo.solvers import registry
from cpo.solvers.plan import execute, plan

EXAMPLE_METHOD = "top-coverage"  # the README's "Adding a method" example (see conftest.py)
EXAMPLE_BACKEND = "highs-heuristic"  # the README's "Adding a backend" example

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


def model_of(kind: str):
    return {
        "max-coverage": cpo.MaxCoverage(n=3),
        "max-coverage-linearized": cpo.MaxCoverage(n=2, form="linearized", products="seen"),
        "set-cover": cpo.SetCover(),
        "k-coverage": cpo.KCoverage(n=3, view_values=(1.0, 1.5)),
        "max-coverage-continuous": cpo.MaxCoverage(n=2, continuous=True),
        "biobjective": cpo.Biobjective(p=0.9),
    }[kind]


def cases():
    """(method, model kind) for every registered method and every kind it solves (a
    continuous method on a grid model is the same run, so only its continuous model)."""
    out = []
    for m in registry.methods():
        for kind in m.models:
            if m.family == "continuous" and kind != "max-coverage-continuous":
                continue
            out.append(pytest.param(m.name, kind, id=f"{m.name}-{kind}"))
    return out


def build_instances(car_s) -> dict:
    """The instances a method may need: the thesis car-S, a toy cut from the physical car-S
    (continuous orientation), the embedded dozer in the Pub4 profile (its black boxes)."""
    phys = cpo.instance("car-S", profile="physical")
    rng = np.random.default_rng(0)
    toy = phys.cut(rng.choice(phys.positions.num_rows, 6, replace=False), rng.choice(phys.n_points, 40, replace=False))
    small = car_s.cut(rng.choice(car_s.positions.num_rows, 30, replace=False), rng.choice(car_s.n_points, 120, False))
    return {"thesis": car_s, "small": small, "toy": toy, "pub4": cpo.instance("dozer", profile="pub4")}


def solve(inst, method, kind, seed=3, deadline=None, **kw):
    """One run of ``method`` on ``kind``: through cpo.solve (time_limit), or with a
    ``deadline`` given (a test's own, e.g. one that runs out at its first look) through the
    plan below the API, where only the Deadline travels."""
    if deadline is None:
        kw.setdefault("time_limit", 1e5)
        return cpo.solve(inst, model_of(kind), method, seed=seed, **SMALL.get(method, {}), **kw)
    kw.pop("time_limit", None)
    return execute(plan(model_of(kind), method, seed=seed, **SMALL.get(method, {}), **kw), inst, deadline)


def instance_for(method, kind, instances):
    if kind == "max-coverage-linearized":
        return instances["small"]  # the product variables make a large MIP of the whole car
    if kind != "max-coverage-continuous":
        return instances["thesis"]
    for key in ("toy", "pub4"):
        try:
            solve(instances[key], method, kind)
        except cpo.InputError:
            continue
        return instances[key]
    pytest.fail(f"{method} solves {kind} on none of the test instances")
