"""The thesis's simulated car / van / truck / bus come out with the thesis's exact counts."""

import numpy as np
import pytest

from cpo.generators.simulated import bowl_parameters, simulated_thesis_instance, simulated_vehicle

N = {  # thesis-simulated-vehicles.md section 0.5
    "S": {"car": 75, "van": 103, "truck": 82, "bus": 117},
    "M": {"car": 171, "van": 201, "truck": 160, "bus": 237},
    "L": {"car": 607, "van": 667, "truck": 584, "bus": 837},
    "H": {"car": 1307, "van": 1541, "truck": 1272, "bus": 1797},
}
J = {"S": 323, "M": 531, "L": 1649, "H": 3362}
COVERABLE = {"S": 301, "M": 506, "L": 1593, "H": 3252}
COV_MIN = {"S": 45, "M": 74, "L": 230, "H": 470}


@pytest.mark.parametrize("size", ["S", "M", "L", "H"])
@pytest.mark.parametrize("shape", ["car", "van", "truck", "bus"])
def test_candidate_counts(shape, size):
    v = simulated_vehicle(shape, size)
    assert len(v.positions) == N[size][shape]
    assert v.occupancy.sum() == N[size][shape]  # no two plates overlap
    assert len(np.unique(v.positions, axis=0)) == len(v.positions)


def test_closed_forms():
    for size in "SMLH":
        v = simulated_vehicle("car", size)
        L, W, H = v.dims.length, v.dims.width, v.dims.height
        nb = (H - 1) // 2
        T = -(-L // 3)
        T += T % 2 == 0
        assert len(v.positions) == 2 * nb * (L + 2 * (W - 2) + T) + (W - 2) * (T - 2)
        bus = simulated_vehicle("bus", size)
        assert len(bus.positions) == 2 * (H - 1) * (L + W - 2) + (W - 2) * (L - 2)


def test_first_plate_order():
    v = simulated_vehicle("car", "S")
    # indices 0-17: body-left, x = 28, y = 2 + i // 9, z = 26 + i % 9
    for i in range(18):
        assert tuple(v.positions[i]) == (28, 2 + i // 9, 26 + i % 9)
    assert tuple(v.normals[0]) == (-1, 0, 0)


@pytest.mark.parametrize("size, per_slope", [("S", 12), ("M", 20), ("L", 66), ("H", 204)])
def test_van_slopes_keep_the_rear_sign_bug(size, per_slope):
    v = simulated_vehicle("van", size)
    n = v.normals
    roof = np.all(n == (0.0, 0.92, 0.0), axis=1)
    front = (n[:, 1] > 0) & (n[:, 2] < 0) & ~roof
    rear = (n[:, 1] < 0) & (n[:, 2] < 0)  # points down and forward: into the van, as coded
    assert front.sum() == per_slope and rear.sum() == per_slope
    assert np.allclose(n[front][0] * [1, 1, -1], n[rear][0] * [1, -1, -1])


def test_bowl_parameters():
    got = [(b["top_radius"], b["ground_radius"], b["height"]) for b in map(bowl_parameters, "SMLH")]
    assert got == [(23, 17, 4), (28, 22, 5), (43, 37, 10), (59, 53, 14)]


@pytest.mark.parametrize("size", ["S", "M", "L", "H"])
def test_points_and_filters(size):
    inst = simulated_thesis_instance("car", size)
    c = inst.summary()
    assert c["n_points"] == J[size]
    assert c["n_coverable_points"] == COVERABLE[size]
    assert inst.meta["params"]["cov_min"] == COV_MIN[size]
    # roof voxels (normal (0, 0.92, 0)) count as positions but never give a pose
    roof = np.nonzero(np.isclose(inst.column("positions", "ny"), 0.92))[0]
    assert len(roof) > 0 and not np.isin(inst.column("poses", "position_id"), roof).any()


def test_strict_plane_test_matches_the_original_count():
    """The spec: 499 accepted poses at S with a strict test."""
    from cpo.generators.simulated import SimulatedParams

    inst = simulated_thesis_instance("car", "S", SimulatedParams(on_plane="outside"))
    assert inst.n_poses == 499
