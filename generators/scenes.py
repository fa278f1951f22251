"""The two scenes of Bogaerts et al. 2019, rebuilt by cpo from box primitives (no assets).

* ``office``: a 16 x 10 x 3 m room (floor, ceiling and walls as 0.2 m slabs) with twelve
  desks (top and four legs), six cabinets and two pillars; 40,000 random ceiling viewpoints,
  each with one random direction not pointing upward, seeing up to 5 m (a depth camera's
  range; with an unlimited range 25 cameras see nearly every sample twice); the area of interest is the room's free
  space, optimized on a 0.4 m grid (about 7,000 samples) and evaluated on a 0.15 m grid (about
  130,000 samples); quality: seen by at least two cameras; 25 cameras.
* ``crane``: a 40 x 24 m container yard with twelve container stacks (one or two 20 ft
  containers high) under a gantry crane whose two beams, 14 m up, carry 20 mounts each; 15
  orientations per mount (7 yaws x pitches 30 and 60 deg below the horizon, and straight
  down), 600 candidates seeing up to 40 m; the area of interest: the yard up to 6 m on a 0.55 m grid (about
  31,000 samples) plus the three aisles between the container columns up to 3 m on a 0.32 m
  grid (about 16,000 denser samples); quality: a random s_1 > ... > s_6 family; 10 cameras.

Every solid is a closed box and no two overlap (they may touch), so the free-space test by
ray parity is exact.
"""

from __future__ import annotations

import numpy as np

from cpo.errors import InputError

from .camera_model import CameraModel
from .scene_spec import PAPER_VFOV_DEG, AoiBox, MountRegion, OrientationSampling, SceneSpec

BUILTINS = ("office", "crane")

_OFFICE = (16.0, 10.0, 3.0)
_CONTAINER = (6.06, 2.44, 2.59)  # a 20 ft container
_YARD = (40.0, 24.0)
_CRANE_BEAM_Z = 14.0
_CRANE_BEAMS_Y = (1.0, 23.0)
_CONTAINER_COLUMNS_X = (5.5, 14.5, 23.5, 32.5)
_CONTAINER_ROWS_Y = (5.0, 12.0, 19.0)


def _box(lo, hi):
    import trimesh

    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    return trimesh.creation.box(extents=hi - lo, transform=trimesh.transformations.translation_matrix((lo + hi) / 2))


def _room_shell(x: float, y: float, z: float, t: float = 0.2) -> list:
    """Floor, ceiling and four walls as slabs around the interior [0, x] x [0, y] x [0, z]."""
    return [
        _box((-t, -t, -t), (x + t, y + t, 0.0)),  # floor
        _box((-t, -t, z), (x + t, y + t, z + t)),  # ceiling
        _box((-t, -t, 0.0), (0.0, y + t, z)),  # walls at x = 0 and x = x (full depth)
        _box((x, -t, 0.0), (x + t, y + t, z)),
        _box((0.0, -t, 0.0), (x, 0.0, z)),  # walls at y = 0 and y = y (between the others)
        _box((0.0, y, 0.0), (x, y + t, z)),
    ]


def _desk(cx: float, cy: float, w: float = 1.6, d: float = 0.8, h: float = 0.72, top: float = 0.04) -> list:
    """A desk: top, four legs, and a 0.5 m privacy screen standing on the back edge."""
    parts = [_box((cx - w / 2, cy - d / 2, h), (cx + w / 2, cy + d / 2, h + top))]
    parts.append(_box((cx - w / 2, cy + d / 2 - 0.04, h + top), (cx + w / 2, cy + d / 2, h + top + 0.5)))
    leg, inset = 0.05, 0.05
    for sx in (-1, 1):
        for sy in (-1, 1):
            x0 = cx + sx * (w / 2 - inset) - (leg if sx > 0 else 0.0)
            y0 = cy + sy * (d / 2 - inset) - (leg if sy > 0 else 0.0)
            parts.append(_box((x0, y0, 0.0), (x0 + leg, y0 + leg, h)))
    return parts


def office_mesh():
    """The office room (trimesh.Trimesh, metres, z up, interior [0, 16] x [0, 10] x [0, 3])."""
    import trimesh

    x, y, z = _OFFICE
    parts = _room_shell(x, y, z)
    for cx in (3.0, 6.5, 10.0, 13.5):
        for cy in (2.5, 5.0, 7.5):
            parts += _desk(cx, cy)
    for cx in (2.0, 3.3, 11.5, 12.8):  # cabinets against the wall y = 10
        parts.append(_box((cx - 0.6, y - 0.5, 0.0), (cx + 0.6, y, 2.0)))
    for cy in (4.0, 5.3):  # against the wall x = 0
        parts.append(_box((0.0, cy - 0.6, 0.0), (0.5, cy + 0.6, 2.0)))
    for cy in (3.75, 6.25):  # pillars, floor to ceiling
        parts.append(_box((8.0, cy - 0.25, 0.0), (8.5, cy + 0.25, z)))
    return trimesh.util.concatenate(parts)


