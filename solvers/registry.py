"""The one registry of methods: every exact solver, heuristic and meta-solver is registered
here once, with its family, the models it solves and its options dataclass. The Python API,
the command line, the benchmark harness, ``multires``' inner solver and the bi-objective
methods all look methods up here, and the README's method table is generated from it.

A method is named by a *method spec*: ``NAME[:INNER][@KEY=VALUE,...]``, e.g. ``highs``,
``rwls@iterations=500``, ``multires:highs`` (multires with the inner solver highs) or
``multires:greedy@rules=thesis``; ``INNER`` is the value of the option ``inner``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass

from cpo.errors import InputError

FAMILIES = ("exact", "heuristic", "meta", "continuous")


@dataclass(frozen=True)
class Method:
    """name: as users spell it; family: one of FAMILIES; models: the model kinds it solves;
    options: its options dataclass (every field has a default); run(instance, spec,
    options, context) -> Result; summary: one line for the tables; stochastic: its result
    depends on the seed; one_per_position: it keeps at most one camera per mount."""

    name: str
    family: str
    models: tuple[str, ...]
    options: type
    run: Callable
    summary: str
    stochastic: bool = False
    one_per_position: bool = True

    def make_options(self, values: dict | None = None, base=None):
        """The method's options from ``values`` (strings are converted by the field types)."""
        from cpo.params import apply_overrides

        base = base if base is not None else self.options()
        if not isinstance(base, self.options):
            raise InputError(f"{self.name}: options must be {self.options.__name__}, got {type(base).__name__}")
        try:
            return apply_overrides(base, dict(values or {}))
        except InputError as e:
            fields = ", ".join(f.name for f in dataclasses.fields(self.options)) or "none"
            raise InputError(f"method {self.name}: {e} (its options: {fields})") from None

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


_REGISTRY: dict[str, Method] = {}
_MODULES = ("exact", "heuristics", "multires", "continuous", "minlp", "blackbox")


def register(method: Method) -> Method:
    if method.family not in FAMILIES:
        raise ValueError(f"{method.name}: unknown family {method.family!r}")
    if method.name in _REGISTRY and _REGISTRY[method.name] is not method:
        raise ValueError(f"method {method.name!r} is registered twice")
    _REGISTRY[method.name] = method
    return method


def _load() -> None:
    import importlib

    for mod in _MODULES:
        importlib.import_module(f"cpo.solvers.{mod}")


def methods(family: str | None = None) -> list[Method]:
    """Every registered method (of one family): by module in ``_MODULES`` order, then in
    registration order (so the listing does not depend on which module was imported first)."""
    _load()

    def rank(m: Method) -> int:
        mod = getattr(m.run, "__module__", "").rsplit(".", 1)[-1]
        return _MODULES.index(mod) if mod in _MODULES else len(_MODULES)

    ms = sorted(_REGISTRY.values(), key=rank)  # stable: registration order within a module
    return [m for m in ms if family is None or m.family == family]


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


def check_model(method: Method, kind: str) -> None:
    if kind not in method.models:
        raise InputError(f"method {method.name} solves {', '.join(method.models)}, not {kind}")


def markdown_table() -> str:
    """The README's method table, generated from the registry."""
    lines = ["| method | family | models | options (defaults) | what |", "|---|---|---|---|---|"]
    for m in methods():
        opts = ", ".join(f"`{f.name}={_default(f)!r}`" for f in dataclasses.fields(m.options)) or "-"
        lines.append(f"| `{m.name}` | {m.family} | {', '.join(m.models)} | {opts} | {m.summary} |")
    return "\n".join(lines)
