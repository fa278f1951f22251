"""cpo.models: what is optimized (the models of specs.py: MaxCoverage, SetCover, KCoverage,
Biobjective), exact reductions, and the formulations - Pyomo (the modelling layer of
record: max_coverage, linearized, set_cover, k_coverage) and the direct sparse-matrix path
(matrix)."""

from . import k_coverage, linearized, max_coverage, set_cover
from .problem import KINDS, Model, ModelKind


def pyomo_model(red, spec: Model):
    """The Pyomo model of ``spec`` on a reduced problem."""

    builder = {
        ModelKind.MAX_COVERAGE: max_coverage,
        ModelKind.MAX_COVERAGE_LINEARIZED: linearized,
        ModelKind.SET_COVER: set_cover,
        ModelKind.K_COVERAGE: k_coverage,
    }[spec.kind]
    return builder.build(red, spec)


__all__ = ["KINDS", "Model", "ModelKind", "pyomo_model"]
