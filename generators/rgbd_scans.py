"""Labelled RGB-D scans: depth, colour and per-part label images of cpo's scenes and vehicle
meshes seen by a pinhole camera, organized as images so that the 2-D supervoxel metrics of
Pub3 apply (the paper used NYU Depth V2, which cannot be downloaded here), and a reader
for a user's own labelled RGB-D (PNG depth + colour + label images with intrinsics).

A scan is rendered by ray casting (open3d): the primitive each pixel's ray hits gives its
depth, surface normal and part (the label). The sensor is a Kinect-like camera (default
640 x 480, fx = fy = 518.9, NYU Depth V2's intrinsics), seeing 0.4-8 m. Colour: each part
has a base colour drawn from a palette of 10 per scene (so that neighbouring parts may share
one, as real objects do), shaded by the angle to the camera,
with a smooth texture (three random sinusoids over the hit position, +-12 %) and pixel
noise (sigma 4 of 255). Depth: the axial noise of a structured-light sensor,
sigma(z) = 0.0012 + 0.0019 (z - 0.4)^2 m (Nguyen et al. 2012), no return beyond 8 m, below
0.4 m, at grazing angles (|cos| < 0.15) and at 0.3 % random pixels; the points lie along
their pixels' rays at the noisy depth, in the camera frame (x right, y down, z forward), as
the NYU clouds do.

Scenes (:func:`scan_set`): the paper-scale office and the small office room of
:mod:`cpo.generators.scenes` (every box a part: walls, desks, screens, pillars, cabinets),
the container yard, and the five parametric vehicles of :mod:`cpo.generators.synthetic`
in a garage (floor, walls, ceiling, shelves and every vehicle part labelled), from random
camera positions 1.0-1.8 m high (the yard: 1.5-4 m) looking roughly horizontally; a view is
kept when at least 60 % of its pixels return depth and it shows at least 4 labels.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cpo.core.errors import InputError

from . import scenes, synthetic

NYU_INTRINSICS = (518.86, 519.47, 325.58, 253.74)  # fx, fy, cx, cy of NYU Depth V2 (640 x 480)
NEAR_M, FAR_M = 0.4, 8.0
GRAZING_COS = 0.15
DROPOUT = 0.003
PIXEL_NOISE = 4.0
TEXTURE = 0.12
PALETTE = 10  # colours per scene
SCENES = ("office", "room", "crane", "garage-car", "garage-van", "garage-truck", "garage-bus", "garage-dozer")
MAX_PIXELS = 4096 * 4096


@dataclass(frozen=True)
class Scan:
    """One labelled RGB-D image: depth (H, W) float32 metres (0 where no return); color
    (H, W, 3) uint8; labels (H, W) int32 ground-truth part (-1 where no return);
    intrinsics (fx, fy, cx, cy); name."""

    depth: np.ndarray
    color: np.ndarray
    labels: np.ndarray
    intrinsics: tuple[float, float, float, float]
    name: str

    @property
    def shape(self) -> tuple[int, int]:
        return self.depth.shape

    @property
    def valid(self) -> np.ndarray:
        """(H, W) bool: pixels with a depth return (the points of the cloud)."""
        return self.depth > 0

    def cloud(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The organized cloud's points: xyz (N, 3) float64 in the camera frame, colors
        (N, 3) float64 0..255, labels (N,) int64, pixels (N,) flat pixel indices (row major)."""
        w = self.shape[1]
        fx, fy, cx, cy = self.intrinsics
        pix = np.flatnonzero(self.valid.ravel())
        v, u = np.divmod(pix, w)
        z = self.depth.ravel()[pix].astype(np.float64)
        xyz = np.stack([(u - cx) / fx * z, (v - cy) / fy * z, z], axis=1)
        col = self.color.reshape(-1, 3)[pix].astype(np.float64)
        return xyz, col, self.labels.ravel()[pix].astype(np.int64), pix

    def image(self, point_labels: np.ndarray) -> np.ndarray:
        """(H, W) int64 label image of per-point labels (N,) (as :meth:`cloud` orders the
        points; -2 where the pixel has no point)."""
        pix = np.flatnonzero(self.valid.ravel())
        if len(point_labels) != len(pix):
            raise InputError(f"expected one label per point of the scan ({len(pix)}), got {len(point_labels)}")
        out = np.full(self.depth.size, -2, np.int64)
        out[pix] = point_labels
        return out.reshape(self.shape)


