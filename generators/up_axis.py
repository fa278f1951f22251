"""Which way is up in a vehicle model (``-s up=auto``, the default for a mesh file).

Two observations decide it. A vehicle is mirror-symmetric left to right and neither top to
bottom nor front to back: the most symmetric of the three axes is the width, and of the
other two the longer is the length (a vehicle is longer than it is tall), so the shorter is
up. And it stands on its wheels or tracks: with the right sign, the faces looking straight
down from the lowest slab (tyre contact patches, track pads) cover a smaller share of the
footprint than the roof would. Without a clear symmetry (a plain box) each of the six axes
is scored by the ground contact alone; near-ties go to the file format's convention (glTF:
y up).
"""

from __future__ import annotations

import numpy as np

from cpo.core.errors import InputError

AXES = ("z", "y", "x", "-z", "-y", "-x")
SLAB = 0.03  # the lowest 3 % of the height
DOWN = 0.9  # a face looks down when its normal is within ~26 deg of -up
TIE = 0.05  # contact shares within 5 % of the footprint are a tie
CLEAR = 0.6  # the width axis is clearly the most symmetric when its asymmetry is below 0.6 of the next
SAMPLES = 20_000


def rotation(axis: str) -> np.ndarray:
    """3x3 rotation taking the given axis of the file to +z (right-handed)."""
    r = {
        "z": np.eye(3),
        "-z": np.diag([1.0, -1.0, -1.0]),
        "y": np.array([[1.0, 0, 0], [0, 0, -1.0], [0, 1.0, 0]]),  # (x, y, z) -> (x, -z, y)
        "-y": np.array([[1.0, 0, 0], [0, 0, 1.0], [0, -1.0, 0]]),
        "x": np.array([[0, 0, -1.0], [0, 1.0, 0], [1.0, 0, 0]]),
        "-x": np.array([[0, 0, 1.0], [0, 1.0, 0], [-1.0, 0, 0]]),
    }.get(axis)
    if r is None:
        raise InputError(f"unknown up axis {axis!r}; expected auto or one of {', '.join(AXES)}")
    return r


def contact(vertices: np.ndarray, faces: np.ndarray, axis: str, cross: np.ndarray | None = None):
    """The ground contact with ``axis`` up: (share of the footprint covered by the faces
    looking down in the lowest slab, how densely they fill their own bounding box (wheels
    and tracks: sparsely; a roof or a side: densely; 0 without such faces), height, longest
    horizontal side). vertices (V, 3), faces (F, 3); cross: (F, 3) the faces' edge cross
    products in file coordinates (computed once for all six axes: a rotation turns them
    with the faces)."""
    R = rotation(axis)
    if cross is None:
        tri = vertices[faces]
        cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    area2 = np.linalg.norm(cross, axis=1)
    nz = np.divide(cross @ R[2], area2, out=np.zeros(len(area2)), where=area2 > 0)
    v = vertices @ R.T
    ext = np.ptp(v, axis=0)
    low = v[faces, 2].max(axis=1) <= v[:, 2].min() + SLAB * max(ext[2], 1e-12)
    sel = low & (nz <= -DOWN)
    footprint = max(float(ext[0] * ext[1]), 1e-30)
    down = float(area2[sel].sum()) / 2
    fill = 0.0
    if sel.any():
        box = np.ptp(v[faces[sel].ravel(), :2], axis=0)
        fill = min(down / max(float(box[0] * box[1]), 1e-30), 1.0)
    return down / footprint, fill, float(ext[2]), float(max(ext[0], ext[1]))


def asymmetry(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(3,) for each file axis: the mean distance (a share of the model's size) from the
    model's surface mirrored across the centre plane normal to that axis to the surface
    itself (measured on a fixed-seed surface sample; 0 for a mirror-symmetric axis)."""
    import trimesh
    from scipy.spatial import cKDTree

    mesh = trimesh.Trimesh(vertices, faces, process=False, validate=False)
    pts, _ = trimesh.sample.sample_surface(mesh, SAMPLES, seed=0)
    tree = cKDTree(pts)
    lo, hi = vertices.min(0), vertices.max(0)
    size = max(float(np.max(hi - lo)), 1e-30)
    out = np.zeros(3)
    for a in range(3):
        m = pts.copy()
        m[:, a] = lo[a] + hi[a] - m[:, a]
        out[a] = float(tree.query(m)[0].mean()) / size
    return out


def choose_up(vertices: np.ndarray, faces: np.ndarray, convention: str | None) -> tuple[str, str]:
    """(axis, why) for a model in file coordinates; convention: the format's up axis."""
    tri = vertices[faces]
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    c = {a: contact(vertices, faces, a, cross) for a in AXES}
    asym = asymmetry(vertices, faces)
    order = np.argsort(asym, kind="stable")
    if asym[order[0]] < CLEAR * asym[order[1]]:
        ext = np.ptp(vertices, axis=0)
        width = int(order[0])
        a, b = (k for k in range(3) if k != width)
        up = "xyz"[a if ext[a] < ext[b] or (ext[a] == ext[b] and a > b) else b]
        pick, sign = _sign(c, up, convention)
        why = (
            f"{'xyz'[width]} is the mirror-symmetric width (asymmetry "
            + ", ".join(f"{'xyz'[k]} {100 * asym[k]:.2g} %" for k in range(3))
            + f"), the shorter other axis is the height; the sign by {sign}"
        )
        return pick, why
    upright = [a for a in AXES if c[a][2] <= c[a][3]] or list(AXES)
    best = min(upright, key=lambda a: (c[a][1], c[a][0], AXES.index(a)))
    pick, how = best, "the sparsest ground contact"
    if convention in upright and c[convention][1] <= c[best][1] + TIE:
        pick, how = convention, "the format's convention (a near tie on the ground contact)"
    others = ", ".join(f"{a} {c[a][1]:.2f}" for a in upright if a != pick)
    why = (
        f"by {how} (no clear mirror symmetry): the faces looking down at the bottom fill {c[pick][1]:.2f} of "
        f"their box" + (f" (other upright axes: {others})" if others else "")
    )
    return pick, why


def _sign(c: dict, up: str, convention: str | None) -> tuple[str, str]:
    """(+up or -up, why): the side standing on sparse contacts (wheels, tracks), else on
    less area, else the format's convention."""
    down = _flip(up)
    (sp, fp, _, _), (sm, fm, _, _) = c[up], c[down]
    if abs(fp - fm) > 0.1 and min(fp, fm) > 0:
        pick = up if fp < fm else down
        return (
            pick,
            f"the sparser ground contact (faces looking down fill {min(fp, fm):.2f} of their box "
            f"against {max(fp, fm):.2f})",
        )
    if abs(sp - sm) > 0.01:
        pick = up if sp < sm else down
        return (
            pick,
            f"the smaller ground contact ({100 * min(sp, sm):.1f} % of the footprint "
            f"against {100 * max(sp, sm):.1f} %)",
        )
    if convention == down:
        return down, "the format's convention"
    return up, "the format's convention" if convention == up else "default (+)"


def _flip(axis: str) -> str:
    return axis[1:] if axis.startswith("-") else "-" + axis
