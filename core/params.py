"""Parameters as frozen dataclasses, overridden by dotted keys ("camera.hfov_deg": 90)."""

from __future__ import annotations

import dataclasses
import json
import math
import re
import types
import typing
from typing import Any

from cpo.core.errors import InputError


def _coerce(value: Any, hint: Any, key: str) -> Any:
    """``value`` (text from a command line or a file, or a value) as the type ``hint``
    says, or an InputError naming ``key`` and what was expected."""
    origin = typing.get_origin(hint)
    if origin in (typing.Union, types.UnionType):
        return _coerce_union(value, typing.get_args(hint), key)
    if origin is tuple:
        return _coerce_tuple(value, typing.get_args(hint), key)
    if hint is dict or origin is dict:
        return _coerce_dict(value, key)
    if dataclasses.is_dataclass(hint):
        if isinstance(value, hint):
            return value
        if isinstance(value, dict):
            return from_dict(hint, value, prefix=key + ".")
        if isinstance(value, str) and hasattr(hint, "parse"):
            return hint.parse(value)
        raise InputError(f"{key}: expected {hint.__name__}, got {value!r}")
    try:
        return _coerce_scalar(value, hint, key)
    except InputError:
        raise
    except (TypeError, ValueError, OverflowError):
        raise InputError(f"{key}: expected {getattr(hint, '__name__', hint)}, got {value!r}") from None


def _coerce_union(value: Any, args: tuple, key: str) -> Any:
    is_none = value is None or (isinstance(value, str) and value.lower() in ("none", "null", ""))
    if is_none and type(None) in args:
        return None
    errors = []
    for a in args:
        if a is type(None):
            continue
        try:
            return _coerce(value, a, key)
        except InputError as e:
            errors.append(str(e))
    raise InputError(errors[0] if errors else f"{key}: cannot use {value!r}")


def _coerce_tuple(value: Any, args: tuple, key: str) -> tuple:
    if isinstance(value, str):
        text = value.strip()
        try:
            items = json.loads(text) if text.startswith("[") else [v for v in text.split(",") if v.strip()]
        except json.JSONDecodeError:
            raise InputError(f"{key}: expected a list such as [1, 2, 3], got {value!r}") from None
    elif isinstance(value, list | tuple):
        items = list(value)
    else:
        raise InputError(f"{key}: expected a list of values, got {value!r}")
    if not isinstance(items, list):
        raise InputError(f"{key}: expected a list of values, got {value!r}")
    if len(args) == 2 and args[1] is Ellipsis:
        return tuple(_coerce(v, args[0], key) for v in items)
    if len(items) != len(args):
        raise InputError(f"{key}: expected {len(args)} values, got {len(items)} ({value!r})")
    return tuple(_coerce(v, a, key) for v, a in zip(items, args, strict=True))


def _coerce_dict(value: Any, key: str) -> dict:
    # a JSON object ('{"time_limit": 5}') or dotted keys (params.time_limit=5); values
    # given as text are read as JSON where they parse (5 -> 5, true -> True, abc -> 'abc')
    if isinstance(value, str):
        try:
            value = json.loads(value)
        except json.JSONDecodeError:
            raise InputError(f'{key}: expected a JSON object such as {{"name": 1}}, got {value!r}') from None
    if not isinstance(value, dict):
        raise InputError(f"{key}: expected a mapping of names to values, got {value!r}")
    return {str(k): _scalar(v) for k, v in value.items()}


def _coerce_scalar(value: Any, hint: Any, key: str) -> Any:
    """bool, int, float or str from text or a value (ValueError or TypeError when it is
    not one); any other hint: the value as it is."""
    if hint is bool:
        if isinstance(value, str):
            low = value.lower()
            if low in ("1", "true", "yes", "on"):
                return True
            if low in ("0", "false", "no", "off"):
                return False
            raise ValueError(value)
        return bool(value)
    if hint is int:
        if isinstance(value, bool):
            raise ValueError(value)  # true is not 1
        if isinstance(value, str):
            value = number_text(value, key)
        if isinstance(value, float) and not (math.isfinite(value) and value.is_integer()):
            raise ValueError(value)
        return int(value)
    if hint is float:
        if isinstance(value, bool):
            raise ValueError(value)
        out = float(number_text(value, key)) if isinstance(value, str) else float(value)
        if not math.isfinite(out):
            raise InputError(f"{key}: expected a finite number, got {value!r}")
        return out
    if hint is str:
        if value is None or isinstance(value, list | tuple | dict):
            raise ValueError(value)
        return str(value)
    return value


