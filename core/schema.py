"""One validation layer for the documents cpo reads from files: instance metadata
(``meta.json``), scene files, benchmark grid files and Result JSON.

:func:`read_document` (:func:`read_bytes`, then :func:`parse_document`) reads a TOML or
JSON file within a size limit (a folder, a FIFO, a device, an oversized, non-UTF-8,
malformed or too deeply nested file, or one that is not a table of keys is refused);
:func:`check_version` takes the document's version field (a newer version than this cpo
reads is refused, naming both); :func:`check` checks the keys
of a table against declared fields (:func:`whole`, :func:`number`, :func:`text`,
:func:`names`, :func:`table`, :func:`list_of`, :func:`one_of`, :func:`optional`): types,
finiteness, ranges and lengths before any value is used, unknown keys refused where the
document's keys are all declared. Every refusal is one :class:`~cpo.core.errors.InputError`
that names the file, the field, what was expected and what arrived.

The versions (``VERSIONS``): a file without its version field is read as version 1.
"""

from __future__ import annotations

import json
import math
import os
import stat
import tomllib
from collections.abc import Callable
from pathlib import Path
from typing import Any

from cpo.core.errors import InputError

__all__ = [
    "VERSIONS",
    "Bad",
    "any_of",
    "check",
    "check_version",
    "finite",
    "list_of",
    "names",
    "number",
    "one_of",
    "optional",
    "parse_document",
    "read_bytes",
    "read_document",
    "strict_json",
    "table",
    "text",
    "whole",
]

# what each document's version field is called and the newest version this cpo reads
VERSIONS = {
    "instance metadata": ("format_version", 3),  # 3: meta.json carries its own sha256
    "scene file": ("version", 1),
    "grid file": ("version", 1),
    "Result": ("schema", 2),  # 2: termination and solution_status
}

MAX_DOCUMENT_BYTES = 64 * 2**20  # a scene, grid or metadata file; Results have their own limit


class Bad(Exception):
    """Raised by a field check: what was expected."""

    def __init__(self, expected: str):
        super().__init__(expected)
        self.expected = expected


Check = Callable[[Any], Any]