def _look_at(eye: np.ndarray, target: np.ndarray, up=(0.0, 0.0, 1.0)) -> np.ndarray:
    """(3, 3) rotation whose columns are the camera's x (right), y (down), z (forward) axes
    in world coordinates."""
    f = target - eye
    f = f / np.linalg.norm(f)
    r = np.cross(f, np.asarray(up, float))
    if np.linalg.norm(r) < 1e-9:
        r = np.cross(f, [0.0, 1.0, 0.0])
    r = r / np.linalg.norm(r)
    d = np.cross(f, r)
    return np.stack([r, d, f], axis=1)


def render(
    parts: list,
    eye,
    target,
    *,
    size: tuple[int, int] = (640, 480),
    intrinsics: tuple[float, float, float, float] | None = None,
    seed: int = 0,
    name: str = "scan",
    palette: np.ndarray | None = None,
) -> Scan:
    """Render one labelled RGB-D scan of ``parts`` (a list of trimesh meshes, metres; part
    k gets label k) from a pinhole camera at ``eye`` looking at ``target`` (z up).

    size: (width, height) pixels; intrinsics: (fx, fy, cx, cy), default NYU Depth V2's
    scaled to the size; seed: the sensor noise, texture and (without ``palette``) colours;
    palette: (len(parts), 3) base colours 0..255."""
    import open3d as o3d

    w, h = (int(size[0]), int(size[1]))
    if not (w >= 1 and h >= 1 and w * h <= MAX_PIXELS):
        raise InputError(f"scan size: expected width x height between 1 and {MAX_PIXELS:,} pixels, got {w} x {h}")
    if intrinsics is None:
        s = w / 640.0
        fx, fy, cx, cy = (NYU_INTRINSICS[0] * s, NYU_INTRINSICS[1] * s, NYU_INTRINSICS[2] * s, NYU_INTRINSICS[3] * s)
    else:
        fx, fy, cx, cy = (float(x) for x in intrinsics)
    rng = np.random.default_rng(seed)
    if palette is None:
        palette = _palette(len(parts), rng)
    eye, target = np.asarray(eye, float), np.asarray(target, float)
    rot = _look_at(eye, target)
    rs = o3d.t.geometry.RaycastingScene()
    for p in parts:
        rs.add_triangles(
            o3d.core.Tensor(np.asarray(p.vertices, np.float32)), o3d.core.Tensor(np.asarray(p.faces, np.uint32))
        )
    u, v = np.meshgrid(np.arange(w) + 0.5, np.arange(h) + 0.5)
    cam_dirs = np.stack([(u - cx) / fx, (v - cy) / fy, np.ones_like(u)], axis=-1).reshape(-1, 3)
    world_dirs = cam_dirs @ rot.T
    rays = np.concatenate([np.broadcast_to(eye, world_dirs.shape), world_dirs], axis=1).astype(np.float32)
    hit = rs.cast_rays(o3d.core.Tensor(rays))
    t = hit["t_hit"].numpy().astype(np.float64)  # along the (unnormalized) ray: t is the depth z
    part = hit["geometry_ids"].numpy().astype(np.int64)
    part = np.where(np.isfinite(t) & (part < len(parts)), part, -1)  # a miss is INVALID_ID
    normal = hit["primitive_normals"].numpy().astype(np.float64)
    unit = world_dirs / np.linalg.norm(world_dirs, axis=1, keepdims=True)
    cosang = np.abs(np.sum(normal * unit, axis=1))
    ok = np.isfinite(t) & (t >= NEAR_M) & (t <= FAR_M) & (cosang >= GRAZING_COS)
    ok &= rng.random(len(t)) >= DROPOUT
    z = np.where(ok, t, 0.0)
    sigma = 0.0012 + 0.0019 * (z - NEAR_M) ** 2
    z = np.where(ok, z + rng.normal(0.0, 1.0, len(z)) * sigma, 0.0)
    labels = np.where(ok, part, -1)
    # colour: base x shading x texture + pixel noise
    pos = eye + unit * np.where(np.isfinite(t), t * np.linalg.norm(world_dirs, axis=1), 0.0)[:, None]
    freq = rng.uniform(1.5, 6.0, (3, 3)) * rng.choice([-1.0, 1.0], (3, 3))
    phase = rng.uniform(0.0, 2.0 * math.pi, 3)
    texture = 1.0 + TEXTURE * np.mean(np.sin(pos @ freq + phase), axis=1)
    shade = 0.45 + 0.55 * cosang
    base = palette[np.maximum(part, 0)]
    col = base * (shade * texture)[:, None] + rng.normal(0.0, PIXEL_NOISE, (len(t), 3))
    col = np.where(ok[:, None], np.clip(col, 0, 255), 0.0)
    return Scan(
        z.reshape(h, w).astype(np.float32),
        np.rint(col).reshape(h, w, 3).astype(np.uint8),
        labels.reshape(h, w).astype(np.int32),
        (fx, fy, cx, cy),
        name,
    )


