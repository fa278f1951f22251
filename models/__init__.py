"""cpo.models: what is optimized (ModelSpec), exact reductions, and the formulations -
Pyomo (the modelling layer of record: max_coverage, linearized, set_cover, k_coverage) and
the direct sparse-matrix path (matrix)."""

from . import k_coverage, linearized, max_coverage, set_cover
from .problem import KINDS, ModelSpec


def pyomo_model(red, spec: ModelSpec):
    """The Pyomo model of ``spec`` on a reduced problem."""

    builder = {
        "max-coverage": max_coverage,
        "max-coverage-linearized": linearized,
        "set-cover": set_cover,
        "k-coverage": k_coverage,
    }[spec.kind]
    return builder.build(red, spec)


__all__ = ["KINDS", "ModelSpec", "pyomo_model"]
