"""The typed model specifications of the Python API. Each turns into the internal
:class:`cpo.models.problem.ModelSpec` that formulations, reductions and verification share.

    cpo.MaxCoverage(n=5)                       best coverage with n cameras (compact form)
    cpo.MaxCoverage(n=5, form="linearized")    the thesis's linearized-product form
    cpo.SetCover(p=0.95)                       fewest cameras covering a share p of the weight
    cpo.KCoverage(n=5, view_values=(1, 1.5))   reward second views (f of the number of views)
    cpo.Biobjective(p=0.95)                    Pub1's lexicographic method
"""

from __future__ import annotations

from dataclasses import dataclass

from cpo.errors import InputError

from .problem import ModelKind, ModelSpec
from .quality import Quality, parse

FORMS = ("compact", "linearized")


@dataclass(frozen=True)
class MaxCoverage:
    """n cameras maximizing the weight of the points they see. exact_n: exactly n (else at
    most n); one_per_position: at most one camera per mount; cost_column, budget: a poses
    column of camera costs and the largest total cost; form: "compact" (c_j <= sum x) or
    "linearized" (the thesis's product variables; products "all" as the thesis or "seen";
    refused above max_products); reduce: apply the exact reductions; continuous: each
    camera's yaw and pitch free in its mount's range (the continuous methods: refine, minlp,
    and on pub4 instances fst-pso, bo, cma)."""

    n: int = 5
    exact_n: bool = True
    one_per_position: bool = True
    cost_column: str | None = None
    budget: float | None = None
    form: str = "compact"
    products: str = "all"
    max_products: int = 2_000_000
    reduce: bool = True
    continuous: bool = False

    def spec(self) -> ModelSpec:
        if self.form not in FORMS:
            raise InputError(f"form must be one of {', '.join(FORMS)}, got {self.form!r}")
        kind = ModelKind.MAX_COVERAGE if self.form == "compact" else ModelKind.MAX_COVERAGE_LINEARIZED
        if self.continuous:
            kind = ModelKind.MAX_COVERAGE_CONTINUOUS
        return ModelSpec(
            kind=kind,
            n=self.n,
            exact_n=self.exact_n,
            one_per_position=self.one_per_position,
            cost_column=self.cost_column,
            budget=self.budget,
            products=self.products,
            max_products=self.max_products,
            reduce=self.reduce,
        )


@dataclass(frozen=True)
class SetCover:
    """The fewest (or cheapest, with cost_column) cameras seeing every coverable point
    (p = 1) or a share p of the point weight."""

    p: float = 1.0
    one_per_position: bool = True
    cost_column: str | None = None
    reduce: bool = True

    def spec(self) -> ModelSpec:
        return ModelSpec(
            kind=ModelKind.SET_COVER,
            cover_fraction=self.p,
            one_per_position=self.one_per_position,
            cost_column=self.cost_column,
            reduce=self.reduce,
        )


@dataclass(frozen=True)
class KCoverage:
    """n cameras maximizing sum_j w_j f(views_j) for f(1), f(2), ... = view_values
    (non-decreasing, constant after the last; concave for a submodular objective, e.g.
    :func:`cpo.models.quality.random_decreasing`; non-concave such as
    :func:`cpo.models.quality.at_least` (2) is solved exactly with binary views)."""

    n: int = 5
    view_values: tuple[float, ...] = (1.0, 1.5)
    exact_n: bool = True
    one_per_position: bool = True
    reduce: bool = True

    def spec(self) -> ModelSpec:
        return ModelSpec(
            kind=ModelKind.K_COVERAGE,
            n=self.n,
            view_values=tuple(self.view_values),
            exact_n=self.exact_n,
            one_per_position=self.one_per_position,
            reduce=self.reduce,
        )


@dataclass(frozen=True)
class Biobjective:
    """Pub1's lexicographic method: the fewest cameras reaching a share p of the weight,
    then the best coverage with that many."""

    p: float = 0.95
    one_per_position: bool = True

    def __post_init__(self):
        if not 0 < self.p <= 1:
            raise InputError(f"p must be in (0, 1], got {self.p}")

    def spec(self) -> ModelSpec:
        return ModelSpec(kind=ModelKind.BIOBJECTIVE, cover_fraction=self.p, one_per_position=self.one_per_position)


def as_spec(model) -> ModelSpec:
    """The ModelSpec of a typed model (or of a ModelSpec itself)."""
    if isinstance(model, ModelSpec):
        return model
    if hasattr(model, "spec"):
        return model.spec()
    raise InputError(f"expected a model (cpo.MaxCoverage, cpo.SetCover, cpo.KCoverage), got {model!r}")


def scene_model(inst, n: int | None = None, quality=None, view_values=None, **kw):
    """The k-coverage model of a scene instance: its number of cameras and quality
    function (see :mod:`cpo.models.quality`), unless ``n``, ``quality`` (a Quality or its
    text, e.g. "at-least:2") or ``view_values`` say otherwise; kw: other KCoverage fields."""

    scene = inst.meta.get("scene") or {}
    if not scene:
        raise InputError(f"instance {inst.name!r} is not a scene; give the model explicitly")
    if quality is not None:
        view_values = (quality if isinstance(quality, Quality) else parse(str(quality))).values
    elif view_values is None:
        view_values = parse(scene["quality"]).values
    return KCoverage(n=int(scene["n_cameras"] if n is None else n), view_values=tuple(view_values), **kw)