def _palette(n: int, rng: np.random.Generator) -> np.ndarray:
    """(n, 3) base colours 0..255, each part's drawn from a palette of PALETTE colours
    (random hues, saturation 0.15-0.75, value 0.35-0.95), so that neighbouring parts may
    share a colour as real objects do."""
    import matplotlib.colors as mcolors

    m = min(PALETTE, n)
    hsv = np.stack([rng.random(m), rng.uniform(0.15, 0.75, m), rng.uniform(0.35, 0.95, m)], axis=1)
    return (mcolors.hsv_to_rgb(hsv) * 255.0)[rng.integers(0, m, n)]


def _garage(shape: str) -> tuple[list, np.ndarray, np.ndarray]:
    """A parametric vehicle in a garage: the parts (vehicle parts first), and the box of free
    floor around the vehicle where the camera may stand (lo, hi in x, y)."""
    box = scenes.box
    vehicle = synthetic.vehicle_parts(shape)
    lo = np.min([m.bounds[0] for m in vehicle], axis=0)
    hi = np.max([m.bounds[1] for m in vehicle], axis=0)
    X, Y, Z = hi[0] - lo[0] + 10.0, hi[1] - lo[1] + 9.0, max(hi[2] + 1.5, 4.0)
    x0, y0 = -X / 2, -Y / 2

    shell = [
        box((x0 - 0.2, y0 - 0.2, -0.2), (-x0 + 0.2, -y0 + 0.2, 0.0)),
        box((x0 - 0.2, y0 - 0.2, Z), (-x0 + 0.2, -y0 + 0.2, Z + 0.2)),
        box((x0 - 0.2, y0, 0.0), (x0, -y0, Z)),
        box((-x0, y0, 0.0), (-x0 + 0.2, -y0, Z)),
        box((x0, y0 - 0.2, 0.0), (-x0, y0, Z)),
        box((x0, -y0, 0.0), (-x0, -y0 + 0.2, Z)),
    ]
    shelves = [box((x, -y0 - 0.6, 0.0), (x + 1.8, -y0, 2.0)) for x in (x0 + 1.0, x0 + 3.2, -x0 - 2.8)]
    shelves += [box((x0, y, 0.0), (x0 + 0.6, y + 1.2, 1.0)) for y in (y0 + 1.0, -y0 - 2.6)]
    free_lo = np.array([x0 + 0.8, y0 + 0.8])
    free_hi = np.array([-x0 - 0.8, -y0 - 1.4])
    return vehicle + shell + shelves, free_lo, free_hi


