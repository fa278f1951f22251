"""The models (each kind its own type; formulations, reductions, methods and verification
take them as they are):

    cpo.MaxCoverage(n=5)                       best coverage with n cameras (compact form)
    cpo.MaxCoverage(n=5, form="linearized")    the thesis's linearized-product form
    cpo.SetCover(p=0.95)                       fewest cameras covering a share p of the weight
    cpo.KCoverage(n=5, view_values=(1, 1.5))   reward second views (f of the number of views)
    cpo.Biobjective(p=0.95)                    Pub1's lexicographic method
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from cpo.core.errors import InputError
from cpo.core.params import from_dict
from cpo.core.quality import Quality, parse

from .problem import Model, ModelKind, check_cameras, check_costs, check_share, check_spacing, check_view_values

FORMS = ("compact", "linearized")
PRODUCTS = ("all", "seen")


@dataclass(frozen=True)
class MaxCoverage(Model):
    """n cameras maximizing the weight of the points they see. exact_n: exactly n (else at
    most n); one_per_position: at most one camera per mount; cost_column, budget: a poses
    column of camera costs and the largest total cost; form: "compact" (c_j <= sum x) or
    "linearized" (the thesis's product variables; products "all", one per (point, pose)
    pair as the thesis built it, or "seen", only the pairs with g_jp = 1, which have the
    same optimum; refused above max_products); reduce: apply the exact reductions;
    continuous: each camera's yaw and pitch free in its mount's range (the continuous
    methods: refine, minlp, and on pub4 instances fst-pso, bo, cma); min_distance_m: no two
    cameras closer than this (metres, between mount positions)."""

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
    min_distance_m: float | None = None

    def __post_init__(self):
        check_cameras(self.n)
        check_spacing(self)
        if self.form not in FORMS:
            raise InputError(f"form must be one of {', '.join(FORMS)}, got {self.form!r}")
        if self.products not in PRODUCTS:
            raise InputError(f"products must be one of {', '.join(PRODUCTS)}, got {self.products!r}")
        if self.budget is not None and self.budget < 0:
            raise InputError(f"budget must be >= 0, got {self.budget}")
        check_costs(self, needs_budget=True)
        if self.continuous and self.form != "compact":
            raise InputError("a continuous-orientation model has no linearized form")

    @property
    def kind(self) -> ModelKind:
        if self.continuous:
            return ModelKind.MAX_COVERAGE_CONTINUOUS
        return ModelKind.MAX_COVERAGE if self.form == "compact" else ModelKind.MAX_COVERAGE_LINEARIZED

    @property
    def formulation(self) -> str | None:
        return None if self.continuous else "max_coverage" if self.form == "compact" else "linearized"

    @property
    def lp_fixable(self) -> bool:
        return self.form == "compact" and not self.continuous and self.budget is None and self.cost_column is None

    @property
    def swappable(self) -> bool:
        return not self.continuous and self.budget is None

    # max coverage is k-coverage with f = 1 for a point seen at least once
    view_values = (1.0,)
    concave = True

    @property
    def marginal_values(self) -> np.ndarray:
        return np.ones(1)


@dataclass(frozen=True)
class SetCover(Model):
    """The fewest (or cheapest, with cost_column) cameras seeing every coverable point
    (p = 1) or a share p of the point weight; min_distance_m: no two cameras closer."""

    p: float = 1.0
    one_per_position: bool = True
    cost_column: str | None = None
    reduce: bool = True
    min_distance_m: float | None = None

    def __post_init__(self):
        check_share(self.p)
        check_spacing(self)
        check_costs(self, needs_budget=False)

    kind = ModelKind.SET_COVER
    maximize, covers, formulation = False, True, "set_cover"


@dataclass(frozen=True)
class KCoverage(Model):
    """n cameras maximizing sum_j w_j f(views_j) for f(1), f(2), ... = view_values
    (non-decreasing, f(0) = 0, constant after the last; concave for a submodular objective,
    e.g. :func:`cpo.core.quality.random_decreasing`; non-concave such as
    :func:`cpo.core.quality.at_least` (2) is solved exactly with binary views)."""

    n: int = 5
    view_values: tuple[float, ...] = (1.0, 1.5)
    exact_n: bool = True
    one_per_position: bool = True
    reduce: bool = True
    min_distance_m: float | None = None

    def __post_init__(self):
        check_cameras(self.n)
        check_spacing(self)
        object.__setattr__(self, "view_values", check_view_values(self.view_values))

    kind = ModelKind.K_COVERAGE
    counts_views, formulation = True, "k_coverage"

    @property
    def marginal_values(self) -> np.ndarray:
        """f(k) - f(k-1) for k = 1..K."""
        return np.diff(np.concatenate([[0.0], np.asarray(self.view_values, dtype=float)]))

    @property
    def view_marginals(self) -> np.ndarray:
        return self.marginal_values

    @property
    def swappable(self) -> bool:
        return True

    @property
    def concave(self) -> bool:
        """Whether f is concave (the objective monotone submodular; the MIP's views need no
        binary variables). A non-concave f (e.g. "seen by >= 2") is solved with ordered
        binary views."""
        return Quality(tuple(float(v) for v in self.marginal_values)).submodular


@dataclass(frozen=True)
class Biobjective(Model):
    """Pub1's lexicographic method: the fewest cameras reaching a share p of the weight,
    then the best coverage with that many."""

    p: float = 0.95
    one_per_position: bool = True

    def __post_init__(self):
        check_share(self.p)

    kind = ModelKind.BIOBJECTIVE


# What each model field means, as the command line's -p and `cpo params model` show it
# (every field of every kind in MODELS has a line; a test checks it).
FIELD_DOCS = {
    "n": "cameras (default 5; on a scene, the scene's)",
    "exact_n": "exactly n (true, default) or at most n (false)",
    "one_per_position": "at most one camera per mount (default true)",
    "cost_column": "poses column of camera costs",
    "budget": "largest total camera cost",
    "p": "set cover, biobjective: share of the point weight to cover",
    "view_values": "k-coverage: f(1),f(2),... (default 1,1.5)",
    "form": "max coverage: compact or linearized",
    "products": "linearized form: all (the thesis) or seen",
    "max_products": "linearized form: most product variables allowed",
    "reduce": "apply the exact reductions (default true)",
    "min_distance_m": "no two cameras closer than this (metres)",
    "continuous": "max coverage with free yaw and pitch",
}


MODELS: dict[str, tuple[type[Model], dict]] = {}  # each kind: its type and the fields that select it


def register_model(cls: type[Model], select: dict | None = None, docs: dict[str, str] | None = None) -> type[Model]:
    """Register a model kind: its type (a frozen dataclass subclass of Model that answers
    what the layers ask, :class:`cpo.models.problem.Model`), the fields that select the kind
    (``{"form": "linearized"}``) and the -p line of each field not yet in FIELD_DOCS. The
    command line, ``cpo params model`` and the exact methods (for a kind whose
    ``formulation`` has rows in :mod:`cpo.models.matrix`) know it from here."""
    select = dict(select or {})
    kind = str(cls(**select).kind)
    if kind in MODELS and MODELS[kind][0] is not cls:
        raise InputError(f"model kind {kind!r} is registered twice ({MODELS[kind][0].__name__} and {cls.__name__})")
    FIELD_DOCS.update(docs or {})
    missing = [f.name for f in fields(cls) if f.name not in FIELD_DOCS]
    if missing:
        raise InputError(f"model {kind}: give the -p line of its fields {', '.join(missing)} (docs=)")
    MODELS[kind] = (cls, select)
    return cls


register_model(MaxCoverage)
register_model(MaxCoverage, {"form": "linearized"})
register_model(SetCover)
register_model(KCoverage)
register_model(Biobjective)
register_model(MaxCoverage, {"continuous": True})


def model_class(kind: ModelKind | str) -> tuple[type[Model], dict]:
    """The model type of a kind and the fields that select it ({"form": "linearized"} for
    max-coverage-linearized, {"continuous": True} for max-coverage-continuous)."""
    if kind not in MODELS:
        raise InputError(f"unknown model {kind!r}; expected one of {', '.join(MODELS)}")
    cls, select = MODELS[str(kind)]
    return cls, dict(select)


def model_of(kind: ModelKind | str, params: dict) -> Model:
    """The model a Result was solved under: its kind and the model's fields among its
    params (a Result's params also hold the method's; those are left out)."""
    cls, select = model_class(kind)
    names = set(field_names(cls)) - set(select)
    return from_dict(cls, {**select, **{k: v for k, v in (params or {}).items() if k in names}})


def field_names(cls: type[Model]) -> list[str]:
    return [f.name for f in fields(cls)]


def field_docs() -> dict[str, str]:
    """Every field of the models in :data:`MODELS` with its line of :data:`FIELD_DOCS`, in
    the models' order (a field without a line raises KeyError)."""
    out: dict[str, str] = {}
    for cls, _ in MODELS.values():
        for f in fields(cls):
            out.setdefault(f.name, FIELD_DOCS[f.name])
    return out


