"""The scenes of Bogaerts et al. 2019, rebuilt by cpo from box primitives (no assets).

* ``office`` (catalog ``bogaerts-office``, 10,000 viewpoints) and ``office-40k``
  (``bogaerts-office-40k``, 40,000): the paper's office at its scale, 40 x 40 m of floor
  (1,600 m2), 3 m high. The paper shows its floor plan only as a figure, so this plan is
  cpo's own reconstruction of a partitioned office: a cross of corridors (1.9 m clear)
  between four quadrants — an open-plan office with 36 desks and four pillars; four
  cellular offices and an open plan with 24 desks and two pillars; two meeting rooms and a
  lounge with a kitchen counter; six cellular offices around a shared area with 12 desks and
  two pillars — walls 0.1 m thick with 1 m doors (2.1 m high, a lintel above). Random
  ceiling viewpoints (0.05 m below the ceiling; those inside a wall, lintel or pillar are
  dropped), each with one random direction not pointing upward; the paper's camera (90 deg
  horizontal, 2:1, read as 53.13 deg vertical) seeing 0.1-60 m (no cap inside the office:
  its diagonal is 56.6 m); the area of interest: the free space, optimized on a 0.4 m grid
  and evaluated on the paper's 0.1 m grid (4.8 million cells, about 4.6 million in free
  space); quality: seen by at least two cameras; 25 cameras.
* ``room`` (``bogaerts-room``): the earlier small office, a 16 x 10 x 3 m room (floor,
  ceiling and walls as 0.2 m slabs) with twelve desks, six cabinets and two pillars; 40,000
  random ceiling viewpoints seeing up to 5 m (a depth camera's range; with an unlimited range
  25 cameras see nearly every sample twice); optimized on a 0.4 m grid (about 7,000 samples)
  and evaluated on a 0.15 m grid (about 130,000 samples); seen by >= 2; 25 cameras.
* ``crane``: a 40 x 24 m container yard with twelve container stacks (one or two 20 ft
  containers high) under a gantry crane whose two beams, 14 m up, carry 20 mounts each; 15
  orientations per mount (7 yaws x pitches 30 and 60 deg below the horizon, and straight
  down), 600 candidates seeing up to 40 m; the area of interest: the yard up to 6 m on a 0.55
  m grid (about 31,000 samples) plus 16,000 denser samples drawn uniformly at random (seeded)
  in the three aisles between the container columns up to 3 m, as the paper samples them;
  quality: a random s_1 > ... > s_6 family; 10 cameras.

Every solid is a closed box and no two overlap (they may touch; :func:`office_boxes` is
checked for this by the tests), so "inside a solid" is well defined.
"""

from __future__ import annotations

import numpy as np

from cpo.core.errors import InputError

from .camera_model import CameraModel
from .scene_spec import PAPER_VFOV_DEG, AoiBox, MountRegion, OrientationSampling, SceneSpec

BUILTINS = ("office", "office-40k", "room", "crane")

_ROOM = (16.0, 10.0, 3.0)
_OFFICE = (40.0, 40.0, 3.0)
WALL_M = 0.1  # partition walls
DOOR_M = (1.0, 2.1)  # door width, height
OFFICE_VIEWPOINTS = {"office": 10_000, "office-40k": 40_000}
_CONTAINER = (6.06, 2.44, 2.59)  # a 20 ft container
_YARD = (40.0, 24.0)
_CRANE_BEAM_Z = 14.0
_CRANE_BEAMS_Y = (1.0, 23.0)
_CONTAINER_COLUMNS_X = (5.5, 14.5, 23.5, 32.5)
_CONTAINER_ROWS_Y = (5.0, 12.0, 19.0)
AISLE_SAMPLES = 16_000  # drawn uniformly between the container columns, as the paper


def box(lo, hi):
    """A closed trimesh box from its lower to its upper corner (metres)."""
    import trimesh

    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    return trimesh.creation.box(extents=hi - lo, transform=trimesh.transformations.translation_matrix((lo + hi) / 2))


