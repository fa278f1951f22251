"""cpo.models: what is optimized (the models of specs.py: MaxCoverage, SetCover, KCoverage,
Biobjective), exact reductions, and the formulations - Pyomo (the modelling layer of
record: max_coverage, linearized, set_cover, k_coverage) and the direct sparse-matrix path
(matrix)."""

from cpo.core.errors import InputError

from . import k_coverage, linearized, max_coverage, set_cover
from .problem import KINDS, Model, ModelKind

# the Pyomo formulation of each model (a model names its own: Model.formulation)
FORMULATIONS = {m.__name__.rsplit(".", 1)[1]: m for m in (max_coverage, linearized, set_cover, k_coverage)}


def pyomo_model(red, spec: Model):
    """The Pyomo model of ``spec`` on a reduced problem."""
    builder = FORMULATIONS.get(spec.formulation)
    if builder is None:
        raise InputError(f"the {spec.kind} model has no Pyomo formulation")
    return builder.build(red, spec)


__all__ = ["KINDS", "Model", "ModelKind", "pyomo_model"]
