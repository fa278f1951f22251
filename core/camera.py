"""A camera in an instance's frame: where it is, where it looks, and where it came from.

A camera is either one of the instance's candidate poses (``pose_id`` set) or a camera the
instance does not list: a cluster-centre camera of the thesis's multiresolution method, a
continuous orientation, a camera placed by hand in the designer. Either way its coverage is
always computed from this geometry with the instance's own rule
(:mod:`cpo.generators.rules`), never taken on trust.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cpo.core.errors import InputError

Vec = tuple[float, float, float]


def _vec(v, name: str) -> Vec:
    try:
        if isinstance(v, (str, bytes)) or any(isinstance(x, (bool, str, bytes)) for x in v):
            raise TypeError
        a = np.asarray(v, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError, OverflowError):
        a = np.zeros(0)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise InputError(f"camera {name}: expected three finite numbers, got {_short(v)}")
    return (float(a[0]), float(a[1]), float(a[2]))


def _index(v, name: str, lowest: int = 0) -> int:
    """An integer index >= ``lowest`` (an integral float such as 3.0 is accepted; 2.5, "abc"
    and True are not)."""
    ok = isinstance(v, (int, np.integer)) and not isinstance(v, (bool, np.bool_))
    if not ok and isinstance(v, (float, np.floating)) and math.isfinite(v) and float(v).is_integer():
        v, ok = int(v), True
    if not ok or int(v) < lowest:
        what = "a non-negative integer" if lowest == 0 else f"an integer >= {lowest}"
        raise InputError(f"camera {name}: expected {what}, got {_short(v)}")
    return int(v)


def _short(v, most: int = 80) -> str:
    text = repr(v)
    return text if len(text) <= most else text[: most - 3] + "..."


@dataclass(frozen=True)
class Camera:
    """position: camera centre; view: viewing direction (None for both: an instance without
    geometry, such as an OR-Library file, where a camera is its pose id; the thesis profile keeps the
    un-normalized primary direction, whose length scales the viewing pyramid: ``fov_scale``);
    up, right: image axes (None: derived by the rule from the world's up axis); pose_id,
    position_id, orientation: the instance pose, mount and orientation index it is, if any;
    source: where it came from ("instance", "mr level-2 cluster centre", "continuous",
    "design", ...); where the profile has angles (physical): yaw_deg, the view's azimuth in
    the world (degrees in [0, 360), as the instance's ``yaw_deg`` column), yaw_offset_deg,
    the same measured from the mount's outward heading (the angle the mount's box limits),
    and pitch_deg, the angle below the horizon."""

    position: Vec | None
    view: Vec | None
    up: Vec | None = None
    right: Vec | None = None
    pose_id: int | None = None
    position_id: int | None = None
    orientation: int | None = None
    source: str = "instance"
    yaw_deg: float | None = None
    pitch_deg: float | None = None
    yaw_offset_deg: float | None = None

    def __post_init__(self):
        if (self.position is None) != (self.view is None):
            raise InputError("camera: give both a position and a view, or neither (a pose of a geometry-less instance)")
        if self.position is None and self.pose_id is None:
            raise InputError("camera: a camera without geometry must name its pose (pose_id)")
        if self.position is not None:
            object.__setattr__(self, "position", _vec(self.position, "position"))
            object.__setattr__(self, "view", _vec(self.view, "view"))
            if not math.hypot(*self.view) > 0:
                raise InputError("camera view: the viewing direction must not be zero")
        for name in ("up", "right"):
            v = getattr(self, name)
            if v is not None:
                object.__setattr__(self, name, _vec(v, name))
        for name in ("pose_id", "position_id", "orientation"):
            v = getattr(self, name)
            if v is not None:  # orientation -1: a pose that is no grid orientation (a refined one)
                object.__setattr__(self, name, _index(v, name, -1 if name == "orientation" else 0))
        if not isinstance(self.source, str):
            raise InputError(f"camera source: expected text, got {_short(self.source)}")
        for name in ("yaw_deg", "pitch_deg", "yaw_offset_deg"):
            v = getattr(self, name)
            if v is not None:
                if isinstance(v, bool) or not isinstance(v, (int, float, np.number)) or not math.isfinite(v):
                    raise InputError(f"camera {name}: expected a finite number of degrees, got {_short(v)}")
                object.__setattr__(self, name, float(v))

    @property
    def fov_scale(self) -> float | None:
        """Length of the view vector (1 for unit directions; the thesis's pyramids scale with it)."""
        return None if self.view is None else math.hypot(*self.view)

    def to_dict(self) -> dict:
        d = {
            "pose_id": self.pose_id,
            "position_id": self.position_id,
            "orientation": self.orientation,
            "source": self.source,
            "position": None if self.position is None else list(self.position),
            "view": None if self.view is None else list(self.view),
            "up": None if self.up is None else list(self.up),
            "right": None if self.right is None else list(self.right),
            "fov_scale": None if self.view is None else round(self.fov_scale, 9),
        }
        if self.yaw_deg is not None:
            d["yaw_deg"] = self.yaw_deg
        if self.pitch_deg is not None:
            d["pitch_deg"] = self.pitch_deg
        if self.yaw_offset_deg is not None:
            d["yaw_offset_deg"] = self.yaw_offset_deg
        return d

    @classmethod
    def from_dict(cls, d: dict) -> Camera:
        if not isinstance(d, dict):
            raise InputError(f"camera record: expected a table with position and view, got {_short(d)}")
        try:
            return cls(
                position=d.get("position"),
                view=d.get("view"),
                up=d.get("up"),
                right=d.get("right"),
                pose_id=d.get("pose_id"),
                position_id=d.get("position_id"),
                orientation=d.get("orientation"),
                source=d.get("source", "instance"),
                yaw_deg=d.get("yaw_deg"),
                pitch_deg=d.get("pitch_deg"),
                yaw_offset_deg=d.get("yaw_offset_deg"),
            )
        except (KeyError, TypeError, AttributeError, ValueError) as e:
            raise InputError(f"camera record: expected position and view, got {_short(d)} ({e})") from None


def camera_arrays(cameras) -> dict[str, np.ndarray]:
    """(C, 3) arrays of the cameras' positions, views, ups and rights (NaN rows where a
    camera has no up or right)."""
    cams = list(cameras)
    nan = (math.nan, math.nan, math.nan)
    if any(c.position is None for c in cams):
        raise InputError("these cameras have no geometry (poses of an instance without geometry)")
    return {
        "position": np.array([c.position for c in cams], dtype=np.float64).reshape(-1, 3),
        "view": np.array([c.view for c in cams], dtype=np.float64).reshape(-1, 3),
        "up": np.array([c.up or nan for c in cams], dtype=np.float64).reshape(-1, 3),
        "right": np.array([c.right or nan for c in cams], dtype=np.float64).reshape(-1, 3),
    }
