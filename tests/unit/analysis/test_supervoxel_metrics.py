"""The four Pub3 supervoxel metrics on hand-made label images with known values, and their
3-D versions on point grids."""

import math

import numpy as np
import pytest

from cpo.analysis.supervoxel_metrics import (
    boundary_map,
    boundary_recall,
    compactness,
    contour_density,
    metrics_2d,
    metrics_3d,
    undersegmentation_error,
)
from cpo.core.errors import InputError


def halves(h=4, w=4, at=2):
    img = np.zeros((h, w), np.int64)
    img[:, at:] = 1
    return img


def test_boundary_pixels_are_two_wide_and_contour_density():
    b = boundary_map(halves())
    assert b[:, 1].all() and b[:, 2].all() and b.sum() == 8
    assert contour_density(halves()) == pytest.approx(8 / (2 * 16))
    assert contour_density(np.zeros((4, 4))) == 0.0


def test_compactness_of_a_square_and_of_two_rectangles():
    assert compactness(np.zeros((4, 4))) == pytest.approx(math.pi / 4)  # A 16, L 16
    assert compactness(halves()) == pytest.approx(4 * math.pi * 8 / 12**2)  # each 4 x 2: A 8, L 12
    line = np.arange(10).reshape(1, 10)  # ten one-pixel supervoxels: A 1, L 4
    assert compactness(line) == pytest.approx(4 * math.pi / 16)


def test_undersegmentation_error():
    gt = halves()
    assert undersegmentation_error(gt, gt) == 0.0
    assert undersegmentation_error(gt, np.zeros((4, 4))) == pytest.approx(1.0)  # min(8, 8) for each half
    shifted = halves(at=3)  # 12 + 4 pixels: min(8, 4) + min(4, 8) + min(4, 0)
    assert undersegmentation_error(gt, shifted) == pytest.approx(8 / 16)


def test_boundary_recall_within_two_pixels():
    gt = halves(3, 10, 5)  # boundary columns 4 and 5
    sv = halves(3, 10, 8)  # boundary columns 7 and 8
    assert boundary_recall(gt, sv) == pytest.approx(0.5)  # column 5 is 2 px from 7; column 4 is 3 px away
    assert boundary_recall(gt, sv, eps=3) == 1.0
    assert boundary_recall(gt, gt) == 1.0 and boundary_recall(gt, np.zeros_like(gt)) == 0.0


def test_pixels_without_depth_are_left_out():
    gt, sv = halves(4, 6, 3), halves(4, 6, 3)
    valid = np.ones((4, 6), bool)
    valid[:, 2:4] = False  # a gap between the two halves
    assert not boundary_map(gt, valid).any()
    m = metrics_2d(gt, sv, valid)
    assert m["ue"] == 0.0 and m["contour_density"] == 0.0 and m["recall"] == 1.0 and m["supervoxels"] == 2
    # each half is now 4 x 2 with its border on the gap: A 8, L 12
    assert m["compactness"] == pytest.approx(4 * math.pi * 8 / 144)


def test_unassigned_points_are_one_segment_of_their_own():
    gt = halves()
    sv = gt.copy()
    sv[0, 0] = -1
    assert undersegmentation_error(gt, sv) == 0.0  # inside one ground-truth segment
    assert boundary_map(sv)[0, 0] and metrics_2d(gt, sv)["supervoxels"] == 2


def test_bad_input_is_refused():
    with pytest.raises(InputError, match="differ in shape"):
        metrics_2d(np.zeros((2, 2)), np.zeros((3, 3)))
    with pytest.raises(InputError, match="no valid pixel"):
        compactness(np.zeros((2, 2)), np.zeros((2, 2), bool))


def _grid(nx, ny, step=0.01):
    x, y = np.meshgrid(np.arange(nx) * step, np.arange(ny) * step)
    return np.stack([x.ravel(), y.ravel(), np.zeros(x.size)], axis=1)


def test_3d_metrics_on_a_plane():
    pts = _grid(60, 60)
    gt = (pts[:, 0] >= 0.3).astype(np.int64)
    m = metrics_3d(pts, gt, gt)
    assert m["recall"] == 1.0 and m["ue"] == 0.0 and m["h"] == pytest.approx(0.01)
    # two point columns on the boundary (and a few edge points whose 8 neighbours reach 2 h)
    assert m["contour_density"] == pytest.approx(2 * 60 / (2 * 3600), rel=0.05)
    shifted = (pts[:, 0] >= 0.34).astype(np.int64)  # 4 columns off: beyond eps = 2 h
    assert metrics_3d(pts, gt, shifted)["recall"] < 0.05  # only edge points whose neighbours reach further
    assert metrics_3d(pts, gt, shifted, eps=0.05)["recall"] == 1.0


def test_3d_compactness_of_a_square_a_disk_and_a_strip():
    rng = np.random.default_rng(0)  # uniform random points: the area estimate is unbiased for them

    def q(xy):
        pts = np.c_[xy, np.zeros(len(xy))]
        z = np.zeros(len(pts), np.int64)
        return metrics_3d(pts, z, z)["compactness"]

    sq = rng.random((20_000, 2))
    assert q(sq) == pytest.approx(0.955, abs=0.05)
    assert q(sq[np.linalg.norm(sq - 0.5, axis=1) < 0.5]) == pytest.approx(1.0, abs=0.05)
    assert q(rng.random((20_000, 2)) * [4.0, 1.0]) == pytest.approx(0.45, abs=0.04)
