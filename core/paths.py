"""Where cpo reads and writes: data, cache, instances and results.

CPO_DATA_DIR     folder(s) with the thesis data (voxels/, meshes/), searched first
CPO_CACHE_DIR    cache root (default ~/.cache/cpo); downloads go to <cache>/data
CPO_INSTANCE_DIR where generated instances go (default <cache>/instances, outside any
                 source tree: the folders are a cache, rebuilt from their sources)
CPO_RESULTS_DIR  where results go (default ./results under the current directory)
CPO_DATA_URL     base URL to download data from instead of the public GitHub origin
CPO_MAX_MEMORY   memory budget of a build (default 60 % of RAM; see cpo.core.memory)
"""

from __future__ import annotations

import os
import re
from pathlib import Path

from cpo.core.errors import InputError

NAME_MAX = 100  # characters of a name cpo makes a file or folder of
_NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.-]*")


def checked_name(name, what: str) -> str:
    """``name`` itself when it can be one file or folder name as it is: 1 to NAME_MAX
    letters, digits, "_", "." and "-", not starting with "." or "-" (so never "..", a
    path, or a name a file system refuses); else an InputError naming ``what``."""
    if not isinstance(name, str) or not _NAME.fullmatch(name) or len(name) > NAME_MAX:
        shown = repr(name) if not isinstance(name, str) or len(name) <= 60 else repr(name[:57] + "...")
        raise InputError(
            f"{what}: expected one file name of 1 to {NAME_MAX} letters, digits, '_', '.' and '-' "
            f"(no folders, not starting with '.'), got {shown}"
        )
    return name


def sanitize(name: str) -> str:
    """``name`` made one safe file name: runs of other characters become "-" (an InputError
    when nothing is left, or when it is longer than NAME_MAX)."""
    s = re.sub(r"[^A-Za-z0-9_.-]+", "-", name).strip("-.")
    if not s:
        raise InputError(f"cannot make a file name from {name!r}")
    if len(s) > NAME_MAX:
        raise InputError(f"a name of at most {NAME_MAX} characters is expected, got {len(s)} ({s[:40]}...)")
    return s


def safe_name(name: str | None, default: str) -> str:
    """``name`` as one safe path component (:func:`sanitize`), ``default`` when nothing of it
    is left: a name read from a file never climbs out of the folder it is put in."""
    try:
        return sanitize(name or default)
    except InputError:
        return default


def inside(path: str | os.PathLike, root: str | os.PathLike, what: str) -> Path:
    """``path`` when it stays inside folder ``root`` once links are followed; else an
    InputError: a link that leads out of cpo's own folders is refused, never written through."""
    path, root = Path(path), Path(root)
    real, real_root = path.resolve(), root.resolve()
    if real != real_root and real_root not in real.parents:
        raise InputError(
            f"{what} {path}: a link to {real}, outside {root}; cpo does not write through links that leave "
            "its folders (remove the link, or give the place with --out)"
        )
    return path


def checkout_root() -> Path | None:
    """The source checkout cpo runs from, if any (the folder holding pyproject.toml)."""
    root = Path(__file__).resolve().parent.parent
    return root if (root / "pyproject.toml").is_file() and (root / "generators").is_dir() else None


def cache_dir() -> Path:
    env = os.environ.get("CPO_CACHE_DIR")
    return Path(env).expanduser() if env else Path.home() / ".cache" / "cpo"


def data_search_path() -> list[Path]:
    """Folders searched for data files, in order."""
    out: list[Path] = []
    env = os.environ.get("CPO_DATA_DIR")
    if env:
        for p in env.split(os.pathsep):
            if p and Path(p).expanduser().exists() and not Path(p).expanduser().is_dir():
                raise InputError(f"CPO_DATA_DIR: {p} is not a folder; expected folders holding voxels/ and meshes/")
        out += [Path(p).expanduser() for p in env.split(os.pathsep) if p]
    out.append(cache_dir() / "data")
    root = checkout_root()
    if root is not None:
        out += [root.parent / "shared" / "thesis-data", root.parent / "shared" / "benchmarks"]
    return out


def instance_dir() -> Path:
    env = os.environ.get("CPO_INSTANCE_DIR")
    if env:
        return Path(env).expanduser()
    return cache_dir() / "instances"


def results_dir() -> Path:
    env = os.environ.get("CPO_RESULTS_DIR")
    if env:
        return Path(env).expanduser()
    return Path.cwd() / "results"
