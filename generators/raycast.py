"""Ray casting against a triangle mesh: open3d's RaycastingScene, or Embree through trimesh.

Both are Embree underneath; open3d is used when it loads, trimesh + embreex otherwise
(open3d needs Debian's libusb-1.0 at import time). The choice is reported in the instance's
metadata. :class:`SegmentTester` answers only "is this segment blocked", with Embree through
embreex directly: a Result's re-evaluation needs nothing else, and embreex loads in 0.16 s
where open3d (with its visualization) takes about 1.1 s; on car-M, car-S and the dozer it
agrees with open3d's occlusion test on every one of 3.2 M segments
(analysis/bench/compare_ray_backends.py).
"""

from __future__ import annotations

import functools
import warnings

import numpy as np

from cpo.core.errors import Error, InputError


@functools.cache
def open3d_status() -> tuple[bool, str]:
    """(usable, message): whether open3d imports here, and why not."""
    try:
        import open3d  # noqa: F401
    except ImportError as e:  # pragma: no cover - depends on the machine
        msg = str(e)
        if "libusb" in msg:
            msg += " (install Debian's libusb-1.0-0: apt-get install -y libusb-1.0-0)"
        return False, msg
    except OSError as e:  # pragma: no cover
        return False, str(e)
    return True, "ok"


