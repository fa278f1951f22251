"""External set-cover formats: OR-Library (Beasley; row-major ``scp*`` files and
column-major ``rail*`` files, plain or gzipped), the GECCO-2020 OCP competition format, and
writing OR-Library files. Rows are the elements (control points), columns the sets
(camera candidates); indices in the files are 1-based.

The resulting Instance has no geometry (NaN coordinates); its poses table carries a
``cost`` column, and every pose is its own position.
"""

from __future__ import annotations

import gzip
import os
from pathlib import Path

import numpy as np
import scipy.sparse as sp

from cpo.core.atomic import atomic_write_text
from cpo.core.checksum import sha256_of
from cpo.core.errors import InputError
from cpo.core.instance import Instance
from cpo.core.memory import check_memory, human, memory_budget

FORMATS = ("orlib", "rail", "gecco")


# memory per byte of (decompressed) text while it is split into int64 tokens: the text,
# Python's list of byte strings (about 40 B per token of at least 2 bytes) and the array
TOKEN_BYTES_PER_TEXT_BYTE = 25
BYTES_PER_COLUMN = 200  # a pose's costs, table row and matrix column
BYTES_PER_ROW = 100  # a point's table row and matrix row
BYTES_PER_ENTRY = 24  # a matrix entry (row, column and the CSC copy)


def _tokens(path: Path) -> np.ndarray:
    """The file's whitespace-separated integers; its size (decompressed, read in pieces and
    stopped at the memory budget: a gzip bomb is refused) checked before they are split."""
    if not path.is_file():
        raise InputError(f"{path}: {'a folder' if path.is_dir() else 'no such file'}; expected a set-cover file")
    budget = memory_budget()
    most = budget // TOKEN_BYTES_PER_TEXT_BYTE
    with open(path, "rb") as f:
        gz = f.read(2) == b"\x1f\x8b"
    try:
        with gzip.open(path, "rb") if gz else open(path, "rb") as f:
            raw = f.read(most + 1)
    except (OSError, EOFError) as e:
        raise InputError(f"{path}: corrupt gzip data ({e})") from None
    if len(raw) > most:
        check_memory(
            (len(raw) + 1) * TOKEN_BYTES_PER_TEXT_BYTE,
            f"reading {path.name}",
            f"more than {human(most)} of text{' decompressed' if gz else ''}, {TOKEN_BYTES_PER_TEXT_BYTE} B per byte",
            budget,
            "a set-cover file of that size is beyond this machine",
        )
    try:
        return np.array(raw.split(), dtype=np.int64)
    except OverflowError:
        raise InputError(f"{path}: a number beyond 64-bit integers (expected counts and indices)") from None
    except ValueError:
        raise InputError(f"{path}: expected whitespace-separated integers") from None


def _check_header(path: Path, m: int, n: int, t: np.ndarray, rows_per_line: bool) -> None:
    """The counts of the header against the file's own length (each row, or each column,
    needs at least one token) and the memory budget, before anything is allocated."""
    _check(path, m > 0 and n > 0, f"expected positive row and column counts, got m={m:,}, n={n:,}")
    lines, what = (m, "rows") if rows_per_line else (n, "columns")
    _check(path, lines <= len(t), f"the header announces {lines:,} {what}, but the file holds only {len(t):,} numbers")
    estimate = n * BYTES_PER_COLUMN + m * BYTES_PER_ROW + len(t) * BYTES_PER_ENTRY
    check_memory(estimate, f"reading {path.name}", f"{m:,} rows x {n:,} columns", memory_budget(), "use a smaller file")


def detect_format(path: str | os.PathLike) -> str:
    name = Path(path).name.lower()
    if name.startswith("rail"):
        return "rail"
    return "orlib"


def _check(path, cond: bool, what: str) -> None:
    if not cond:
        raise InputError(f"{path}: {what}")


def _parse_orlib(path: Path, t: np.ndarray):
    _check(path, len(t) >= 2, "expected 'm n' on the first line")
    m, n = int(t[0]), int(t[1])
    _check_header(path, m, n, t, rows_per_line=True)
    _check(path, len(t) >= 2 + n, f"expected {n} column costs, the file ends early (truncated?)")
    costs = t[2 : 2 + n].astype(np.float64)
    pos = 2 + n
    rows, cols = [], []
    for i in range(m):
        _check(path, pos < len(t), f"row {i + 1} of {m} is missing (truncated?)")
        k = int(t[pos])
        _check(path, k >= 0 and pos + 1 + k <= len(t), f"row {i + 1}: {k} entries announced, the file ends early")
        idx = t[pos + 1 : pos + 1 + k]
        _check(path, k == 0 or (idx.min() >= 1 and idx.max() <= n), f"row {i + 1}: column index outside 1..{n}")
        rows.append(np.full(k, i))
        cols.append(idx - 1)
        pos += 1 + k
    _check(path, pos == len(t), f"{len(t) - pos} tokens left over after the last row")
    return m, n, costs, np.concatenate(rows), np.concatenate(cols)


