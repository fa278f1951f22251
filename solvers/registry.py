"""The one registry of methods: every exact solver, heuristic and meta-solver is registered
here once, with its family, the models it solves and its options dataclass. The Python API,
the command line, the benchmark harness, ``multires``' inner solver and the bi-objective
methods all look methods up here, and the README's method table is generated from it.

A method is one class (the interface :class:`MethodBase`) with the decorator :func:`method`:

    @method
    class MyMethod(MethodBase):
        name, family, models = "my-method", "heuristic", ("max-coverage",)
        def run(self, instance, spec, options, ctx): ... return settle(...)

The registry finds cpo's own methods by importing every module of ``cpo.solvers`` (no list
to edit), and other packages' methods through the entry-point group ``cpo.methods``; a
method defined anywhere else is registered when its module is imported.

A method is named by a *method spec*: ``NAME[:INNER][@KEY=VALUE,...]``, e.g. ``highs``,
``rwls@iterations=500``, ``multires:highs`` (multires with the inner solver highs) or
``multires:greedy@rules=thesis``; ``INNER`` is the value of the option ``inner``.
"""

from __future__ import annotations

import dataclasses
import importlib
import pkgutil
from collections.abc import Callable
from dataclasses import dataclass
from importlib import metadata
from typing import ClassVar

from cpo.core.errors import InputError
from cpo.core.params import apply_overrides

from .details import SettleDetails

FAMILIES = ("exact", "heuristic", "meta", "continuous")


@dataclass(frozen=True)
class Method:
    """name: as users spell it; family: one of FAMILIES; models: the model kinds it solves;
    options: its options dataclass (every field has a default); run(instance, spec,
    options, context) -> Result; summary: one line for the tables; stochastic: its result
    depends on the seed; one_per_position: it keeps at most one camera per mount;
    keeps_distance: it keeps a model's minimum distance between cameras (min_distance_m;
    a method that does not refuses such a model)."""

    name: str
    family: str
    kinds: tuple[str, ...] | Callable[[], tuple[str, ...]]
    options: type
    run: Callable
    summary: str
    stochastic: bool = False
    one_per_position: bool = True
    origin: str = ""  # the module.class that registered it
    details: type = dict  # the TypedDict of what it writes in Result.extra
    keeps_distance: bool = False
    check: Callable | None = None  # check(options): refuses options the method cannot run with

    @property
    def models(self) -> tuple[str, ...]:
        """The model kinds it solves (a live list where the method reads the registered
        models, as the exact methods do: every kind with a sparse-matrix formulation)."""
        return tuple(self.kinds()) if callable(self.kinds) else self.kinds

    def make_options(self, values: dict | None = None, base=None):
        """The method's options from ``values`` (strings are converted by the field types)."""

        base = base if base is not None else self.options()
        if not isinstance(base, self.options):
            raise InputError(f"{self.name}: options must be {self.options.__name__}, got {type(base).__name__}")
        try:
            opts = apply_overrides(base, dict(values or {}))
        except InputError as e:
            fields = ", ".join(f.name for f in dataclasses.fields(self.options)) or "none"
            raise InputError(f"method {self.name}: {e} (its options: {fields})") from None
        if self.check is not None:
            try:
                self.check(opts)
            except InputError as e:
                raise InputError(f"method {self.name}: {e}") from None
        return opts

    def describe(self) -> dict:
        return {
            "name": self.name,
            "family": self.family,
            "models": list(self.models),
            "options": {f.name: _default(f) for f in dataclasses.fields(self.options)},
            "stochastic": self.stochastic,
            "one_per_position": self.one_per_position,
            "summary": self.summary,
        }


def _default(f):
    if f.default is not dataclasses.MISSING:
        return f.default
    if f.default_factory is not dataclasses.MISSING:
        return f.default_factory()
    return None


@dataclass(frozen=True)
class NoOptions:
    """This method has no options of its own."""


