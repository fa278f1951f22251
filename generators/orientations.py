"""Camera orientations: camera frames, the thesis's rotation cross, Pub1's nine views and
the physical profile's yaw/pitch grid. Pure numpy, vectorized over positions."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cpo.core.errors import InputError

Y_UP = np.array([0.0, 1.0, 0.0])
Z_UP = np.array([0.0, 0.0, 1.0])


def normalize(v: np.ndarray) -> np.ndarray:
    """Rows of ``v`` (..., 3) scaled to unit length; zero rows stay zero (OpenCL semantics)."""
    v = np.asarray(v, dtype=np.float64)
    n = np.sqrt(np.sum(v * v, axis=-1, keepdims=True))
    return np.divide(v, n, out=np.zeros_like(v), where=n > 0)


def camera_frame(d: np.ndarray, world_up: np.ndarray = Y_UP) -> tuple[np.ndarray, np.ndarray]:
    """Right and up vectors of view directions ``d`` (..., 3): right = normalize(d x up_w),
    up = normalize(right x d). Both are zero where ``d`` is zero or parallel to ``world_up``."""
    right = normalize(np.cross(d, world_up))
    up = normalize(np.cross(right, d))
    return right, up


def rodrigues(v: np.ndarray, axis: np.ndarray, angle: float | np.ndarray) -> np.ndarray:
    """Right-handed rotation of ``v`` (..., 3) about unit ``axis`` (..., 3) by ``angle`` radians.

    A zero axis leaves ``v * cos(angle)``, as the original OpenCL code did."""
    c = np.cos(angle)
    s = np.sin(angle)
    c = np.asarray(c)[..., None] if np.ndim(c) else c
    s = np.asarray(s)[..., None] if np.ndim(s) else s
    kv = np.sum(axis * v, axis=-1, keepdims=True)
    return v * c + np.cross(axis, v) * s + axis * kv * (1.0 - c)


def thesis_step_values(steps: int = 24) -> np.ndarray:
    """The signed rotation steps in the thesis's order: -steps..-1, 1..steps."""
    return np.concatenate([np.arange(-steps, 0), np.arange(1, steps + 1)])


def thesis_directions(d0: np.ndarray, step_deg: float = 5.0, steps: int = 24) -> np.ndarray:
    """The thesis's "+" cross of orientations (spec section 4).

    d0: (N, 3) primary directions (un-normalized normals).
    Returns (K, N, 3) with K = 1 + 4 * steps: k = 0 is d0; for j, s in
    enumerate(thesis_step_values(steps)), k = 2j + 1 is d0 rotated about its primary up
    axis by s * step_deg (yaw) and k = 2j + 2 about its primary right axis (pitch).
    Lengths are preserved (directions stay un-normalized).
    """
    d0 = np.asarray(d0, dtype=np.float64)
    right0, up0 = camera_frame(d0)
    out = np.empty((1 + 4 * steps, len(d0), 3))
    out[0] = d0
    for j, s in enumerate(thesis_step_values(steps)):
        angle = np.deg2rad(s * step_deg)
        out[2 * j + 1] = rodrigues(d0, up0, angle)
        out[2 * j + 2] = rodrigues(d0, right0, angle)
    return out