class RayCaster:
    """Rays against a fixed mesh.

    vertices: (V, 3) float; faces: (F, 3) int. backend: "auto" (open3d, else Embree via
    trimesh), "open3d" or "embree".
    """

    def __init__(self, vertices: np.ndarray, faces: np.ndarray, backend: str = "auto", threads: int = 0):
        self.vertices = np.ascontiguousarray(vertices, dtype=np.float32)
        self.faces = np.ascontiguousarray(faces, dtype=np.uint32)
        if len(self.faces) == 0:
            raise InputError("cannot cast rays against a mesh without faces")
        if backend not in ("auto", "open3d", "embree"):
            raise InputError(f"unknown ray backend {backend!r}; expected auto, open3d or embree")
        ok, why = open3d_status()
        if backend == "open3d" and not ok:
            raise Error(f"open3d cannot be loaded here: {why}")
        if backend == "auto" and not ok:
            warnings.warn(f"open3d cannot be loaded ({why}); using Embree through trimesh", stacklevel=2)
        self.backend = "open3d" if (backend == "open3d" or (backend == "auto" and ok)) else "embree"
        self.threads = int(threads)
        if self.backend == "open3d":
            import open3d as o3d

            self._scene = o3d.t.geometry.RaycastingScene(nthreads=self.threads)
            self._scene.add_triangles(o3d.core.Tensor(self.vertices), o3d.core.Tensor(self.faces))
        else:
            import trimesh

            self._mesh = trimesh.Trimesh(self.vertices.astype(np.float64), self.faces.astype(np.int64), process=False)
            try:
                from trimesh.ray.ray_pyembree import RayMeshIntersector
            except ImportError as e:  # pragma: no cover
                raise Error(f"neither open3d nor embreex can be loaded: {e}") from None
            self._embree = RayMeshIntersector(self._mesh)

    def first_hit(self, origins: np.ndarray, directions: np.ndarray, chunk: int = 2_000_000) -> np.ndarray:
        """Distance along each ray (in units of |direction|) to the first hit, inf if none.
        origins, directions: (R, 3). Returns (R,) float64."""
        origins = np.asarray(origins, dtype=np.float32).reshape(-1, 3)
        directions = np.asarray(directions, dtype=np.float32).reshape(-1, 3)
        out = np.full(len(origins), np.inf)
        for a in range(0, len(origins), chunk):
            b = min(a + chunk, len(origins))
            if self.backend == "open3d":
                import open3d as o3d

                rays = np.concatenate([origins[a:b], directions[a:b]], axis=1)
                t = self._scene.cast_rays(o3d.core.Tensor(rays), nthreads=self.threads)["t_hit"].numpy()
                out[a:b] = t
            else:
                lengths = np.linalg.norm(directions[a:b].astype(np.float64), axis=1)
                safe = np.where(lengths > 0, lengths, 1.0)
                unit = directions[a:b] / safe[:, None]
                _idx_tri, idx_ray, loc = self._embree.intersects_id(
                    origins[a:b].astype(np.float64), unit.astype(np.float64), multiple_hits=False, return_locations=True
                )
                if len(idx_ray):
                    d = np.linalg.norm(loc - origins[a:b][idx_ray].astype(np.float64), axis=1) / safe[idx_ray]
                    out[a + idx_ray] = d
        return out

    def segment_blocked(self, origins: np.ndarray, targets: np.ndarray, eps: float = 1e-4) -> np.ndarray:
        """(R,) bool: True where the segment origin -> target hits the mesh strictly between
        its ends (a hit within ``eps`` of either end, in units of the segment, is ignored)."""
        origins = np.asarray(origins, dtype=np.float64).reshape(-1, 3)
        d = np.asarray(targets, dtype=np.float64).reshape(-1, 3) - origins
        if self.backend == "open3d":
            import open3d as o3d

            out = np.empty(len(origins), dtype=bool)
            chunk = 2_000_000
            for a in range(0, len(origins), chunk):
                b = min(a + chunk, len(origins))
                rays = np.concatenate([origins[a:b], d[a:b]], axis=1).astype(np.float32)
                out[a:b] = self._scene.test_occlusions(
                    o3d.core.Tensor(rays), tnear=eps, tfar=1.0 - eps, nthreads=self.threads
                ).numpy()
            return out
        # Embree via trimesh reports the first hit only: start the rays at eps instead
        start = origins + eps * d
        t = self.first_hit(start, d)
        return t < (1.0 - 2 * eps)

    def inside(self, points: np.ndarray, samples: int = 3) -> np.ndarray:
        """(Q,) bool: each point (Q, 3) lies inside the mesh's closed solids, by the side of
        the first surface a ray meets: its back (normal along the ray) from inside a solid,
        its front from free space; the majority over ``samples`` fixed oblique directions.
        Unlike ray parity this holds where solids touch (a wall standing on a floor slab
        shares a face with it). Needs outward face normals; no hit counts as outside."""
        q = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3)
        if len(q) == 0:
            return np.zeros(0, bool)
        tri = self.vertices[self.faces].astype(np.float64)
        normals = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        dirs = np.array([[0.5377, 0.3012, 0.7876], [-0.4183, 0.7291, -0.5417], [0.6712, -0.6045, -0.4292]])
        votes = np.zeros(len(q), np.int64)
        for d in dirs[: max(1, samples)]:
            d = d / np.linalg.norm(d)
            face = self.first_face(q, np.broadcast_to(d, q.shape))
            hit = face >= 0
            votes[hit] += (normals[face[hit]] @ d > 0).astype(np.int64)
        return votes * 2 > max(1, samples)

    def first_face(self, origins: np.ndarray, directions: np.ndarray) -> np.ndarray:
        """(R,) index of the first face each ray meets, -1 if none."""
        origins = np.asarray(origins, dtype=np.float32).reshape(-1, 3)
        directions = np.asarray(directions, dtype=np.float32).reshape(-1, 3)
        if self.backend == "open3d":
            import open3d as o3d

            rays = np.concatenate([origins, directions], axis=1)
            ids = self._scene.cast_rays(o3d.core.Tensor(rays), nthreads=self.threads)["primitive_ids"].numpy()
            return np.where(ids == o3d.t.geometry.RaycastingScene.INVALID_ID, -1, ids.astype(np.int64))
        out = np.full(len(origins), -1, np.int64)
        tri, ray = self._embree.intersects_id(
            origins.astype(np.float64), directions.astype(np.float64), multiple_hits=False
        )[:2]
        out[ray] = tri
        return out

    def closest_points(self, queries: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Closest surface point (Q, 3) and triangle index (Q,) of each query point (Q, 3)."""
        q = np.asarray(queries, dtype=np.float32).reshape(-1, 3)
        if self.backend == "open3d":
            import open3d as o3d

            ans = self._scene.compute_closest_points(o3d.core.Tensor(q), nthreads=self.threads)
            return ans["points"].numpy().astype(np.float64), ans["primitive_ids"].numpy().astype(np.int64)
        import trimesh

        pts, _, tri = trimesh.proximity.closest_point(self._mesh, q.astype(np.float64))
        return pts, tri.astype(np.int64)


class SegmentTester:
    """Segment occlusion against a fixed mesh, with Embree through embreex (no trimesh, no
    open3d): the same test as :meth:`RayCaster.segment_blocked`. vertices: (V, 3); faces:
    (F, 3)."""

    def __init__(self, vertices: np.ndarray, faces: np.ndarray):
        from embreex import rtcore_scene
        from embreex.mesh_construction import TriangleMesh

        tri = np.asarray(vertices, dtype=np.float32)[np.asarray(faces, dtype=np.int64)]
        if len(tri) == 0:
            raise InputError("cannot cast rays against a mesh without faces")
        self._scene = rtcore_scene.EmbreeScene()
        TriangleMesh(self._scene, np.ascontiguousarray(tri))

    def segment_blocked(self, origins: np.ndarray, targets: np.ndarray, eps: float = 1e-4) -> np.ndarray:
        """(R,) bool: the segment origin -> target hits the mesh strictly between its ends
        (the ray starts at ``eps`` of the segment and ends at 1 - ``eps``)."""
        origins = np.asarray(origins, dtype=np.float64).reshape(-1, 3)
        d = np.asarray(targets, dtype=np.float64).reshape(-1, 3) - origins
        out = np.empty(len(origins), dtype=bool)
        chunk = 2_000_000
        for a in range(0, len(origins), chunk):
            b = min(a + chunk, len(origins))
            start = np.ascontiguousarray(origins[a:b] + eps * d[a:b], dtype=np.float32)
            ray = np.ascontiguousarray(d[a:b], dtype=np.float32)
            reach = np.full(b - a, 1.0 - 2 * eps, np.float32)
            out[a:b] = self._scene.run(start, ray, dists=reach, query="OCCLUDED") >= 0
        return out


@functools.cache
def embreex_status() -> tuple[bool, str]:
    """(usable, message): whether embreex (Embree's Python binding) imports here."""
    try:
        from embreex import rtcore_scene  # noqa: F401
    except (ImportError, OSError) as e:  # pragma: no cover - depends on the machine
        return False, str(e)
    return True, "ok"