def _parse_rail(path: Path, t: np.ndarray):
    _check(path, len(t) >= 2, "expected 'm n' on the first line")
    m, n = int(t[0]), int(t[1])
    _check_header(path, m, n, t, rows_per_line=False)
    costs = np.empty(n)
    rows, cols = [], []
    pos = 2
    for j in range(n):
        _check(path, pos + 1 < len(t), f"column {j + 1} of {n} is missing (truncated?)")
        costs[j] = t[pos]
        k = int(t[pos + 1])
        _check(path, k >= 0 and pos + 2 + k <= len(t), f"column {j + 1}: {k} rows announced, the file ends early")
        idx = t[pos + 2 : pos + 2 + k]
        _check(path, k == 0 or (idx.min() >= 1 and idx.max() <= m), f"column {j + 1}: row index outside 1..{m}")
        rows.append(idx - 1)
        cols.append(np.full(k, j))
        pos += 2 + k
    _check(path, pos == len(t), f"{len(t) - pos} tokens left over after the last column")
    return m, n, costs, np.concatenate(rows), np.concatenate(cols)


def _parse_gecco(path: Path, t: np.ndarray):
    """GECCO-2020 OCP / USCP competition: 'm n' (samples, candidates), then for each sample
    the number of candidates covering it and their 1-based indices; an OR-Library cost
    block after the header is accepted too (unicost files)."""
    _check(path, len(t) >= 2, "expected 'm n' on the first line")
    m, n = int(t[0]), int(t[1])
    _check_header(path, m, n, t, rows_per_line=True)

    def rows_from(pos: int):
        rows, cols = [], []
        for i in range(m):
            if pos >= len(t):
                return None
            k = int(t[pos])
            if k < 0 or pos + 1 + k > len(t):
                return None
            idx = t[pos + 1 : pos + 1 + k]
            if k and (idx.min() < 1 or idx.max() > n):
                return None
            rows.append(np.full(k, i))
            cols.append(idx - 1)
            pos += 1 + k
        return (np.concatenate(rows), np.concatenate(cols)) if pos == len(t) else None

    got = rows_from(2)
    costs = np.ones(n)
    if got is None and len(t) >= 2 + n:
        got = rows_from(2 + n)
        costs = t[2 : 2 + n].astype(np.float64)
    _check(path, got is not None, "does not parse as m n followed by one 'k c1 .. ck' line per sample")
    return m, n, costs, got[0], got[1]


def read_set_cover(
    path: str | os.PathLike, fmt: str | None = None, unicost: bool = False, name: str | None = None
) -> Instance:
    """Read a set-cover file as an Instance (points = rows, poses = columns with a cost)."""
    path = Path(path)
    fmt = fmt or detect_format(path)
    if fmt not in FORMATS:
        raise InputError(f"unknown set-cover format {fmt!r}; expected one of {', '.join(FORMATS)}")
    t = _tokens(path)
    m, n, costs, r, c = {"orlib": _parse_orlib, "rail": _parse_rail, "gecco": _parse_gecco}[fmt](path, t)
    if np.any(costs < 0):
        raise InputError(f"{path}: negative column costs")
    if unicost:
        costs = np.ones(n)
    A = sp.csc_matrix((np.ones(len(r), bool), (r, c)), shape=(m, n))
    meta = {
        "profile": "set-cover",
        "variant": fmt,
        "source": {
            "kind": "set-cover",
            "file": str(path),
            "sha256": sha256_of(path),
            "format": fmt,
            "unicost": unicost,
        },
    }
    return Instance.from_matrix(
        A, costs=costs, name=name or path.name.split(".")[0] + ("-unicost" if unicost else ""), meta=meta
    )


def write_orlib(instance: Instance, path: str | os.PathLike, costs: np.ndarray | None = None) -> Path:
    """Write the instance's visibility as an OR-Library row-major set-cover file (atomically).
    costs: per pose (default: the poses' ``cost`` column, else 1); non-integer costs are refused."""
    if costs is None:
        costs = (
            instance.poses.column("cost").to_numpy()
            if "cost" in instance.poses.column_names
            else np.ones(instance.n_poses)
        )
    costs = np.asarray(costs, dtype=np.float64)
    if not np.allclose(costs, np.round(costs)):
        raise InputError("OR-Library files hold integer costs; round or scale the costs first")
    R = instance.by_point
    lines = [f"{instance.n_points} {instance.n_poses}"]
    cs = [str(round(v)) for v in costs]
    lines += [" ".join(cs[i : i + 12]) for i in range(0, len(cs), 12)]
    for j in range(instance.n_points):
        idx = R.indices[R.indptr[j] : R.indptr[j + 1]] + 1
        lines.append(str(len(idx)))
        s = [str(v) for v in idx]
        lines += [" ".join(s[i : i + 12]) for i in range(0, len(s), 12)]
    return atomic_write_text(path, "\n".join(lines) + "\n")
