"""Shared fixtures: the public data (the thesis's grids and meshes, the OR-Library files:
../shared beside the checkout, a CPO_DATA_DIR folder or cpo's cache, else downloaded by
cpo's own data store), small instances, and temporary instance and result folders so that
tests never write into the checkout or the user's cache.

Tests that read the public data are marked ``thesis_data`` (automatically when they use a
fixture below that needs them): ``pytest -m "not thesis_data"`` runs everywhere. Offline
and without a local copy such a test is skipped with a one-line reason naming the file and
``cpo data fetch``; with CPO_REQUIRE_DATA=1 (CI sets it) that skip is a failure instead.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import numpy as np
import pytest
from toys import tiny

os.environ.setdefault("CPO_PROGRESS", "0")

SHARED = Path(__file__).resolve().parent.parent.parent / "shared"
DATA_FIXTURES = {"data_file", "thesis_grid", "orlib", "bulldozer_32", "shared_file"}


def require_data() -> bool:
    """CPO_REQUIRE_DATA=1: a test that cannot get its data fails instead of skipping."""
    return os.environ.get("CPO_REQUIRE_DATA", "") not in ("", "0")


def missing_data(what: str, how: str) -> None:
    """Skip (or, under CPO_REQUIRE_DATA=1, fail) a test whose data is not to be had."""
    msg = f"needs {what}, which is not here and could not be downloaded; {how}"
    if require_data():
        pytest.fail(msg + " (CPO_REQUIRE_DATA=1 turns this skip into a failure)")
    pytest.skip(msg)


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    """A test that reaches for public data cpo cannot find or download (DataUnavailableError
    from inside cpo) is skipped with a one-line reason naming the file, as the data fixtures
    do; under CPO_REQUIRE_DATA=1 it fails as raised."""
    outcome = yield
    rep = outcome.get_result()
    if call.excinfo is None or require_data() or rep.outcome != "failed":
        return
    from cpo.core.errors import DataUnavailableError

    if call.excinfo.errisinstance(DataUnavailableError):
        import re

        first = str(call.excinfo.value).splitlines()[0].rstrip(".")
        m = re.search(r"data file (\S+) is not available", first)
        how = f"`cpo data fetch {m.group(1)}` downloads it" if m else "see `cpo data where`"
        rep.outcome = "skipped"
        rep.longrepr = (str(item.path), item.location[1] or 0, f"Skipped: {first}; {how}")


KINDS = ("unit", "conformance", "integration", "e2e")


def kind_of(path: Path) -> str | None:
    """A test file's kind: the folder under tests/ that holds it (tests/unit/solvers/... is unit)."""
    try:
        first = path.resolve().relative_to(Path(__file__).resolve().parent).parts[0]
    except ValueError:
        return None
    return first if first in KINDS else None


def pytest_collection_modifyitems(config, items):
    mark = pytest.mark.thesis_data
    for item in items:
        if DATA_FIXTURES & set(getattr(item, "fixturenames", ())):
            item.add_marker(mark)
        kind = kind_of(Path(item.path))
        if kind is not None:
            item.add_marker(getattr(pytest.mark, kind))


@pytest.fixture(scope="session")
def worker_id(request):
    """The pytest-xdist worker ("gw0", ...), or "master" without xdist."""
    return getattr(request.config, "workerinput", {}).get("workerid", "master")


@pytest.fixture(autouse=True, scope="session")
def _isolated_dirs(tmp_path_factory, worker_id):
    """Results and caches in a temporary folder of this run; the built instances in one
    folder shared by every pytest-xdist worker of the run (each instance is built once per
    run: builders of the same folder take turns under its lock, and the cache key holds the
    generator version), never in the user's cache."""
    base = tmp_path_factory.getbasetemp()
    shared = base.parent if worker_id != "master" else base  # the run's folder above the workers'
    root = tmp_path_factory.mktemp("cpo")
    keys = ("CPO_INSTANCE_DIR", "CPO_RESULTS_DIR", "CPO_CACHE_DIR")
    old = {k: os.environ.get(k) for k in keys}
    os.environ["CPO_INSTANCE_DIR"] = str(shared / "shared-instances")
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
    """Path of a public data file, e.g. data_file('voxels/JCP_32.vtk') or
    data_file('orlib-scp/scp41.txt'): found locally or downloaded and verified, else the
    test is skipped naming the file (see :func:`missing_data`)."""
    from cpo.core.errors import DataUnavailableError
    from cpo.instances.data import DataStore

    store = DataStore(timeout_s=20.0)

    def get(name: str) -> Path:
        try:
            return store.path(name)
        except DataUnavailableError as e:
            first = str(e).splitlines()[0]
            missing_data(name, f"`cpo data fetch {name}` downloads it, or set CPO_DATA_DIR ({first})")

    return get


@pytest.fixture(scope="session")
def vccs_program():
    """The cpo-vccs program (VCCS from the Point Cloud Library, built by make setup when
    Debian's libpcl-dev is installed), else the test is skipped saying so (a failure under
    CPO_REQUIRE_DATA=1: CI installs it)."""
    from cpo.analysis.supervoxel_baselines import vccs_program as find

    prog = find()
    if prog is None:
        how = "install libpcl-dev (Debian) and run make setup (builds .venv/bin/cpo-vccs)"
        missing_data("the cpo-vccs program", how)
    return prog


@pytest.fixture(scope="session")
def shared_file():
    """A file that only ../shared has (no public origin cpo downloads from), e.g. the thesis
    data's MANIFEST.csv: its path, else the test is skipped naming it."""

    def get(rel: str) -> Path:
        p = SHARED / rel
        if not p.is_file():
            missing_data(str(p), "it exists only in the project's shared folder beside the checkout")
        return p

    return get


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
def orlib(data_file):
    """An OR-Library set-cover file by name: orlib('scp41.txt') (through cpo's data store)."""
    return lambda name: data_file(f"orlib-scp/{name}")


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


@pytest.fixture
def make_tiny():
    """The :func:`toys.tiny` builder as a fixture."""
    return tiny


@pytest.fixture
def hide_package(monkeypatch):
    """hide(name): make ``import name`` fail for this test. Pyomo's deferred imports of the
    solver packages are resolved first: one resolved while hidden stays failed for the whole
    process, and a later test of the same worker would then find SCIP missing."""
    from pyomo.contrib.solver.solvers.scip import base

    bool(base.scip_available)

    def hide(name: str) -> None:
        monkeypatch.setitem(sys.modules, name, None)

    return hide