class MethodBase:
    """The interface of a method. A subclass sets the class attributes and implements
    :meth:`run`; :func:`method` registers it. name: as users spell it; family: one of
    FAMILIES; models: the model kinds it solves; options: its frozen options dataclass
    (every field with a default); stochastic: its result depends on the seed;
    one_per_position: it keeps at most one camera per mount (else its Results are checked
    against the model without that rule); keeps_distance: it keeps a model's minimum
    distance between cameras (else it refuses such a model); summary: one line for the
    tables (default: the first line of the docstring)."""

    name: ClassVar[str]
    family: ClassVar[str]
    models: ClassVar[tuple[str, ...] | Callable[[], tuple[str, ...]]]
    options: ClassVar[type] = NoOptions
    stochastic: ClassVar[bool] = False
    one_per_position: ClassVar[bool] = True
    keeps_distance: ClassVar[bool] = False
    summary: ClassVar[str] = ""
    details: ClassVar[type] = SettleDetails  # what it writes in Result.extra (cpo.solvers.details)

    def run(self, instance, spec, options, ctx):
        """Solve ``spec`` on ``instance`` with ``options`` within ``ctx`` (deadline, seed,
        threads, gap, progress); return the Result of :func:`cpo.solvers.settle.settle`."""
        raise NotImplementedError

    def check_options(self, options) -> None:
        """Refuse ``options`` this method cannot run with, before any work (InputError);
        the options dataclass checks its own fields, this what needs the method (e.g. raw
        parameters its solver would not take)."""


_REGISTRY: dict[str, Method] = {}
_ORDER: dict[str, int] = {}  # registration order, for a stable listing


def register(method: Method) -> Method:
    if method.family not in FAMILIES:
        raise InputError(f"method {method.name}: family must be one of {', '.join(FAMILIES)}, got {method.family!r}")
    old = _REGISTRY.get(method.name)
    if old is not None and old is not method and not _same_class(old, method):
        raise InputError(f"method {method.name!r} is registered twice ({old.origin or old.run} and {method.origin})")
    _REGISTRY[method.name] = method
    _ORDER.setdefault(method.name, len(_ORDER))
    return method


def _same_class(old: Method, new: Method) -> bool:
    """A user's method file run again (reloaded, or its code run twice) replaces its method;
    cpo's own methods cannot be replaced."""
    same = bool(old.origin) and old.origin.rsplit(".", 1)[-1] == new.origin.rsplit(".", 1)[-1]
    return same and not builtin(old)


def method(cls: type[MethodBase]) -> type[MethodBase]:
    """Register a :class:`MethodBase` subclass (the class decorator of every method)."""
    for attr in ("name", "family", "models"):
        if not hasattr(cls, attr):
            raise InputError(f"method class {cls.__name__}: set the class attribute {attr!r}")
    if not dataclasses.is_dataclass(cls.options):
        raise InputError(f"method {cls.name}: options must be a dataclass, got {cls.options!r}")
    summary = cls.summary or (cls.__doc__ or cls.__name__).strip().splitlines()[0]
    origin = f"{cls.__module__}.{cls.__qualname__}"
    made = cls()
    record = Method(
        cls.name,
        cls.family,
        cls.models if callable(cls.models) else tuple(cls.models),
        cls.options,
        made.run,
        summary,
        cls.stochastic,
        cls.one_per_position,
        origin,
        cls.details,
        cls.keeps_distance,
        made.check_options,
    )
    register(record)
    cls.record = record
    return cls


_LOADED: list[bool] = []


def _load() -> None:
    """Import every module of cpo.solvers (each registers its methods) and the entry points
    of the group ``cpo.methods``; once."""
    if _LOADED:
        return
    _LOADED.append(True)
    package = importlib.import_module(__name__.rsplit(".", 1)[0])
    for info in pkgutil.iter_modules(package.__path__):
        importlib.import_module(f"{package.__name__}.{info.name}")
    for ep in metadata.entry_points(group="cpo.methods"):
        ep.load()


