"""solvers/registry.py: method specs parsed into a method and its option values, refused
clearly when the method, its inner method or a model is not one it has."""

import pytest

from cpo.core.errors import InputError
from cpo.solvers import registry


def test_a_spec_is_a_method_its_inner_method_and_its_options():
    m, values = registry.parse("multires:greedy@rules=thesis,k=30")
    assert m.name == "multires" and values == {"inner": "greedy", "rules": "thesis", "k": "30"}
    opts = m.make_options(values)
    assert opts.k == (30,) and opts.rules == "thesis"
    with pytest.raises(InputError, match="unknown method"):
        registry.parse("gurobi")
    with pytest.raises(InputError, match="takes no inner method"):
        registry.parse("highs:greedy")


def test_a_method_is_refused_on_a_model_it_does_not_solve():
    with pytest.raises(InputError, match="not k-coverage"):
        registry.for_model("rwls", "k-coverage")
    m, _ = registry.for_model("highs", "k-coverage")
    assert m.name == "highs" and "k-coverage" in m.models