_INT = re.compile(r"[+-]?[0-9]+")
_FLOAT = re.compile(r"[+-]?([0-9]+\.?[0-9]*|\.[0-9]+)([eE][+-]?[0-9]+)?")


def number_text(text: str, key: str) -> int | float:
    """A number written in ASCII decimal ("12", "-3", "0.5", "1e-3", "inf", "nan"; an int
    when it has no point or exponent): one parser for every number a user types, so that
    "1_0" (Python's digit grouping) and other scripts' digits ("٥") are refused, not read
    as 10 and 5."""
    t = text.strip()
    if _INT.fullmatch(t):
        return int(t)
    if _FLOAT.fullmatch(t) or t.lower().lstrip("+-") in ("inf", "infinity", "nan"):
        return float(t)
    raise InputError(f"{key}: expected a number in ASCII decimal (such as 12, 0.5 or 1e-3), got {text!r}")


def _scalar(value: Any) -> Any:
    if isinstance(value, str):
        try:
            return json.loads(value)
        except json.JSONDecodeError:
            return value
    return value


def _hints(cls) -> dict:
    return typing.get_type_hints(cls)


def from_dict(cls, data: dict, prefix: str = ""):
    """Build dataclass ``cls`` from a (possibly nested) dict, checking every key."""
    hints = _hints(cls)
    names = {f.name for f in dataclasses.fields(cls)}
    kwargs = {}
    for k, v in data.items():
        if k not in names:
            raise InputError(f"unknown parameter {prefix}{k!r}; expected one of {', '.join(sorted(names))}")
        kwargs[k] = _coerce(v, hints[k], prefix + k)
    try:
        return cls(**kwargs)
    except TypeError as e:
        raise InputError(f"bad parameters for {cls.__name__}: {e}") from None


def apply_overrides(obj, overrides: dict[str, Any] | None):
    """A copy of dataclass ``obj`` with dotted-key overrides applied ({"camera.far_m": 15})."""
    if not overrides:
        return obj
    nested: dict[str, Any] = {}
    for key, value in overrides.items():
        head, _, rest = key.partition(".")
        if rest:
            nested.setdefault(head, {})[rest] = value
        else:
            nested[head] = value
    hints = _hints(type(obj))
    names = {f.name for f in dataclasses.fields(obj)}
    changes = {}
    for head, value in nested.items():
        if head not in names:
            raise InputError(f"unknown parameter {head!r}; expected one of {', '.join(sorted(names))}")
        current = getattr(obj, head)
        if dataclasses.is_dataclass(current) and isinstance(value, dict):
            try:
                changes[head] = apply_overrides(current, value)
            except InputError as e:
                raise InputError(f"{head}: {e}") from None
        else:
            changes[head] = _coerce(value, hints[head], head)
            if isinstance(current, dict) and isinstance(changes[head], dict):
                changes[head] = {**current, **changes[head]}  # params.KEY=VALUE adds to the mapping
    try:
        return dataclasses.replace(obj, **changes)
    except TypeError as e:
        raise InputError(f"bad parameters: {e}") from None


def to_dict(obj) -> dict:
    """JSON-ready dict of a (nested) dataclass; tuples become lists."""
    return json.loads(json.dumps(dataclasses.asdict(obj), default=str))


def coerce(value: Any, hint: Any, key: str) -> Any:
    """``value`` (often text from the command line) as the type ``hint`` ("true" -> True, ...),
    or a clear InputError naming ``key``."""
    return _coerce(value, hint, key)


def parse_assignments(items: list[str] | None) -> dict[str, str]:
    """['camera.far_m=15', 'n_cameras=4'] -> {'camera.far_m': '15', 'n_cameras': '4'}."""
    out = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise InputError(f"expected KEY=VALUE, got {item!r}")
        if not value.strip():
            raise InputError(f"{key.strip()}: no value after '=' (give one; 'none' resets an optional value)")
        out[key.strip()] = value.strip()
    return out
