"""What a scene is (the ``scene`` profile, :mod:`cpo.generators.scene`): its mount regions,
orientation sampling, areas of interest and camera (:class:`SceneSpec`), from code or a
TOML/JSON file (:func:`load_scene`). The built-in scenes (:mod:`cpo.generators.scenes`)
and the scene builder both start from these types."""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cpo.core import schema
from cpo.core.errors import InputError
from cpo.core.params import from_dict
from cpo.core.quality import parse

from .camera_model import CameraModel
from .orientations import MAX_ORIENTATIONS

__all__ = ["AoiBox", "MountRegion", "OrientationSampling", "SceneSpec", "load_scene", "scene_from_dict"]

MOUNT_KINDS = ("patch", "segment", "surface")
SAMPLINGS = ("regular", "random")


def _vec(v, name: str, n: int = 3) -> tuple[float, ...]:
    try:
        out = tuple(float(x) for x in v)
    except (TypeError, ValueError):
        raise InputError(f"{name}: expected {n} numbers, got {v!r}") from None
    if len(out) != n or not all(math.isfinite(x) for x in out):
        raise InputError(f"{name}: expected {n} finite numbers, got {v!r}")
    return out


MAX_MOUNTS = 1_000_000  # per mount region


@dataclass(frozen=True)
class MountRegion:
    """Where cameras can be mounted.

    kind "patch": points origin + a u + b v (a, b in [0, 1]); "segment": start + t (end -
    start); "surface": the mesh faces whose centroid lies in the box lo..hi and whose normal
    is within max_angle_deg of ``normal``. sampling "regular": a grid of about
    ``spacing_m`` (patch, segment) or ``count`` evenly spread samples (surface); "random":
    ``count`` uniform samples. normal: the side the cameras are on (patch, segment; a
    surface's own face normals otherwise); offset_m: distance off the surface."""

    kind: str = "patch"
    sampling: str = "random"
    count: int = 100
    spacing_m: float | None = None
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)
    u: tuple[float, float, float] = (1.0, 0.0, 0.0)
    v: tuple[float, float, float] = (0.0, 1.0, 0.0)
    start: tuple[float, float, float] = (0.0, 0.0, 0.0)
    end: tuple[float, float, float] = (1.0, 0.0, 0.0)
    lo: tuple[float, float, float] = (-1e9, -1e9, -1e9)
    hi: tuple[float, float, float] = (1e9, 1e9, 1e9)
    normal: tuple[float, float, float] = (0.0, 0.0, -1.0)
    max_angle_deg: float = 30.0
    offset_m: float = 0.05
    name: str = ""

    def __post_init__(self):
        if self.kind not in MOUNT_KINDS:
            raise InputError(f"mount region kind must be one of {', '.join(MOUNT_KINDS)}, got {self.kind!r}")
        if self.sampling not in SAMPLINGS:
            raise InputError(f"mount sampling must be one of {', '.join(SAMPLINGS)}, got {self.sampling!r}")
        for f in ("origin", "u", "v", "start", "end", "lo", "hi", "normal"):
            object.__setattr__(self, f, _vec(getattr(self, f), f"mount region {self.name!r}: {f}"))
        regular_grid = self.sampling == "regular" and self.kind != "surface"
        if regular_grid and (self.spacing_m is None or self.spacing_m <= 0):
            raise InputError(f"mount region {self.name!r}: regular sampling needs spacing_m > 0")
        if not regular_grid and self.count < 1:
            raise InputError(f"mount region {self.name!r}: count must be >= 1, got {self.count}")
        if self.planned() > MAX_MOUNTS:
            raise InputError(
                f"mount region {self.name!r}: {self.planned():,.0f} mounts; at most {MAX_MOUNTS:,} per region "
                "(the paper's office has 40,000): a smaller count or a larger spacing_m"
            )
        if np.linalg.norm(self.normal) == 0:
            raise InputError(f"mount region {self.name!r}: the normal must not be zero")

    def planned(self) -> float:
        """About how many mounts the region samples, counted before any is made."""
        if self.sampling != "regular" or self.kind == "surface":
            return float(self.count)
        s = float(self.spacing_m)
        if self.kind == "segment":
            return np.linalg.norm(np.subtract(self.end, self.start)) / s + 1.0
        return (np.linalg.norm(self.u) / s + 1.0) * (np.linalg.norm(self.v) / s + 1.0)


