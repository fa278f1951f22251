"""The supervoxel baselines of the Pub3 benchmark: VCCS from the Point Cloud Library (the
``cpo-vccs`` program, built from ``analysis/native/vccs.cpp`` by ``make setup`` when
Debian's ``libpcl-dev`` is installed) and SLIC-3D on positions (cpo's own, the ``slic3d``
variant of :func:`cpo.generators.supervoxels.supervoxels`). SSP and VCCS-kNN have no
packaged implementation and are not run.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cpo.core.errors import InputError, SolverError

VCCS_ENV = "CPO_VCCS"
VCCS_PROGRAM = "cpo-vccs"
# PCL's own defaults (pcl::SupervoxelClustering): colour 0.1, spatial 0.4, normal 1.0; the
# voxel resolution is the PCL tutorial's 0.008 m
VCCS_VOXEL_M = 0.008
VCCS_IMPORTANCE = (0.1, 0.4, 1.0)


@dataclass(frozen=True)
class VccsRun:
    """labels: (N,) supervoxel per point, -1 where VCCS left the point out; seconds: PCL's
    segmentation alone (the program's own clock, without file transfer)."""

    labels: np.ndarray
    seconds: float

    @property
    def n_clusters(self) -> int:
        return len(np.unique(self.labels[self.labels >= 0]))


def vccs_program() -> Path | None:
    """The ``cpo-vccs`` executable: $CPO_VCCS, then beside this Python (the venv's bin), then
    the PATH; None when not built."""
    env = os.environ.get(VCCS_ENV)
    if env:
        return Path(env) if Path(env).is_file() else None
    here = Path(sys.executable).parent / VCCS_PROGRAM
    if here.is_file():
        return here
    found = shutil.which(VCCS_PROGRAM)
    return Path(found) if found else None


def vccs(
    points: np.ndarray,
    colors: np.ndarray,
    seed_resolution: float,
    *,
    voxel_resolution: float = VCCS_VOXEL_M,
    importance: tuple[float, float, float] = VCCS_IMPORTANCE,
    single_camera: bool = True,
    timeout_s: float = 600.0,
) -> VccsRun:
    """VCCS supervoxels of points (N, 3) with colours (N, 3, 0..255) at a seed resolution in
    the cloud's units; single_camera: PCL's transform for a single view from the origin."""
    prog = vccs_program()
    if prog is None:
        raise SolverError(
            "VCCS needs the cpo-vccs program: install Debian's libpcl-dev and run make setup "
            f"(it builds analysis/native/vccs.cpp into .venv/bin), or set {VCCS_ENV} to the program"
        )
    pts = np.asarray(points, np.float32).reshape(-1, 3)
    col = np.asarray(colors, np.float32).reshape(-1, 3)
    if len(col) != len(pts):
        raise InputError(f"expected one colour per point ({len(pts)}), got {len(col)}")
    if not (seed_resolution > 0 and voxel_resolution > 0):
        raise InputError(f"resolutions must be > 0, got seed {seed_resolution}, voxel {voxel_resolution}")
    with tempfile.TemporaryDirectory(prefix="cpo-vccs-") as tmp:
        src, dst = Path(tmp) / "in.bin", Path(tmp) / "out.bin"
        with open(src, "wb") as f:
            f.write(np.uint64(len(pts)).tobytes())
            f.write(np.ascontiguousarray(np.concatenate([pts, col], axis=1), np.float32).tobytes())
        args = [str(prog), str(src), str(dst), repr(float(voxel_resolution)), repr(float(seed_resolution))]
        args += [repr(float(x)) for x in importance] + ["1" if single_camera else "0"]
        try:
            run = subprocess.run(args, capture_output=True, text=True, timeout=timeout_s, check=False)
        except subprocess.TimeoutExpired as e:
            raise SolverError(f"cpo-vccs ran past {timeout_s:g} s") from e
        if run.returncode != 0:
            raise SolverError(f"cpo-vccs failed (exit {run.returncode}): {run.stderr.strip()[-400:]}")
        labels = np.fromfile(dst, dtype=np.int32).astype(np.int64)
    if len(labels) != len(pts):
        raise SolverError(f"cpo-vccs returned {len(labels)} labels for {len(pts)} points")
    words = run.stdout.split()
    seconds = float(words[words.index("seconds") + 1]) if "seconds" in words else float("nan")
    return VccsRun(labels, seconds)