def _room_shell(x: float, y: float, z: float, t: float = 0.2) -> list:
    """Floor, ceiling and four walls as slabs around the interior [0, x] x [0, y] x [0, z]."""
    return [
        box((-t, -t, -t), (x + t, y + t, 0.0)),  # floor
        box((-t, -t, z), (x + t, y + t, z + t)),  # ceiling
        box((-t, -t, 0.0), (0.0, y + t, z)),  # walls at x = 0 and x = x (full depth)
        box((x, -t, 0.0), (x + t, y + t, z)),
        box((0.0, -t, 0.0), (x, 0.0, z)),  # walls at y = 0 and y = y (between the others)
        box((0.0, y, 0.0), (x, y + t, z)),
    ]


def _desk(cx: float, cy: float, w: float = 1.6, d: float = 0.8, h: float = 0.72, top: float = 0.04) -> list:
    """A desk: top, four legs, and a 0.5 m privacy screen standing on the back edge."""
    parts = [box((cx - w / 2, cy - d / 2, h), (cx + w / 2, cy + d / 2, h + top))]
    parts.append(box((cx - w / 2, cy + d / 2 - 0.04, h + top), (cx + w / 2, cy + d / 2, h + top + 0.5)))
    leg, inset = 0.05, 0.05
    for sx in (-1, 1):
        for sy in (-1, 1):
            x0 = cx + sx * (w / 2 - inset) - (leg if sx > 0 else 0.0)
            y0 = cy + sy * (d / 2 - inset) - (leg if sy > 0 else 0.0)
            parts.append(box((x0, y0, 0.0), (x0 + leg, y0 + leg, h)))
    return parts


def room_mesh():
    """The small office room (trimesh.Trimesh, metres, z up, interior [0, 16] x [0, 10] x [0, 3])."""
    import trimesh

    return trimesh.util.concatenate(room_parts())


def room_parts() -> list:
    """The small office room's solids, one closed trimesh box each (:func:`room_mesh`)."""
    x, y, z = _ROOM
    parts = _room_shell(x, y, z)
    for cx in (3.0, 6.5, 10.0, 13.5):
        for cy in (2.5, 5.0, 7.5):
            parts += _desk(cx, cy)
    for cx in (2.0, 3.3, 11.5, 12.8):  # cabinets against the wall y = 10
        parts.append(box((cx - 0.6, y - 0.5, 0.0), (cx + 0.6, y, 2.0)))
    for cy in (4.0, 5.3):  # against the wall x = 0
        parts.append(box((0.0, cy - 0.6, 0.0), (0.5, cy + 0.6, 2.0)))
    for cy in (3.75, 6.25):  # pillars, floor to ceiling
        parts.append(box((8.0, cy - 0.25, 0.0), (8.5, cy + 0.25, z)))
    return parts


def crane_mesh():
    """The container yard with its gantry crane (metres, z up, yard [0, 40] x [0, 24])."""
    import trimesh

    return trimesh.util.concatenate(crane_parts())


def crane_parts() -> list:
    """The container yard's solids, one closed trimesh box each (:func:`crane_mesh`)."""
    X, Y = _YARD
    parts = [box((-2.0, -2.0, -0.3), (X + 2.0, Y + 2.0, 0.0))]  # ground slab
    w, d, h = _CONTAINER
    for i, cx in enumerate(_CONTAINER_COLUMNS_X):
        for j, cy in enumerate(_CONTAINER_ROWS_Y):
            levels = 2 if (i + j) % 2 == 0 else 1
            parts.append(box((cx - w / 2, cy - d / 2, 0.0), (cx + w / 2, cy + d / 2, levels * h)))
    for by in _CRANE_BEAMS_Y:
        parts.append(box((0.0, by - 0.3, _CRANE_BEAM_Z), (X, by + 0.3, _CRANE_BEAM_Z + 1.0)))  # beam
        for lx in (0.0, X - 0.6):  # legs under the beam ends
            parts.append(box((lx, by - 0.3, 0.0), (lx + 0.6, by + 0.3, _CRANE_BEAM_Z)))
    return parts


