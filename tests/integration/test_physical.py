"""The physical profile: metric mounts on the surface, a real camera, true occlusion."""

import math

import numpy as np
import pytest
import trimesh

from cpo.core.errors import InputError
from cpo.core.params import apply_overrides
from cpo.generators.camera_model import CameraModel
from cpo.generators.control_points import PointsSpec, Zone, control_points
from cpo.generators.physical import MountSpec, OrientationSpec, PhysicalParams, physical_from_mesh
from cpo.generators.raycast import RayCaster
from cpo.generators.synthetic import vehicle_mesh


def _box_vehicle(size=(2.0, 2.0, 2.0)):
    m = trimesh.creation.box(extents=size)
    m.apply_translation([0, 0, size[2] / 2])
    return m


OPEN = {"cov_min": 0, "self_max_fraction": 1.0}


def test_mounts_on_a_cube():
    inst = physical_from_mesh(_box_vehicle(), apply_overrides(PhysicalParams(), {"mounts.spacing_m": 0.5, **OPEN}))
    pos = np.stack([inst.column("positions", c) for c in "xyz"], axis=1)
    nrm = np.stack([inst.column("positions", c) for c in ("nx", "ny", "nz")], axis=1)
    assert np.allclose(np.linalg.norm(nrm, axis=1), 1.0)
    # every normal is one of the outward face normals of the cube, and the camera sits 2 cm in front of that face
    assert np.allclose(np.abs(nrm).max(axis=1), 1.0)
    on_face = np.abs(np.sum(pos * nrm, axis=1) - np.where(nrm[:, 2] > 0.5, 2.0, 1.0))
    assert np.all(on_face < 0.02 + 1e-6)
    assert (pos[:, 2] >= 0.3).all() and (nrm[:, 2] > -0.6).all()  # no mounts under the vehicle


def test_point_behind_the_vehicle_is_occluded():
    cam = CameraModel("fisheye", hfov_deg=360, near_m=0.0, far_m=30)  # sees all around: only the box hides
    params = PhysicalParams(
        camera=cam,
        mounts=MountSpec(spacing_m=0.5),
        cov_min=0,
        self_max_fraction=1.0,
        orientations=OrientationSpec(yaw_range_deg=0, pitch_min_deg=0, pitch_max_deg=0),
        points=PointsSpec(layout="ring", spacing_m=1.0, inner_m=2.0, outer_m=3.0),
    )
    inst = physical_from_mesh(_box_vehicle(), params)
    pts = np.stack([inst.column("points", c) for c in "xyz"], axis=1)
    front = inst.column("poses", "nx") > 0.99  # cameras on the +x face looking along +x
    assert front.any()
    seen = np.asarray(inst.visibility[:, np.nonzero(front)[0]].sum(axis=1)).ravel() > 0
    assert seen[pts[:, 0] > 3.0].all()  # in front: seen
    assert not seen[pts[:, 0] < -3.0].any()  # straight behind the box: hidden by it
    free = physical_from_mesh(_box_vehicle(), apply_overrides(params, {"occlusion": False}))
    seen_free = np.asarray(free.visibility[:, np.nonzero(front)[0]].sum(axis=1)).ravel() > 0
    assert seen_free[pts[:, 0] < -3.0].all()  # only occlusion hides them


def _compare(a, b):
    """Coverage of each candidate pose in a is a subset of that in b (same candidates)."""
    ca, cb = a.column("poses", "candidate_id"), b.column("poses", "candidate_id")
    assert np.array_equal(ca, cb)
    A = a.visibility.toarray()
    B = b.visibility.toarray()
    return bool((~A | B).all()), int(A.sum()), int(B.sum())


def test_occlusion_never_adds_coverage():
    mesh = vehicle_mesh("dozer")
    base = apply_overrides(PhysicalParams(), {"mounts.spacing_m": 0.5, **OPEN})
    with_occ = physical_from_mesh(mesh, base)
    without = physical_from_mesh(mesh, apply_overrides(base, {"occlusion": False}))
    subset, n_a, n_b = _compare(with_occ, without)
    assert subset and n_a < n_b