def _scene(name: str) -> tuple[list, np.ndarray, np.ndarray, tuple[float, float]]:
    """parts, free floor box (lo, hi in x, y), camera height range."""
    if name.startswith("garage-"):
        parts, lo, hi = _garage(name.split("-", 1)[1])
        return parts, lo, hi, (1.0, 1.8)
    if name == "office":
        return scenes.builtin_parts("office"), np.array([0.3, 0.3]), np.array([39.7, 39.7]), (1.0, 1.8)
    if name == "room":
        return scenes.builtin_parts("room"), np.array([0.3, 0.3]), np.array([15.7, 9.7]), (1.0, 1.8)
    if name == "crane":
        return scenes.builtin_parts("crane"), np.array([0.5, 0.5]), np.array([39.5, 23.5]), (1.5, 4.0)
    raise InputError(f"unknown scan scene {name!r}; expected one of {', '.join(SCENES)}")


def _inside(bounds: np.ndarray, p: np.ndarray, margin: float) -> bool:
    """Whether point p (3,) lies within ``margin`` of any of the boxes ``bounds`` (P, 2, 3)."""
    lo, hi = bounds[:, 0] - margin, bounds[:, 1] + margin
    return bool(np.any(np.all((p >= lo) & (p <= hi), axis=1)))


def scan_set(
    count: int = 120,
    *,
    seed: int = 0,
    size: tuple[int, int] = (640, 480),
    scene_names: tuple[str, ...] = SCENES,
    progress=None,
) -> list[Scan]:
    """``count`` labelled scans spread evenly over ``scene_names`` (module docstring), from
    random camera poses drawn with ``seed``. progress: called with (done, count) per scan."""
    if isinstance(count, bool) or not isinstance(count, int) or not 1 <= count <= 100_000:
        raise InputError(f"scan count: expected an integer 1..100000, got {count!r}")
    rng = np.random.default_rng(seed)
    out: list[Scan] = []
    cache: dict[str, tuple] = {}
    for i in range(count):
        name = scene_names[i % len(scene_names)]
        if name not in cache:
            parts, lo, hi, zr = _scene(name)
            bounds = np.array([[m.bounds[0], m.bounds[1]] for m in parts])  # (P, 2, 3)
            cache[name] = (parts, lo, hi, zr, bounds, _palette(len(parts), rng))
        parts, lo, hi, zr, bounds, palette = cache[name]
        for _attempt in range(200):
            eye = np.r_[rng.uniform(lo, hi), rng.uniform(*zr)]
            if _inside(bounds, eye, 0.3):
                continue
            yaw = rng.uniform(0.0, 2.0 * math.pi)
            pitch = rng.uniform(-35.0, 5.0) * math.pi / 180.0
            if name.startswith("garage-"):  # look towards the vehicle, give or take 40 deg
                yaw = math.atan2(-eye[1], -eye[0]) + rng.uniform(-0.7, 0.7)
            d = np.array([math.cos(yaw) * math.cos(pitch), math.sin(yaw) * math.cos(pitch), math.sin(pitch)])
            scan = render(
                parts, eye, eye + d, size=size, seed=int(rng.integers(2**31)), name=f"{name}-{i:04d}", palette=palette
            )
            labels = scan.labels[scan.valid]
            if scan.valid.mean() >= 0.6 and len(np.unique(labels)) >= 4:
                out.append(scan)
                break
        else:
            raise InputError(f"no usable view of {name} in 200 tries")
        if progress is not None:
            progress(i + 1, count)
    return out


# ---------------------------------------------------------------------------------------- #
# files: a user's labelled RGB-D, and the generated set on disk