# ---------------------------------------------------------------- the paper-scale office


def _wall_x(y: float, x0: float, x1: float, doors: tuple[float, ...] = ()) -> list:
    """(lo, hi) boxes of a wall along x centred on y from x0 to x1, with a door (and its
    lintel) centred on each x in ``doors``."""
    return _wall(0, y, x0, x1, doors)


def _wall_y(x: float, y0: float, y1: float, doors: tuple[float, ...] = ()) -> list:
    """(lo, hi) boxes of a wall along y centred on x from y0 to y1, doors centred on each y."""
    return _wall(1, x, y0, y1, doors)


def _wall(axis: int, at: float, a0: float, a1: float, doors: tuple[float, ...]) -> list:
    h, t = _OFFICE[2], WALL_M / 2
    width, door_h = DOOR_M
    out, a = [], a0
    for c in sorted(doors):
        d0, d1 = c - width / 2, c + width / 2
        if not (a + 0.05 <= d0 and d1 <= a1 - 0.05):
            raise ValueError(f"door at {c} does not fit the wall {a0}..{a1}")
        out.append(((a, d0), (0.0, h)))
        out.append(((d0, d1), (door_h, h)))  # the lintel
        a = d1
    out.append(((a, a1), (0.0, h)))
    boxes = []
    for (s0, s1), (z0, z1) in out:
        lo, hi = [0.0, 0.0, z0], [0.0, 0.0, z1]
        lo[axis], hi[axis] = s0, s1
        lo[1 - axis], hi[1 - axis] = at - t, at + t
        boxes.append((tuple(lo), tuple(hi)))
    return boxes


def _desk_boxes(cx: float, cy: float, w: float = 1.6, d: float = 0.8, h: float = 0.72, screen: float = 0.5) -> list:
    """A desk or table: its top (0.04 m), four legs and, when ``screen``, a privacy screen of
    that height on its +y edge."""
    top = 0.04
    out = [((cx - w / 2, cy - d / 2, h), (cx + w / 2, cy + d / 2, h + top))]
    if screen:
        out.append(((cx - w / 2, cy + d / 2 - 0.04, h + top), (cx + w / 2, cy + d / 2, h + top + screen)))
    leg, inset = 0.05, 0.05
    for sx in (-1, 1):
        for sy in (-1, 1):
            x0 = cx + sx * (w / 2 - inset) - (leg if sx > 0 else 0.0)
            y0 = cy + sy * (d / 2 - inset) - (leg if sy > 0 else 0.0)
            out.append(((x0, y0, 0.0), (x0 + leg, y0 + leg, h)))
    return out


def _pillar(cx: float, cy: float, r: float = 0.2) -> tuple:
    return (cx - r, cy - r, 0.0), (cx + r, cy + r, _OFFICE[2])


def _block(x0: float, y0: float, x1: float, y1: float, z1: float) -> tuple:
    return (x0, y0, 0.0), (x1, y1, z1)


