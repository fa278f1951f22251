"""What produced a number: package versions, the git revision of the checkout, and the
provenance block every Result carries."""

from __future__ import annotations

import functools
import platform
import subprocess
from importlib import metadata

from cpo.core.paths import checkout_root

RELEASE = "0.3.0"  # the package's version; ``cpo.__version__`` adds the git revision of a checkout

_VERSIONED = (
    "numpy",
    "scipy",
    "numba",
    "pandas",
    "pyarrow",
    "trimesh",
    "open3d-cpu",
    "open3d",
    "embreex",
    "pyomo",
    "highspy",
    "pyscipopt",
    "pulp",
    "cvxpy",
)


def version() -> str:
    """cpo's version: the release, with the git revision as a PEP 440 local part when cpo
    runs from a checkout (``0.3.0+g1a2b3c4``, ``0.3.0+g1a2b3c4.dirty`` with local changes)."""
    rev = git_revision()
    if not rev:
        return RELEASE
    sha, _, dirty = rev.partition("-")
    return f"{RELEASE}+g{sha}" + (".dirty" if dirty else "")


@functools.cache
def package_versions() -> dict[str, str]:
    """cpo's, Python's and the main packages' versions."""
    out = {"cpo": version(), "python": platform.python_version()}
    for name in _VERSIONED:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            continue
    return out


@functools.cache
def git_revision() -> str | None:
    """The short git revision of the checkout cpo runs from ("-dirty" with local changes),
    None outside a checkout."""

    root = checkout_root()
    if root is None or not (root / ".git").exists():
        return None
    try:
        out = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"], cwd=root, capture_output=True, text=True, timeout=10
        )
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"],
            cwd=root,
            capture_output=True,
            text=True,
            timeout=10,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    rev = out.stdout.strip() or None
    return f"{rev}-dirty" if rev and dirty.stdout.strip() else rev


def result_provenance(instance) -> dict:
    """The provenance block of a Result on ``instance``."""
    return instance.provenance() | {"cpo_version": version(), "git_revision": git_revision()}