@dataclass(frozen=True)
class OrientationSampling:
    """kind "grid": every yaw in yaws_deg x pitch in pitches_deg (degrees below the horizon,
    90 = straight down), plus straight down when ``nadir``; "random": ``count`` directions
    per mount, uniform over the sphere's zone with pitch in pitch_range_deg (the default
    0..90: any direction not pointing upward), yaw uniform."""

    kind: str = "random"
    yaws_deg: tuple[float, ...] = (0.0, 90.0, 180.0, 270.0)
    pitches_deg: tuple[float, ...] = (45.0,)
    nadir: bool = False
    count: int = 1
    pitch_range_deg: tuple[float, float] = (0.0, 90.0)

    def __post_init__(self):
        if self.kind not in ("grid", "random"):
            raise InputError(f"orientation sampling must be grid or random, got {self.kind!r}")
        object.__setattr__(self, "yaws_deg", tuple(float(x) for x in self.yaws_deg))
        object.__setattr__(self, "pitches_deg", tuple(float(x) for x in self.pitches_deg))
        object.__setattr__(self, "pitch_range_deg", _vec(self.pitch_range_deg, "pitch_range_deg", 2))
        lo, hi = self.pitch_range_deg
        if not (-90 <= lo <= hi <= 90):
            raise InputError(f"pitch_range_deg must satisfy -90 <= low <= high <= 90, got {self.pitch_range_deg}")
        if self.kind == "grid" and not ((self.yaws_deg and self.pitches_deg) or self.nadir):
            raise InputError("a grid of orientations needs yaws and pitches (or nadir)")
        if self.kind == "random" and self.count < 1:
            raise InputError(f"random orientations need count >= 1, got {self.count}")
        if self.per_mount > MAX_ORIENTATIONS:
            raise InputError(f"{self.per_mount:,} orientations per mount; at most {MAX_ORIENTATIONS:,}")

    @property
    def per_mount(self) -> int:
        if self.kind == "random":
            return self.count
        return len(self.yaws_deg) * len(self.pitches_deg) + int(self.nadir)


@dataclass(frozen=True)
class AoiBox:
    """A box lo..hi of the area of interest, sampled on a grid of ``spacing_m`` (cell
    centres) or at ``count`` random points; every sample weighs ``weight``."""

    lo: tuple[float, float, float] = (0.0, 0.0, 0.0)
    hi: tuple[float, float, float] = (1.0, 1.0, 1.0)
    spacing_m: float | None = 0.5
    count: int | None = None
    weight: float = 1.0
    name: str = ""

    def __post_init__(self):
        object.__setattr__(self, "lo", _vec(self.lo, f"aoi {self.name!r}: lo"))
        object.__setattr__(self, "hi", _vec(self.hi, f"aoi {self.name!r}: hi"))
        if not all(a < b for a, b in zip(self.lo, self.hi, strict=True)):
            raise InputError(f"aoi {self.name!r}: lo must be below hi on every axis, got {self.lo} .. {self.hi}")
        if (self.spacing_m is None) == (self.count is None):
            raise InputError(f"aoi {self.name!r}: give exactly one of spacing_m and count")
        if self.spacing_m is not None and not (self.spacing_m > 0 and math.isfinite(self.spacing_m)):
            raise InputError(f"aoi {self.name!r}: spacing_m must be > 0, got {self.spacing_m}")
        if self.count is not None and self.count < 1:
            raise InputError(f"aoi {self.name!r}: count must be >= 1, got {self.count}")
        if not (self.weight > 0 and math.isfinite(self.weight)):
            raise InputError(f"aoi {self.name!r}: weight must be > 0, got {self.weight}")