def office_boxes() -> list[tuple[tuple[float, float, float], tuple[float, float, float]]]:
    """The paper-scale office as (lo, hi) boxes (metres, z up; interior [0, 40] x [0, 40] x
    [0, 3]; floor, ceiling and outer walls 0.2 m slabs outside it), no two overlapping.

    Walls along x run through; walls along y stop at the faces of the walls they meet. The
    corridors: y in [19, 21] and x in [19, 21] (wall centres), crossing in a hub."""
    X, Y, Z = _OFFICE
    T, t = 0.2, WALL_M / 2
    out = [
        ((-T, -T, -T), (X + T, Y + T, 0.0)),  # floor
        ((-T, -T, Z), (X + T, Y + T, Z + T)),  # ceiling
        ((-T, -T, 0.0), (0.0, Y + T, Z)),
        ((X, -T, 0.0), (X + T, Y + T, Z)),
        ((0.0, -T, 0.0), (X, 0.0, Z)),
        ((0.0, Y, 0.0), (X, Y + T, Z)),
    ]
    # the corridors' walls
    out += _wall_x(19.0, 0.0, 19.0 + t, (5.0, 14.0))  # SW open plan
    out += _wall_x(19.0, 21.0 - t, X, (30.5,))  # SE open plan
    out += _wall_x(21.0, 0.0, 19.0 + t, (4.0, 15.0))  # NW lounge
    out += _wall_x(21.0, 21.0 - t, X, (24.2, 30.5, 36.8))  # NE offices, south row
    out += _wall_y(19.0, 0.0, 19.0 - t, (10.0,))
    out += _wall_y(19.0, 21.0 + t, Y, (26.0,))
    out += _wall_y(21.0, 0.0, 19.0 - t, (12.0,))
    out += _wall_y(21.0, 21.0 + t, Y, (30.5,))
    # SW: an open-plan office, 36 desks and four pillars
    for cx in (2.5, 4.3, 8.5, 10.3, 14.5, 16.3):
        for cy in (2.5, 4.5, 8.5, 10.5, 14.5, 16.5):
            out += _desk_boxes(cx, cy)
    out += [_pillar(6.3, 6.3), _pillar(12.6, 6.3), _pillar(6.3, 12.6), _pillar(12.6, 12.6)]
    out += [_block(0.0, 6.0, 0.5, 7.2, 2.0), _block(0.0, 12.0, 0.5, 13.2, 2.0)]  # cabinets on the west wall
    # SE: four cellular offices on the south wall, an open plan with 24 desks, two pillars
    out += _wall_x(5.0, 21.0 + t, X, (23.4, 28.15, 32.9, 37.65))
    for x in (25.8, 30.5, 35.25):
        out += _wall_y(x, 0.0, 5.0 - t)
    for cx in (23.4, 28.15, 32.9, 37.65):
        out += _desk_boxes(cx, 2.2)
        out.append(_block(cx - 0.6, 0.0, cx + 0.6, 0.5, 2.0))
    for cx in (23.5, 25.3, 29.5, 31.3, 35.5, 37.3):
        for cy in (7.5, 9.5, 13.5, 15.5):
            out += _desk_boxes(cx, cy)
    out += [_pillar(27.4, 11.5), _pillar(33.4, 11.5)]
    # NW: two meeting rooms on the north wall, a lounge with a kitchen counter and tables
    out += _wall_x(32.0, 0.0, 19.0 - t, (4.75, 14.25))
    out += _wall_y(9.5, 32.0 + t, Y)
    for cx in (4.75, 14.25):
        out += _desk_boxes(cx, 36.0, w=2.4, d=1.2, screen=0.0)
        out.append(_block(cx - 1.5, Y - 0.5, cx + 1.5, Y, 1.0))  # a sideboard
    out.append(_block(0.0, 23.0, 0.6, 30.0, 0.9))  # the kitchen counter
    for cx in (5.0, 9.0, 13.0):
        for cy in (25.0, 28.5):
            out += _desk_boxes(cx, cy, w=1.2, d=0.8, screen=0.0)
    # NE: six cellular offices (three on the corridor, three on the north wall) around a
    # shared area with 12 desks and two pillars
    out += _wall_x(27.0, 21.0 + t, X)
    out += _wall_x(34.0, 21.0 + t, X, (24.2, 30.5, 36.8))
    for x in (27.35, 33.65):
        out += _wall_y(x, 21.0 + t, 27.0 - t)
        out += _wall_y(x, 34.0 + t, Y)
    for cx in (24.2, 30.5, 36.8):
        out += _desk_boxes(cx, 24.8)
        out += _desk_boxes(cx, 37.5)
        out.append(_block(cx - 0.6, Y - 0.5, cx + 0.6, Y, 2.0))
    for cx in (24.0, 25.8, 31.0, 32.8, 37.0, 38.8):
        for cy in (29.0, 31.3):
            out += _desk_boxes(cx, cy)
    out += [_pillar(28.5, 30.5), _pillar(34.6, 30.5)]
    return out