def models_with(field_name: str) -> list[str]:
    """The model types (by their plain kind in :data:`MODELS`) that have the field ``field_name``."""
    return [kind for kind, (cls, select) in MODELS.items() if not select and field_name in field_names(cls)]


def as_model(model) -> Model:
    """``model`` itself, checked to be one."""
    if isinstance(model, Model):
        return model
    raise InputError(f"expected a model (cpo.MaxCoverage, cpo.SetCover, cpo.KCoverage, cpo.Biobjective), got {model!r}")


def scene_model(inst, n: int | None = None, quality=None, view_values=None, **kw):
    """The k-coverage model of a scene instance: its number of cameras and quality
    function (see :mod:`cpo.core.quality`), unless ``n``, ``quality`` (a Quality or its
    text, e.g. "at-least:2") or ``view_values`` say otherwise; kw: other KCoverage fields."""

    scene = inst.meta.get("scene") or {}
    if not scene:
        raise InputError(f"instance {inst.name!r} is not a scene; give the model explicitly")
    if quality is not None:
        view_values = (quality if isinstance(quality, Quality) else parse(str(quality))).values
    elif view_values is None:
        view_values = parse(scene["quality"]).values
    return KCoverage(n=int(scene["n_cameras"] if n is None else n), view_values=tuple(view_values), **kw)
