"""cpo: camera placement optimization for vehicle surround view.

    import cpo
    inst = cpo.instance("dozer")
    res = cpo.solve(inst, n=5, method="highs", time_limit=60)
    print(res.status, res.coverage_pct, [c.position for c in res.cameras])

The public names: :func:`instance`, :func:`solve`, :func:`pareto`, :func:`export`,
:func:`bench`, :func:`methods`, :func:`catalog`, :func:`presets`, :func:`load_result`,
:func:`supervoxels` (Pub3's supervoxels of any point cloud); the models
:class:`MaxCoverage`, :class:`SetCover`, :class:`KCoverage`, :class:`Biobjective`; the types
:class:`Instance`, :class:`Result`, :class:`Camera`, :class:`Status`; :class:`Design` (an
editable design, the model behind ``cpo design``); the errors
:class:`Error` (base), :class:`InputError`, :class:`ResourceError`, :class:`SolverError`,
:class:`DataUnavailableError`. They load lazily, so ``import cpo`` stays light.
"""

import os as _os

# numba: OpenMP threads first (an old TBB on the machine otherwise triggers a warning)
_os.environ.setdefault("NUMBA_THREADING_LAYER_PRIORITY", "omp workqueue tbb")

_LAZY = {
    "RELEASE": "cpo.core.provenance",
    "instance": "cpo.api",
    "parts": "cpo.api",
    "solve": "cpo.api",
    "pareto": "cpo.api",
    "export": "cpo.api",
    "bench": "cpo.api",
    "methods": "cpo.api",
    "catalog": "cpo.api",
    "presets": "cpo.api",
    "load_result": "cpo.api",
    "supervoxels": "cpo.api",
    "MaxCoverage": "cpo.models.specs",
    "SetCover": "cpo.models.specs",
    "KCoverage": "cpo.models.specs",
    "Biobjective": "cpo.models.specs",
    "Instance": "cpo.core.instance",
    "Camera": "cpo.core.camera",
    "Result": "cpo.solvers.result",
    "Status": "cpo.solvers.result",
    "Design": "cpo.designer",
    "Error": "cpo.core.errors",
    "InputError": "cpo.core.errors",
    "ResourceError": "cpo.core.errors",
    "SolverError": "cpo.core.errors",
    "DataUnavailableError": "cpo.core.errors",
}
__all__ = sorted(_LAZY)


def __getattr__(name):
    import importlib

    if name == "__version__":  # "0.3.0", or "0.3.0+g1a2b3c4" ("+g1a2b3c4.dirty") run from a checkout
        globals()["__version__"] = value = importlib.import_module("cpo.core.provenance").version()
        return value
    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'cpo' has no attribute {name!r}")


def __dir__():
    return sorted(list(globals()) + list(_LAZY))