def test_wider_fov_never_loses_coverage():
    mesh = vehicle_mesh("car")
    base = apply_overrides(PhysicalParams(), {"mounts.spacing_m": 0.6, **OPEN})
    narrow = physical_from_mesh(mesh, apply_overrides(base, {"camera.hfov_deg": 60, "camera.vfov_deg": 45}))
    wide = physical_from_mesh(mesh, apply_overrides(base, {"camera.hfov_deg": 90, "camera.vfov_deg": 60}))
    subset, n_a, n_b = _compare(narrow, wide)
    assert subset and n_a < n_b
    fish = physical_from_mesh(mesh, apply_overrides(base, {"camera.model": "fisheye", "camera.hfov_deg": 190}))
    assert _compare(wide, fish)[0]


def test_weights_from_zones():
    spec = PointsSpec(
        layout="ring",
        spacing_m=0.5,
        outer_m=4.0,
        zones=(Zone("band", 3.0, dmin=0.0, dmax=1.0), Zone("box", 0.5, xmin=3.0)),
    )
    pts, w = control_points(spec, (2.0, 1.0), 2.0)
    d = np.hypot(np.maximum(np.abs(pts[:, 0]) - 2, 0), np.maximum(np.abs(pts[:, 1]) - 1, 0))
    assert np.all(w[(d <= 1.0) & (pts[:, 0] < 3.0)] == 3.0)
    assert np.all(w[pts[:, 0] >= 3.0] == 0.5)  # later zones override
    assert np.all(w[(d > 1.0) & (pts[:, 0] < 3.0)] == 1.0)
    assert np.all(pts[:, 2] == 0) and d.min() > 0 and d.max() <= 4.0
    assert Zone.parse("band:0,1:3") == Zone("band", 3.0, dmin=0.0, dmax=1.0, name="band:0,1:3")
    with pytest.raises(InputError):
        Zone.parse("circle:1:2")


def test_bowl_points():
    pts, _w = control_points(PointsSpec(layout="bowl", spacing_m=0.5, ground_radius_m=6, top_radius_m=8), (2, 1), 2.0)
    ground = pts[pts[:, 2] == 0]
    wall = pts[pts[:, 2] > 0]
    assert np.hypot(ground[:, 0], ground[:, 1]).max() <= 6.0 and len(wall) > 0
    r = np.hypot(wall[:, 0], wall[:, 1])
    assert r.min() >= 6.0 - 1e-9 and r.max() <= 8.0 + 1e-9 and wall[:, 2].max() < 1.5 + 1e-9


def test_intrinsics_give_an_asymmetric_view():
    cam = CameraModel(intrinsics=(500.0, 500.0, 200.0, 240.0, 800.0, 480.0))
    left, right, down, up = cam.tangent_bounds()
    assert math.isclose(left, 0.4) and math.isclose(right, 1.2) and math.isclose(down, 0.48)
    assert math.isclose(up, 0.48)
    with pytest.raises(InputError):
        CameraModel(intrinsics=(500.0, 500.0, 900.0, 240.0, 800.0, 480.0))


@pytest.mark.parametrize(
    "bad",
    [
        {"camera.hfov_deg": 0},
        {"camera.near_m": 5, "camera.far_m": 1},
        {"camera.model": "orthographic"},
        {"mounts.spacing_m": -1},
        {"orientations.yaw_step_deg": 0},
        {"points.layout": "spiral"},
        {"self_max_fraction": 2},
        {"n_cameras": 0},
        {"camera.wat": 1},
        {"camera.far_m": "far"},
    ],
)
def test_nonsense_parameters(bad):
    with pytest.raises(InputError):
        apply_overrides(PhysicalParams(), bad)


def test_ray_backends_agree():
    mesh = vehicle_mesh("dozer")
    a = RayCaster(mesh.vertices, mesh.faces, backend="open3d")
    b = RayCaster(mesh.vertices, mesh.faces, backend="embree")
    rng = np.random.default_rng(2)
    o = rng.uniform([-6, -6, 0], [6, 6, 4], size=(3000, 3))
    t = rng.uniform([-6, -6, 0], [6, 6, 0.2], size=(3000, 3))
    ba, bb = a.segment_blocked(o, t), b.segment_blocked(o, t)
    assert ba.mean() > 0.1 and (ba == bb).mean() > 0.995
    ha, hb = a.first_hit(o, t - o), b.first_hit(o, t - o)
    both = np.isfinite(ha) & np.isfinite(hb)
    assert np.allclose(ha[both], hb[both], atol=1e-4)