def crane_mesh():
    """The container yard with its gantry crane (metres, z up, yard [0, 40] x [0, 24])."""
    import trimesh

    X, Y = _YARD
    parts = [_box((-2.0, -2.0, -0.3), (X + 2.0, Y + 2.0, 0.0))]  # ground slab
    w, d, h = _CONTAINER
    for i, cx in enumerate(_CONTAINER_COLUMNS_X):
        for j, cy in enumerate(_CONTAINER_ROWS_Y):
            levels = 2 if (i + j) % 2 == 0 else 1
            parts.append(_box((cx - w / 2, cy - d / 2, 0.0), (cx + w / 2, cy + d / 2, levels * h)))
    for by in _CRANE_BEAMS_Y:
        parts.append(_box((0.0, by - 0.3, _CRANE_BEAM_Z), (X, by + 0.3, _CRANE_BEAM_Z + 1.0)))  # beam
        for lx in (0.0, X - 0.6):  # legs under the beam ends
            parts.append(_box((lx, by - 0.3, 0.0), (lx + 0.6, by + 0.3, _CRANE_BEAM_Z)))
    return trimesh.util.concatenate(parts)


def office_spec() -> SceneSpec:
    x, y, z = _OFFICE
    return SceneSpec(
        name="office",
        builtin="office",
        camera=CameraModel(hfov_deg=90.0, vfov_deg=PAPER_VFOV_DEG, near_m=0.1, far_m=5.0),
        mounts=(
            MountRegion(
                kind="patch",
                sampling="random",
                count=40_000,
                origin=(0.1, 0.1, z),
                u=(x - 0.2, 0.0, 0.0),
                v=(0.0, y - 0.2, 0.0),
                normal=(0.0, 0.0, -1.0),
                offset_m=0.05,
                name="ceiling",
            ),
        ),
        orientations=OrientationSampling(kind="random", count=1, pitch_range_deg=(0.0, 90.0)),
        aoi=(AoiBox(lo=(0.05, 0.05, 0.05), hi=(x - 0.05, y - 0.05, z - 0.05), spacing_m=0.4, name="room"),),
        free_space=True,
        evaluation_spacing_m=0.15,
        n_cameras=25,
        quality="at-least:2",
        seed=0,
    )


def crane_spec() -> SceneSpec:
    X, Y = _YARD
    w = _CONTAINER[0]
    beams = tuple(
        MountRegion(
            kind="segment",
            sampling="regular",
            spacing_m=(X - 4.0) / 20,
            start=(2.0, by, _CRANE_BEAM_Z),
            end=(X - 2.0, by, _CRANE_BEAM_Z),
            normal=(0.0, 0.0, -1.0),
            offset_m=0.3,
            name=f"beam y={by:g}",
        )
        for by in _CRANE_BEAMS_Y
    )
    xs = _CONTAINER_COLUMNS_X
    aisles = tuple(
        AoiBox(
            lo=(xs[i] + w / 2, 2.0, 0.05),
            hi=(xs[i + 1] - w / 2, Y - 2.0, 3.0),
            spacing_m=0.32,
            name=f"aisle {i + 1}",
        )
        for i in range(len(xs) - 1)
    )
    return SceneSpec(
        name="crane",
        builtin="crane",
        camera=CameraModel(hfov_deg=90.0, vfov_deg=PAPER_VFOV_DEG, near_m=0.1, far_m=40.0),
        mounts=beams,
        orientations=OrientationSampling(
            kind="grid",
            yaws_deg=tuple(float(a) for a in np.round(np.arange(7) * 360.0 / 7, 4)),
            pitches_deg=(30.0, 60.0),
            nadir=True,
        ),
        aoi=(AoiBox(lo=(0.0, 0.0, 0.05), hi=(X, Y, 6.0), spacing_m=0.55, name="yard"),) + aisles,
        free_space=True,
        evaluation_spacing_m=None,
        n_cameras=10,
        quality="random:0",
        seed=0,
    )


def builtin_spec(name: str) -> SceneSpec:
    if name == "office":
        return office_spec()
    if name == "crane":
        return crane_spec()
    raise InputError(f"unknown built-in scene {name!r}; expected one of {', '.join(BUILTINS)}")


def builtin_mesh(name: str):
    if name == "office":
        return office_mesh()
    if name == "crane":
        return crane_mesh()
    raise InputError(f"unknown built-in scene {name!r}; expected one of {', '.join(BUILTINS)}")
