"""Shared strategies of the property tests: JSON-like values and mutations of a document."""

import json

from hypothesis import HealthCheck, settings
from hypothesis import strategies as st

# derandomized: the same examples on every run and machine
SETTINGS = settings(
    max_examples=220, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
PATHS = st.lists(st.integers(0, 30), min_size=1, max_size=4)


def values(max_leaves: int = 10):
    """Any JSON-like value: None, booleans, huge integers, any float (NaN, infinities), short
    text, and lists and tables of them."""
    leaf = st.one_of(
        st.none(),
        st.booleans(),
        st.integers(-(2**70), 2**70),
        st.floats(allow_nan=True, allow_infinity=True),
        st.text(max_size=8),
    )
    return st.recursive(
        leaf,
        lambda kids: st.lists(kids, max_size=4) | st.dictionaries(st.text(max_size=6), kids, max_size=4),
        max_leaves=max_leaves,
    )


def mutate(doc, path, value):
    """A copy of the JSON-like ``doc`` with the node reached along ``path`` (indices taken
    modulo each level's size) replaced by ``value``."""
    d = json.loads(json.dumps(doc))
    node = d
    for k in path[:-1]:
        keys = list(node) if isinstance(node, dict) else list(range(len(node))) if isinstance(node, list) else []
        if not keys:
            break
        nxt = node[keys[k % len(keys)]]
        if not isinstance(nxt, dict | list) or not nxt:
            break
        node = nxt
    keys = list(node) if isinstance(node, dict) else list(range(len(node)))
    if keys:
        node[keys[path[-1] % len(keys)]] = value
    return d