def methods(family: str | None = None) -> list[Method]:
    """Every registered method (of one family): by family in FAMILIES order, then in
    registration order."""
    _load()
    ms = sorted(_REGISTRY.values(), key=lambda m: (FAMILIES.index(m.family), _ORDER[m.name]))
    return [m for m in ms if family is None or m.family == family]


def builtin(m: Method) -> bool:
    """Whether a method is one of cpo's own (not a user's or another package's)."""
    return (m.origin or getattr(m.run, "__module__", "")).startswith("cpo.")


def get(name: str) -> Method:
    _load()
    try:
        return _REGISTRY[name]
    except KeyError:
        raise InputError(f"unknown method {name!r}; expected one of {', '.join(_REGISTRY)}") from None


def parse(spec: str) -> tuple[Method, dict]:
    """A method spec (see the module docstring) -> (method, option values as strings)."""
    text = str(spec).strip()
    head, _, rest = text.partition("@")
    name, _, inner = head.partition(":")
    method = get(name.strip())
    values: dict = {}
    if inner:
        if "inner" not in {f.name for f in dataclasses.fields(method.options)}:
            raise InputError(f"method spec {text!r}: {method.name} takes no inner method")
        values["inner"] = inner.strip()
    if rest:
        for item in rest.split(","):
            k, eq, v = item.partition("=")
            if not eq or not k.strip():
                raise InputError(f"method spec {text!r}: expected NAME[:INNER][@KEY=VALUE,...]")
            values[k.strip()] = v.strip()
    return method, values


def is_stochastic(spec: str) -> bool:
    """Whether a method spec's result depends on the seed (a meta method's: its inner method's)."""
    m, values = parse(spec)
    if "inner" in values:
        return m.stochastic or parse(values["inner"])[0].stochastic
    return m.stochastic


def check_seed(instance: str, sampling: int | None, spec: str, seed: int) -> None:
    """Refuse a non-zero method seed for a method that is not random on an instance that
    samples (``sampling``: its sampling seed, None for one built without chance): five
    ``--seed`` runs would be five copies of one sample. The message names the spelling that
    was probably meant."""
    if not seed or sampling is None or is_stochastic(spec):
        return
    raise InputError(
        f"{instance}: seed {seed} is the method's random seed (--seed), and {parse(spec)[0].name} does not depend "
        f"on it; this instance's randomness is its sampling (now seed {sampling}): give -s seed={seed} "
        f"(cpo.instance(..., seed={seed}); in a grid NAME@seed={seed} or sample_seeds = [...])"
    )


def for_model(spec: str, kind: str) -> tuple[Method, dict]:
    """The method of a method spec for a model kind, with its option values: an exact
    method named for the bi-objective model runs the ``biobjective`` method around it
    (``cpo.solve(inst, cpo.Biobjective(p), "highs")`` is ``biobjective:highs``)."""
    m, values = parse(spec)
    if kind == "biobjective" and m.family == "exact":
        m, values = get("biobjective"), {"inner": m.name, **values}
    check_model(m, kind)
    return m, values


def check_model(method: Method, kind: str) -> None:
    if kind not in method.models:
        raise InputError(f"method {method.name} solves {', '.join(method.models)}, not {kind}")


def markdown_table() -> str:
    """The README's method table of cpo's own methods, generated from the registry."""
    lines = ["| method | family | models | options (defaults) | what |", "|---|---|---|---|---|"]
    for m in filter(builtin, methods()):
        opts = ", ".join(f"`{f.name}={_default(f)!r}`" for f in dataclasses.fields(m.options)) or "-"
        lines.append(f"| `{m.name}` | {m.family} | {', '.join(m.models)} | {opts} | {m.summary} |")
    return "\n".join(lines)
