"""The thesis profile reproduces the thesis's counts (spec section 3) on all 12 grids."""

import numpy as np
import pytest

from cpo.generators.thesis import ThesisParams, thesis_model
from cpo.generators.thesis_grid import WORLD_XZ, place_in_world

# file: (occupied, boundary, N, J), spec section 3
REFERENCE = {
    "bulldoser_32": (2093, 2597, 2403, 334),
    "JCP_32": (1685, 2455, 2357, 330),
    "Mining_Truck_32": (6388, 7330, 6698, 405),
    "Scraper_32": (1275, 2075, 1943, 294),
    "bulldoser_64": (9191, 13220, 11979, 1366),
    "JCP_64": (7694, 11325, 10130, 1345),
    "Mining_Truck_64": (29612, 39505, 35160, 1595),
    "Scraper_64": (9419, 12365, 10962, 1324),
    "bulldoser_128": (83290, 40026, 36246, 1084),
    "JCP_128": (73248, 30108, 26588, 1077),
    "Mining_Truck_128": (369220, 108352, 91023, 1289),
    "Scraper_128": (80234, 42173, 36545, 1050),
}
TRANSLATION = {
    "bulldoser_32": (54, 0, 45),
    "JCP_32": (45, 0, 53),
    "Mining_Truck_32": (45, 0, 47),
    "Scraper_32": (45, 0, 55),
    "bulldoser_64": (107, 0, 89),
    "JCP_64": (89, 0, 105),
    "Mining_Truck_64": (89, 0, 93),
    "Scraper_64": (89, 0, 109),
    "bulldoser_128": (214, 0, 178),
    "JCP_128": (177, 0, 210),
    "Mining_Truck_128": (177, 0, 186),
    "Scraper_128": (177, 0, 217),
}
COV_MIN = {
    "bulldoser_32": 46,
    "JCP_32": 46,
    "Mining_Truck_32": 56,
    "Scraper_32": 41,
    "bulldoser_64": 191,
    "JCP_64": 188,
    "Mining_Truck_64": 223,
    "Scraper_64": 185,
    "bulldoser_128": 151,
    "JCP_128": 150,
    "Mining_Truck_128": 180,
    "Scraper_128": 147,
}


@pytest.mark.parametrize("stem", list(REFERENCE))
def test_reference_counts(thesis_grid, stem):
    occ = thesis_grid(stem)
    model, info = thesis_model(occ)
    occupied, boundary, n, j = REFERENCE[stem]
    assert info["counts"]["n_occupied"] == occupied
    assert info["counts"]["n_boundary"] == boundary
    assert model.n_positions == n
    assert len(model.points) == j
    assert model.cov_min == COV_MIN[stem]
    assert tuple(info["frame"]["translation"]) == TRANSLATION[stem]


def test_normals_are_sobel_over_198(thesis_grid):
    model, _ = thesis_model(thesis_grid("JCP_32"))
    g = model.normals * 198.0
    assert np.allclose(g, np.round(g), atol=1e-9)  # integer Sobel values / 198
    lengths = np.linalg.norm(model.normals, axis=1)
    assert lengths.max() < 1.2 and (lengths == 0).mean() > 0.1  # not normalized, many zeros
    vertical = (model.normals[:, 0] == 0) & (model.normals[:, 2] == 0) & (np.abs(model.normals[:, 1]) == 1)
    assert not vertical.any()


def test_positions_in_scan_order(thesis_grid):
    model, _ = thesis_model(thesis_grid("bulldoser_32"))
    p = model.positions
    key = p[:, 2] * 1e6 + p[:, 1] * 1e3 + p[:, 0]  # z outer, y, x inner
    assert np.all(np.diff(key) > 0)


def test_points_outside_dilated_and_on_bowl(thesis_grid):
    occ = thesis_grid("Scraper_32")
    model, info = thesis_model(occ)
    world = place_in_world(occ, WORLD_XZ[32])
    q = model.points.astype(int)
    assert not world.dilated[q[:, 2], q[:, 1], q[:, 0]].any()
    assert (q[:, 1] < info["params"]["bowl_height"]).all()
    assert info["counts"]["n_bowl_points"] == 5869


def test_parameter_validation():
    from cpo.core.errors import InputError

    for bad in (
        {"n_cameras": 0},
        {"step_deg": 0},
        {"frustum": (1, -1, 1)},
        {"subsample": 0},
        {"tol": -1},
        {"on_plane": "maybe"},
        {"cov_min": -3},
    ):
        with pytest.raises(InputError):
            ThesisParams(**bad)


def test_non_cubic_grid_is_refused():
    from cpo.core.errors import InputError

    with pytest.raises(InputError, match="cubic grid of size 32, 64, 128 or 256"):
        thesis_model(np.ones((10, 12, 10), bool))


def test_single_precision_bowl_decides_the_mining_trucks_edge_points(thesis_grid):
    """The thesis's C++ evaluated the bowl in float: for Mining_Truck_32 that gives 8,089
    bowl points (8,085 in double precision) and, with them, other sampled points; both
    subsample to J = 405."""
    occ = thesis_grid("Mining_Truck_32")
    single, info32 = thesis_model(occ)
    double, info64 = thesis_model(occ, ThesisParams(bowl_float32=False))
    assert (info32["counts"]["n_bowl_points"], info64["counts"]["n_bowl_points"]) == (8089, 8085)
    assert len(single.points) == len(double.points) == 405
    assert not np.array_equal(single.points, double.points)
    assert info32["params"]["bowl_float32"] and not info64["params"]["bowl_float32"]