PAPER_VFOV_DEG = 2 * math.degrees(math.atan(0.5))  # 90 deg horizontal, a 2:1 image: tan(v / 2) = tan(45 deg) / 2


def _paper_camera() -> CameraModel:
    return CameraModel(hfov_deg=90.0, vfov_deg=PAPER_VFOV_DEG, near_m=0.1, far_m=50.0)


@dataclass(frozen=True)
class SceneSpec:
    """A scene (see the module docstring). builtin: the name of a scene cpo builds from
    primitives (``office``, ``crane``; :mod:`cpo.generators.scenes`), else ``mesh`` names
    the environment mesh file. quality: the scene's default quality (see
    :func:`cpo.core.quality.parse`); n_cameras: the default number of cameras; seed:
    every random draw (mounts, orientations, samples)."""

    name: str = "scene"
    builtin: str | None = None
    mesh: str | None = None
    camera: CameraModel = field(default_factory=_paper_camera)
    mounts: tuple[MountRegion, ...] = ()
    orientations: OrientationSampling = field(default_factory=OrientationSampling)
    aoi: tuple[AoiBox, ...] = ()
    free_space: bool = True
    evaluation_spacing_m: float | None = None
    n_cameras: int = 10
    quality: str = "at-least:1"
    occlusion: bool = True
    ray_backend: str = "auto"
    seed: int = 0
    max_pairs: int = 2_000_000_000

    def __post_init__(self):
        if (self.builtin is None) == (self.mesh is None):
            raise InputError("a scene needs exactly one of builtin (a scene cpo builds) or mesh (a mesh file)")
        if not self.mounts:
            raise InputError(f"scene {self.name!r}: give at least one mount region")
        if not self.aoi:
            raise InputError(f"scene {self.name!r}: give at least one area-of-interest box")
        if self.evaluation_spacing_m is not None and not (
            self.evaluation_spacing_m > 0 and math.isfinite(self.evaluation_spacing_m)
        ):
            raise InputError(f"evaluation_spacing_m must be > 0, got {self.evaluation_spacing_m}")
        for key in ("n_cameras", "max_pairs"):
            v = getattr(self, key)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise InputError(f"{key} must be a whole number >= 1, got {v!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise InputError(f"seed must be a whole number >= 0, got {self.seed!r}")
        for key in ("mesh", "builtin"):
            v = getattr(self, key)
            if v is not None and not isinstance(v, str):
                raise InputError(f"{key} must be text (a file name or a built-in scene's name), got {v!r}")

        parse(self.quality)


# ---------------------------------------------------------------- reading scene files


def scene_from_dict(data: dict, base: Path | None = None, where: str = "scene") -> SceneSpec:
    """A SceneSpec from a parsed scene description (``version = 1``; every key checked;
    ``mesh`` relative to ``base``)."""
    if not isinstance(data, dict):
        raise InputError(f"a scene description must be a table of keys, got {type(data).__name__}")
    d = dict(data)
    schema.check_version(d, "scene file", where)
    if d.get("mesh") is not None and not isinstance(d["mesh"], str):
        raise InputError(f'mesh must be a file name (mesh = "room.ply"), got {d["mesh"]!r}')
    if d.get("mesh") is not None and base is not None and not os.path.isabs(d["mesh"]):
        d["mesh"] = str((base / d["mesh"]).resolve())
    return from_dict(SceneSpec, d)


def load_scene(path: str | os.PathLike) -> SceneSpec:
    """A scene description file (.toml or .json); see the module docstring and README."""
    p = Path(path)
    if p.suffix.lower() not in (".toml", ".json"):
        raise InputError(f"{p}: a scene file must be .toml or .json, got {p.suffix or 'no suffix'}")
    spec = scene_from_dict(schema.read_document(p, "scene file"), p.parent, str(p))
    if spec.mesh is None:
        raise InputError(f'{p}: a scene file needs mesh = "FILE" (the environment mesh)')
    if not Path(spec.mesh).is_file():
        raise InputError(f"{p}: its mesh {spec.mesh} does not exist")
    return spec