def _shown(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


def _a(what: str) -> str:
    return ("an " if what[:1].lower() in "aeiou" else "a ") + what


def read_document(path: str | os.PathLike, what: str, *, max_bytes: int = MAX_DOCUMENT_BYTES) -> dict:
    """The table of keys in TOML or JSON file ``path`` (by its suffix; anything else is read
    as JSON) -- or an InputError naming the file and saying what ``what`` (e.g. "scene
    file") was expected to be."""
    return parse_document(read_bytes(path, what, max_bytes=max_bytes), path, what)


def read_bytes(path: str | os.PathLike, what: str, *, max_bytes: int = MAX_DOCUMENT_BYTES) -> bytes:
    """The bytes of ``path``, a regular file of at most ``max_bytes`` (else an InputError)."""
    p = Path(path)
    try:
        st = p.stat()
    except FileNotFoundError:
        raise InputError(f"{p}: no such {what}") from None
    except OSError as e:
        raise InputError(f"{p}: cannot read the {what} ({e.strerror or e})") from None
    if not stat.S_ISREG(st.st_mode):
        kind = "a folder" if stat.S_ISDIR(st.st_mode) else "not a regular file"
        raise InputError(f"{p}: {kind}; expected {_a(what)}")
    if st.st_size > max_bytes:
        raise InputError(f"{p}: {st.st_size:,} bytes, more than {_a(what)} can hold ({max_bytes:,})")
    try:
        return p.read_bytes()
    except OSError as e:
        raise InputError(f"{p}: cannot read the {what} ({e.strerror or e})") from None


def parse_document(raw: bytes, path: str | os.PathLike, what: str) -> dict:
    """The table of keys in ``raw``, the bytes of file ``path`` (TOML by its suffix, else JSON)."""
    p = Path(path)
    try:
        body = raw.decode("utf-8")
        doc = tomllib.loads(body) if p.suffix.lower() == ".toml" else strict_json(body)
    except _NotJson as e:
        raise InputError(f"{p}: not a valid {what} ({e})") from None
    except UnicodeDecodeError:
        raise InputError(f"{p}: not {_a(what)} (not UTF-8 text)") from None
    except RecursionError:
        raise InputError(f"{p}: not {_a(what)} (nested too deeply)") from None
    except (tomllib.TOMLDecodeError, json.JSONDecodeError) as e:
        raise InputError(f"{p}: not a valid {what} ({type(e).__name__}: {str(e)[:200]})") from None
    if not isinstance(doc, dict):
        raise InputError(f"{p}: {_a(what)} holds a table of keys, got {type(doc).__name__}")
    return doc


class _NotJson(ValueError):
    pass


def _constant(name: str):
    raise _NotJson(f"{name} is not a number JSON allows")


def _finite_float(text: str) -> float:
    x = float(text)
    if not math.isfinite(x):
        raise _NotJson(f"{text[:40]} is beyond the range of a number")
    return x


def _no_duplicates(pairs: list) -> dict:
    out = {}
    for k, v in pairs:
        if k in out:
            raise _NotJson(f"the key {k[:60]!r} appears twice in one object")
        out[k] = v
    return out


def finite(v):
    """A JSON-ready value with every float that is not finite (nan, inf) made None, at any
    depth: what cpo writes, :func:`strict_json` reads back."""
    if isinstance(v, float):
        return v if math.isfinite(v) else None
    if isinstance(v, dict):
        return {k: finite(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [finite(x) for x in v]
    return v


def strict_json(text: str):
    """``text`` parsed as JSON as the standard has it: NaN and Infinity, numbers beyond a
    float's range and a key given twice in one object are refused (a ValueError), never
    read as nan, inf or the last of the two."""
    return json.loads(text, parse_constant=_constant, parse_float=_finite_float, object_pairs_hook=_no_duplicates)


def check_version(doc: dict, what: str, where: str) -> int:
    """The version of document ``doc`` (a ``what`` from ``VERSIONS``; 1 when the field is
    absent), removed from ``doc``; a newer version than this cpo reads is refused. ``where``:
    the file named in the error (or "")."""
    key, newest = VERSIONS[what]
    v = doc.pop(key, 1)
    at = f"{where}: " if where else ""
    if isinstance(v, bool) or not isinstance(v, int) or v < 1:
        raise InputError(f"{at}{key}: expected a version number >= 1, got {_shown(v)}")
    if v > newest:
        raise InputError(
            f"{at}{_a(what)} of version {v}; this cpo reads versions up to {newest} (a newer cpo wrote it)"
        )
    return v


def check(doc: dict, fields: dict[str, Check], where: str, *, others: bool = False) -> dict:
    """``doc`` with each declared key's value checked (and converted) by its field check;
    keys not declared are refused unless ``others``. ``where``: the file (and table) named
    in the error."""
    if not others:
        unknown = sorted(set(doc) - set(fields))
        if unknown:
            raise InputError(f"{where}: unknown keys {unknown}; expected some of {sorted(fields)}")
    out = dict(doc)
    for key, field in fields.items():
        if key in doc:
            try:
                out[key] = field(doc[key])
            except Bad as e:
                raise InputError(f"{where}: {key}: expected {e.expected}, got {_shown(doc[key])}") from None
    return out


# ---------------------------------------------------------------- field checks


def whole(lo: int = 0, hi: int | None = None) -> Check:
    """A whole number (not a bool) in [lo, hi]."""
    span = f"a whole number >= {lo}" + (f" and <= {hi:,}" if hi is not None else "")

    def f(v):
        if isinstance(v, bool) or not isinstance(v, int) or v < lo or (hi is not None and v > hi):
            raise Bad(span)
        return v

    return f


def number(lo: float = -math.inf, hi: float = math.inf, *, above: bool = False) -> Check:
    """A finite number (not a bool) >= lo (> lo with ``above``) and <= hi, as a float."""
    span = "a finite number" + (f" {'>' if above else '>='} {lo:g}" if lo > -math.inf else "")
    span += f" <= {hi:g}" if hi < math.inf else ""

    def f(v):
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise Bad(span)
        x = float(v)
        if not math.isfinite(x) or x < lo or (above and x == lo) or x > hi:
            raise Bad(span)
        return x

    return f


def text(*, empty: bool = False, max_len: int = 10_000) -> Check:
    """A text value (non-empty unless ``empty``)."""

    def f(v):
        if not isinstance(v, str) or (not v and not empty) or len(v) > max_len:
            raise Bad("text" if empty else "a non-empty text")
        return v

    return f


def names(*, max_len: int = 10_000) -> Check:
    """A non-empty list of non-empty texts, as a tuple."""

    def f(v):
        if not isinstance(v, list) or not v or len(v) > max_len or not all(isinstance(x, str) and x for x in v):
            raise Bad("a non-empty list of names")
        return tuple(v)

    return f


def table(values: Check | None = None) -> Check:
    """A table of keys (a JSON object); with ``values``, each value checked by it."""

    def f(v):
        if not isinstance(v, dict):
            raise Bad("a table of keys")
        if values is None:
            return v
        out = {}
        for k, x in v.items():
            try:
                out[k] = values(x)
            except Bad as e:
                raise Bad(f"a table whose values are each {e.expected} ({k!r} is not)") from None
        return out

    return f


def list_of(item: Check, *, min_len: int = 1, max_len: int = 100_000) -> Check:
    """A list of ``min_len`` .. ``max_len`` values, each checked by ``item``, as a tuple."""

    def f(v):
        if not isinstance(v, list) or not min_len <= len(v) <= max_len:
            raise Bad(f"a list of {min_len} to {max_len:,} values")
        try:
            return tuple(item(x) for x in v)
        except Bad as e:
            raise Bad(f"a list of {e.expected}") from None

    return f


def one_of(*choices: Any) -> Check:
    """One of ``choices`` (compared with ==, bools never equal to numbers)."""

    def f(v):
        for c in choices:
            if type(v) is type(c) and v == c:
                return v
        raise Bad("one of " + ", ".join(repr(c) for c in choices))

    return f


def optional(inner: Check) -> Check:
    """None (JSON null) or what ``inner`` accepts."""

    def f(v):
        if v is None:
            return None
        try:
            return inner(v)
        except Bad as e:
            raise Bad(f"null or {e.expected}") from None

    return f


def any_of(*checks: Check) -> Check:
    """What the first of ``checks`` that accepts the value makes of it."""

    def f(v):
        expected = []
        for c in checks:
            try:
                return c(v)
            except Bad as e:
                expected.append(e.expected)
        raise Bad(" or ".join(expected))

    return f
