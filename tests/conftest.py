"""Shared fixtures: the thesis data and benchmarks (../shared beside the checkout, else
downloaded by cpo's own data store), small instances, and temporary instance and result
folders so that tests never write into the checkout or the user's cache.

Tests that read the thesis data or the shared benchmarks are marked ``thesis_data``
(automatically when they use a fixture below that needs them): ``pytest -m "not
thesis_data"`` runs everywhere.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sp

os.environ.setdefault("CPO_PROGRESS", "0")

SHARED = Path(__file__).resolve().parent.parent.parent / "shared"
ORLIB = SHARED / "benchmarks" / "orlib-scp"
DATA_FIXTURES = {"data_file", "thesis_grid", "orlib", "bulldozer_32"}


def pytest_collection_modifyitems(config, items):
    mark = pytest.mark.thesis_data
    for item in items:
        if DATA_FIXTURES & set(getattr(item, "fixturenames", ())):
            item.add_marker(mark)


@pytest.fixture(autouse=True, scope="session")
def _isolated_dirs(tmp_path_factory):
    root = tmp_path_factory.mktemp("cpo")
    keys = ("CPO_INSTANCE_DIR", "CPO_RESULTS_DIR", "CPO_CACHE_DIR")
    old = {k: os.environ.get(k) for k in keys}
    os.environ["CPO_INSTANCE_DIR"] = str(root / "instances")
    os.environ["CPO_RESULTS_DIR"] = str(root / "results")
    if old["CPO_CACHE_DIR"] is None:
        os.environ["CPO_CACHE_DIR"] = str(root / "cache")
    yield
    for k, v in old.items():
        if v is None:
            os.environ.pop(k, None)
        else:
            os.environ[k] = v


@pytest.fixture(scope="session")
def data_file():
    """Path of a thesis data file, e.g. data_file('voxels/JCP_32.vtk')."""
    from cpo.instances.data import DataStore

    store = DataStore()
    return store.path


@pytest.fixture(scope="session")
def thesis_grid(data_file):
    """Occupancy grid of a thesis VTK file by stem, e.g. thesis_grid('bulldoser_32')."""
    from cpo.generators.voxel_io import read_voxels

    cache = {}

    def get(stem: str) -> np.ndarray:
        if stem not in cache:
            cache[stem] = read_voxels(data_file(f"voxels/{stem}.vtk")).occupancy
        return cache[stem]

    return get


@pytest.fixture(scope="session")
def orlib():
    """The folder of the OR-Library set-cover files."""
    assert (ORLIB / "scp41.txt").is_file(), f"the shared OR-Library files are missing: {ORLIB}"
    return ORLIB


@pytest.fixture(scope="session")
def bulldozer_32(data_file):
    """The thesis's 32^3 bulldozer (thesis profile)."""
    import cpo

    data_file("voxels/bulldoser_32.vtk")
    return cpo.instance("bulldozer-32")


@pytest.fixture(scope="session")
def car_s():
    """The thesis's simulated car, size S (thesis profile; no data needed)."""
    import cpo

    return cpo.instance("car-S", profile="thesis")


@pytest.fixture(scope="session")
def car_m():
    """The thesis's simulated car, size M (thesis profile)."""
    import cpo

    return cpo.instance("car-M", profile="thesis")


@pytest.fixture(scope="session")
def dozer():
    """cpo's embedded dozer (physical profile)."""
    import cpo

    return cpo.instance("dozer")


def tiny(cols, n_points, positions=None, weights=None, costs=None):
    """An instance without geometry from a list of point sets, one per pose."""
    from cpo.instances.instance import Instance

    r = [j for c in cols for j in c]
    c = [p for p, cs in enumerate(cols) for _ in cs]
    A = sp.csc_matrix((np.ones(len(r), bool), (r, c)), shape=(n_points, len(cols)))
    return Instance.from_matrix(A, positions, weights, costs, name="tiny")


@pytest.fixture
def make_tiny():
    """The :func:`tiny` builder as a fixture."""
    return tiny