def read_rgbd(depth_png, color_png, label_png, intrinsics, *, depth_scale: float = 1000.0, name: str | None = None):
    """A user's labelled RGB-D scan: depth PNG (16-bit, ``depth_scale`` units per metre, 0 =
    no return), colour PNG (8-bit RGB), label PNG (8- or 16-bit part ids; pixels without
    depth are ignored) of one size, intrinsics (fx, fy, cx, cy) in pixels."""
    from PIL import Image

    def read(path, what):
        p = Path(path)
        if not p.is_file():
            raise InputError(f"{what} image: no such file: {p}")
        try:
            with Image.open(p) as im:
                if im.width * im.height > MAX_PIXELS:
                    raise InputError(f"{p}: {im.width} x {im.height} pixels, at most {MAX_PIXELS:,}")
                return np.asarray(im)
        except (OSError, ValueError) as e:
            raise InputError(f"{p}: not a readable PNG image ({e})") from e

    d, c, lab = read(depth_png, "depth"), read(color_png, "colour"), read(label_png, "label")
    if d.ndim != 2 or lab.ndim != 2:
        raise InputError(f"depth and label images must be single-channel, got shapes {d.shape} and {lab.shape}")
    if c.ndim != 3 or c.shape[2] < 3:
        raise InputError(f"the colour image must be RGB, got shape {c.shape}")
    if not (d.shape == lab.shape == c.shape[:2]):
        raise InputError(f"the images differ in size: depth {d.shape}, colour {c.shape[:2]}, labels {lab.shape}")
    try:
        fx, fy, cx, cy = (float(x) for x in intrinsics)
    except (TypeError, ValueError) as e:
        raise InputError(f"intrinsics: expected (fx, fy, cx, cy), got {intrinsics!r}") from e
    if not all(math.isfinite(x) for x in (fx, fy, cx, cy)) or fx <= 0 or fy <= 0:
        raise InputError(f"intrinsics: expected finite fx, fy > 0, got {intrinsics!r}")
    if not (math.isfinite(depth_scale) and depth_scale > 0):
        raise InputError(f"depth_scale: expected a number > 0, got {depth_scale!r}")
    depth = d.astype(np.float32) / np.float32(depth_scale)
    labels = np.where(depth > 0, lab.astype(np.int32), -1)
    return Scan(depth, c[..., :3].astype(np.uint8), labels, (fx, fy, cx, cy), name or Path(depth_png).stem)


def write_scan(scan: Scan, folder) -> Path:
    """Write a scan as ``NAME.npz`` (depth, color, labels, intrinsics) in ``folder``
    (atomically); returns the path."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{scan.name}.npz"
    tmp = folder / f".{scan.name}.{os.getpid()}.tmp.npz"
    np.savez_compressed(
        tmp, depth=scan.depth, color=scan.color, labels=scan.labels, intrinsics=np.asarray(scan.intrinsics)
    )
    os.replace(tmp, path)
    return path


def read_scan(path) -> Scan:
    """A scan written by :func:`write_scan`."""
    p = Path(path)
    try:
        with np.load(p, allow_pickle=False) as z:
            depth, color, labels, intr = z["depth"], z["color"], z["labels"], z["intrinsics"]
    except (OSError, KeyError, ValueError) as e:
        raise InputError(f"{p}: not a cpo scan file (depth, color, labels, intrinsics) ({e})") from e
    if depth.ndim != 2 or labels.shape != depth.shape or color.shape != (*depth.shape, 3) or intr.shape != (4,):
        raise InputError(f"{p}: inconsistent scan arrays {depth.shape}, {color.shape}, {labels.shape}, {intr.shape}")
    intrinsics = tuple(float(x) for x in intr)
    return Scan(depth.astype(np.float32), color.astype(np.uint8), labels.astype(np.int32), intrinsics, p.stem)