def thesis_pick(d0: np.ndarray, k: np.ndarray, step_deg: float = 5.0, steps: int = 24) -> np.ndarray:
    """The view vectors of orientations ``k`` (n,) at primary directions ``d0`` (n, 3):
    row i equals ``thesis_directions(d0)[k[i], i]``."""
    d0 = np.asarray(d0, dtype=np.float64)
    k = np.asarray(k, dtype=np.int64)
    right0, up0 = camera_frame(d0)
    if np.any((k < 0) | (k > 4 * steps)):
        raise ValueError(f"orientation index must lie in 0..{4 * steps}")
    vals = np.concatenate([[0], thesis_step_values(steps)])
    j = np.where(k == 0, 0, (k - 1) // 2 + 1)
    angle = np.deg2rad(vals[j] * step_deg)
    axis = np.where((k % 2 == 1)[:, None], up0, right0)
    out = rodrigues(d0, axis, angle)
    out[k == 0] = d0[k == 0]
    return out


MAX_ORIENTATIONS = 100_000  # per mount


def check_thesis_steps(step_deg: float, steps: int) -> None:
    """Refuse a rotation cross whose ``steps`` turn past a full circle (the thesis: 24 steps
    of 5 deg, +-120 deg) or that makes more than MAX_ORIENTATIONS directions."""
    if steps < 0 or steps * step_deg > 360.0 + 1e-9 or 1 + 4 * steps > MAX_ORIENTATIONS:
        raise InputError(
            f"rotation steps: expected 0..{min(int(360.0 / step_deg + 1e-9), (MAX_ORIENTATIONS - 1) // 4)} steps of "
            f"{step_deg:g} deg (at most a full turn each way; the thesis: 24 of 5 deg), got {steps}"
        )


class ThesisCross:
    """The thesis's rotation cross as an orientation set (see :func:`thesis_directions`)."""

    def __init__(self, step_deg: float = 5.0, steps: int = 24):
        check_thesis_steps(float(step_deg), int(steps))
        self.step_deg = float(step_deg)
        self.steps = int(steps)
        self.count = 1 + 4 * self.steps

    def all(self, d0: np.ndarray) -> np.ndarray:
        return thesis_directions(d0, self.step_deg, self.steps)

    def pick(self, d0: np.ndarray, k: np.ndarray) -> np.ndarray:
        return thesis_pick(d0, k, self.step_deg, self.steps)

    def describe(self) -> dict:
        return {"kind": "thesis-cross", "step_deg": self.step_deg, "steps": self.steps}

    # the cross as two turns in degrees (what a person sets): axis 0 yaw, axis 1 pitch
    turn_axes = ("yaw (about the camera's up axis)", "pitch (about its right axis)")

    @property
    def angle_step_deg(self) -> float:
        return self.step_deg

    @property
    def max_step(self) -> int:
        return self.steps

    def turn_of(self, k: int) -> tuple[int, int]:
        """Orientation ``k`` as (axis, signed number of steps); k = 0 is (0, 0)."""
        k = int(k)
        if not 0 <= k < self.count:
            raise InputError(f"orientation: expected an index 0..{self.count - 1}, got {k}")
        if k == 0:
            return 0, 0
        return (k - 1) % 2, int(thesis_step_values(self.steps)[(k - 1) // 2])

    def index_of(self, axis: int, step: int) -> int:
        """The orientation index of ``step`` signed steps about ``axis`` (0 yaw, 1 pitch)."""
        step = int(step)
        if axis not in (0, 1) or abs(step) > self.steps:
            raise InputError(
                f"orientation: expected axis 0 or 1 and -{self.steps}..{self.steps} steps, got {axis}, {step}"
            )
        if step == 0:
            return 0
        j = step + self.steps if step < 0 else step + self.steps - 1
        return 2 * j + 1 + axis


class Pub1CodeNine:
    """Pub1's nine orientations exactly as its code built them (spec section 13.3).

    The unit normal n, then n rotated by v * beta for v = -2, -1, 1, 2 about ``axis1``, then
    about ``axis2``, with beta = (90 - alpha) / 2 (25.75 degrees for alpha = 38.5). The axes
    are global: x >= y and x >= z (signed components): axis1 = y, axis2 = z; x >= y, x < z:
    x, y; x < y, y >= z: x, z; else x, y. So a normal facing -x or -z is rotated about
    itself (four identical copies), as in the code. The rotation is Qt's row vector times
    the matrix (v' = v M, i.e. by -angle), everything in float32. Returns (9, N, 3)."""

    count = 9

    def __init__(self, fov_half_deg: float = 38.5):
        self.fov_half_deg = float(fov_half_deg)

    def _angles(self) -> np.ndarray:
        f32 = np.float32
        alpha = f32(self.fov_half_deg) * f32(math.pi / 180)
        beta = (f32(90) - alpha * f32(180 / math.pi)) / f32(2)
        return np.array([f32(v) * beta * f32(math.pi / 180) for v in (-2, -1, 1, 2)], np.float32)

    @staticmethod
    def _rotate(v: np.ndarray, axis: np.ndarray, angle: np.float32) -> np.ndarray:
        c, s = np.cos(angle, dtype=np.float32), np.sin(angle, dtype=np.float32)
        x, y, z = v[:, 0], v[:, 1], v[:, 2]
        # v M for the code's matrices (rows): about x [[1,0,0],[0,c,-s],[0,s,c]],
        # about y [[c,0,s],[0,1,0],[-s,0,c]], about z [[c,-s,0],[s,c,0],[0,0,1]]
        rx = np.stack([x, y * c + z * s, y * -s + z * c], axis=1)
        ry = np.stack([x * c + z * -s, y, x * s + z * c], axis=1)
        rz = np.stack([x * c + y * s, x * -s + y * c, z], axis=1)
        out = np.where((axis == 1)[:, None], rx, np.where((axis == 2)[:, None], ry, rz))
        return out.astype(np.float32)

    @staticmethod
    def axes(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(axis1, axis2) per row: 1 = x, 2 = y, 3 = z, by the code's signed comparisons."""
        x, y, z = n[:, 0], n[:, 1], n[:, 2]
        a1 = np.where(x >= y, np.where(x >= z, 2, 1), 1)
        a2 = np.where(x >= y, np.where(x >= z, 3, 2), np.where(y >= z, 3, 2))
        return a1, a2

    def all(self, d0: np.ndarray) -> np.ndarray:
        n = np.asarray(d0, dtype=np.float32).reshape(-1, 3)
        a1, a2 = self.axes(n)
        angles = self._angles()
        out = [n] + [self._rotate(n, a1, t) for t in angles] + [self._rotate(n, a2, t) for t in angles]
        return np.stack(out).astype(np.float64)

    def pick(self, d0: np.ndarray, k: np.ndarray) -> np.ndarray:
        return self.all(d0)[np.asarray(k), np.arange(len(d0))]

    def describe(self) -> dict:
        return {"kind": "pub1-code-nine", "fov_half_deg": self.fov_half_deg}

    # the nine as two turns in degrees: multiples -2, -1, 1, 2 of beta about the code's axes
    turn_axes = ("the code's first axis", "the code's second axis")
    max_step = 2
    _STEPS = (-2, -1, 1, 2)

    @property
    def angle_step_deg(self) -> float:
        return (90.0 - self.fov_half_deg) / 2.0

    def turn_of(self, k: int) -> tuple[int, int]:
        """Orientation ``k`` as (axis, signed multiple of beta); k = 0 is (0, 0)."""
        k = int(k)
        if not 0 <= k < self.count:
            raise InputError(f"orientation: expected an index 0..{self.count - 1}, got {k}")
        return (0, 0) if k == 0 else ((k - 1) // 4, self._STEPS[(k - 1) % 4])

    def index_of(self, axis: int, step: int) -> int:
        step = int(step)
        if axis not in (0, 1) or abs(step) > 2:
            raise InputError(f"orientation: expected axis 0 or 1 and -2..2 steps, got {axis}, {step}")
        return 0 if step == 0 else 1 + 4 * axis + self._STEPS.index(step)


def orientation_set(description: dict):
    """The orientation set an instance's metadata describes (``describe()`` of either class)."""
    kind = description.get("kind")
    if kind == "thesis-cross":
        return ThesisCross(float(description["step_deg"]), int(description["steps"]))
    if kind == "pub1-code-nine":
        return Pub1CodeNine(float(description["fov_half_deg"]))
    raise InputError(f"unknown orientation set {description!r}")


def yaw_pitch_grid(
    yaw_range_deg: float, yaw_step_deg: float, pitch_min_deg: float, pitch_max_deg: float, pitch_step_deg: float
) -> tuple[np.ndarray, np.ndarray]:
    """All (yaw offset, pitch) pairs of a regular grid, yaw outer.

    Returns two (K,) arrays in degrees; yaw offsets span [-yaw_range, +yaw_range] (a full
    circle without duplicate when yaw_range >= 180), pitch is the angle below the horizon.
    """
    if yaw_step_deg <= 0 or pitch_step_deg <= 0:
        raise ValueError("yaw and pitch steps must be positive")
    if yaw_range_deg >= 180:
        yaws = np.arange(0.0, 360.0 - 1e-9, yaw_step_deg) - 180.0
    else:
        n = int(np.floor(yaw_range_deg / yaw_step_deg + 1e-9))
        yaws = np.arange(-n, n + 1) * yaw_step_deg
    npitch = int(np.floor((pitch_max_deg - pitch_min_deg) / pitch_step_deg + 1e-9))
    pitches = pitch_min_deg + np.arange(npitch + 1) * pitch_step_deg
    yy, pp = np.meshgrid(yaws, pitches, indexing="ij")
    return yy.ravel(), pp.ravel()


def view_from_yaw_pitch(heading_rad: np.ndarray, pitch_rad: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Unit view, right and up vectors (z-up world) of cameras with a heading (azimuth from +x
    towards +y) and a pitch below the horizon; roll is zero. Arrays broadcast; (..., 3) out."""
    ch, sh = np.cos(heading_rad), np.sin(heading_rad)
    cp, sp = np.cos(pitch_rad), np.sin(pitch_rad)
    view = np.stack(np.broadcast_arrays(cp * ch, cp * sh, -sp), axis=-1)
    right = np.stack(np.broadcast_arrays(sh, -ch, np.zeros_like(ch * cp)), axis=-1)
    up = np.cross(right, view)
    return view, right, up


@dataclass(frozen=True)
class OrientationSpec:
    """Yaw offsets from the mount's heading in [-yaw_range_deg, yaw_range_deg] every
    yaw_step_deg (a full circle when yaw_range_deg >= 180), pitch below the horizon from
    pitch_min_deg to pitch_max_deg every pitch_step_deg; views more than
    max_view_to_normal_deg away from the mount normal are dropped."""

    yaw_range_deg: float = 60.0
    yaw_step_deg: float = 15.0
    pitch_min_deg: float = 10.0
    pitch_max_deg: float = 70.0
    pitch_step_deg: float = 15.0
    max_view_to_normal_deg: float = 85.0

    def __post_init__(self):
        if not (self.yaw_step_deg > 0 and self.pitch_step_deg > 0 and self.yaw_range_deg >= 0):
            raise InputError("yaw/pitch steps must be positive and the yaw range >= 0")
        if not (-90 <= self.pitch_min_deg <= self.pitch_max_deg <= 90):
            raise InputError(
                f"pitch range must satisfy -90 <= min <= max <= 90, got {self.pitch_min_deg}, {self.pitch_max_deg}"
            )
        if not (0 < self.max_view_to_normal_deg <= 180):
            raise InputError(f"max_view_to_normal_deg must be in (0, 180], got {self.max_view_to_normal_deg}")
        if self.count() > MAX_ORIENTATIONS:
            raise InputError(
                f"yaw every {self.yaw_step_deg:g} deg over +-{self.yaw_range_deg:g} and pitch every "
                f"{self.pitch_step_deg:g} deg over {self.pitch_min_deg:g}..{self.pitch_max_deg:g} make "
                f"{self.count():,} orientations per mount; at most {MAX_ORIENTATIONS:,} (a 1 deg grid over the "
                "whole sphere is 64,800): use larger steps"
            )

    def count(self) -> int:
        """Orientations per mount of :meth:`grid`, counted without making it."""
        if self.yaw_range_deg >= 180:
            n_yaw = math.ceil((360.0 - 1e-9) / self.yaw_step_deg)
        else:
            n_yaw = 2 * math.floor(self.yaw_range_deg / self.yaw_step_deg + 1e-9) + 1
        n_pitch = math.floor((self.pitch_max_deg - self.pitch_min_deg) / self.pitch_step_deg + 1e-9) + 1
        return int(n_yaw) * int(n_pitch)

    def grid(self) -> tuple[np.ndarray, np.ndarray]:
        return yaw_pitch_grid(
            self.yaw_range_deg, self.yaw_step_deg, self.pitch_min_deg, self.pitch_max_deg, self.pitch_step_deg
        )