def office_mesh():
    """The paper-scale office (trimesh.Trimesh, metres, z up; :func:`office_boxes`)."""
    import trimesh

    return trimesh.util.concatenate([box(lo, hi) for lo, hi in office_boxes()])


def office_spec(viewpoints: int = 10_000) -> SceneSpec:
    """The paper-scale office with ``viewpoints`` random ceiling viewpoints (the paper: 10,000,
    then 40,000)."""
    x, y, z = _OFFICE
    name = "office" if viewpoints == 10_000 else "office-40k" if viewpoints == 40_000 else f"office-{viewpoints}"
    return SceneSpec(
        name=name,
        builtin="office-40k" if viewpoints == 40_000 else "office",
        camera=CameraModel(hfov_deg=90.0, vfov_deg=PAPER_VFOV_DEG, near_m=0.1, far_m=60.0),
        mounts=(
            MountRegion(
                kind="patch",
                sampling="random",
                count=viewpoints,
                origin=(0.0, 0.0, z),
                u=(x, 0.0, 0.0),
                v=(0.0, y, 0.0),
                normal=(0.0, 0.0, -1.0),
                offset_m=0.05,
                name="ceiling",
            ),
        ),
        orientations=OrientationSampling(kind="random", count=1, pitch_range_deg=(0.0, 90.0)),
        aoi=(AoiBox(lo=(0.0, 0.0, 0.0), hi=(x, y, z), spacing_m=0.4, name="office"),),
        free_space=True,
        evaluation_spacing_m=0.1,
        n_cameras=25,
        quality="at-least:2",
        seed=0,
        max_pairs=4_000_000_000,  # 40,000 viewpoints x about 76,000 samples
    )


def room_spec() -> SceneSpec:
    x, y, z = _ROOM
    return SceneSpec(
        name="room",
        builtin="room",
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
    n_aisles = len(xs) - 1
    counts = [AISLE_SAMPLES // n_aisles + (i < AISLE_SAMPLES % n_aisles) for i in range(n_aisles)]  # equal boxes
    aisles = tuple(
        AoiBox(
            lo=(xs[i] + w / 2, 2.0, 0.05),
            hi=(xs[i + 1] - w / 2, Y - 2.0, 3.0),
            spacing_m=None,
            count=counts[i],
            name=f"aisle {i + 1}",
        )
        for i in range(n_aisles)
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
    if name in OFFICE_VIEWPOINTS:
        return office_spec(OFFICE_VIEWPOINTS[name])
    if name == "room":
        return room_spec()
    if name == "crane":
        return crane_spec()
    raise InputError(f"unknown built-in scene {name!r}; expected one of {', '.join(BUILTINS)}")


def builtin_parts(name: str) -> list:
    """A built-in scene's solids, one closed trimesh box each (the labelled RGB-D scans
    label their pixels by solid)."""
    if name in OFFICE_VIEWPOINTS:
        return [box(lo, hi) for lo, hi in office_boxes()]
    if name == "room":
        return room_parts()
    if name == "crane":
        return crane_parts()
    raise InputError(f"unknown built-in scene {name!r}; expected one of {', '.join(BUILTINS)}")


def builtin_mesh(name: str):
    if name in OFFICE_VIEWPOINTS:
        return office_mesh()
    if name == "room":
        return room_mesh()
    if name == "crane":
        return crane_mesh()
    raise InputError(f"unknown built-in scene {name!r}; expected one of {', '.join(BUILTINS)}")
