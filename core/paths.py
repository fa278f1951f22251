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
from pathlib import Path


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
