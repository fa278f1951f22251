"""What the result pictures show: floor plans of scenes, labels that do not overlap, units."""

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import pytest

import cpo
from cpo.analysis.pictures import _plan_columns, _views, draw_3d, draw_top


def test_a_floor_plan_colours_each_column_by_what_most_of_it_is():
    xy = np.array([[0, 0], [0, 0], [0, 0], [1, 0], [1, 0], [2, 0]], float)
    views = np.array([0, 2, 3, 1, 0, 5])
    cols, cls = _plan_columns(xy, views)
    assert cols.tolist() == [[0, 0], [1, 0], [2, 0]]
    assert cls.tolist() == [2, 1, 2]  # 2+ twice of three; a tie goes to the higher class; one sample seen 5 times


def _labels(ax):
    """The camera numbers' labels ("1", "2,4"): the axes' texts made of digits and commas."""
    return [t.get_text() for t in ax.texts if t.get_text().replace(",", "").isdigit()]


def test_cameras_at_one_mount_share_a_label_and_axes_have_units():
    inst = cpo.instance("car-S")
    r = cpo.solve(inst, n=3, method="greedy")
    pose = r.cameras[0].pose_id
    twin = next(p for p in range(inst.n_poses) if inst.position_of_pose[p] == inst.position_of_pose[pose] and p != pose)
    cams = [*r.cameras, *inst.cameras([twin])]
    fig, (ax, ax3) = plt.subplots(1, 2, subplot_kw={}, figsize=(10, 5))
    draw_top(ax, inst, cams, _views(inst, cams), "t")
    groups = [[int(k) for k in t.split(",")] for t in _labels(ax)]
    assert sorted(k for g in groups for k in g) == [1, 2, 3, 4]  # every camera numbered once
    assert any({1, 4} <= set(g) for g in groups)  # the two at one mount in one label
    assert ax.get_xlabel() == "x (m)" and ax.get_ylabel() == "y (m)"
    assert "vehicle front" in [t.get_text() for t in ax.texts]  # cpo's parametric car faces +x
    pts = np.stack([inst.column("points", c) for c in "xy"], axis=1)
    lo, hi = ax.get_xlim()
    assert lo <= pts[:, 0].min() and hi >= pts[:, 0].max() and hi - lo < 1.3 * np.ptp(pts[:, 0])  # cropped
    fig.delaxes(ax3)
    ax3 = fig.add_subplot(1, 2, 2, projection="3d")
    draw_3d(ax3, inst, cams, _views(inst, cams))
    z = np.asarray(inst.column("points", "z"))
    assert ax3.get_zlim()[1] < z.max() + 0.5 * np.ptp(pts[:, 0])  # flat: not a cube around the ground
    plt.close(fig)


def test_a_thesis_picture_is_in_voxels():
    inst = cpo.instance("car-S", profile="thesis")
    r = cpo.solve(inst, n=2, method="greedy")
    fig, ax = plt.subplots()
    draw_top(ax, inst, list(r.cameras), _views(inst, list(r.cameras)), "t")
    assert ax.get_xlabel() == f"x (voxels of {inst.meta['frame']['metres_per_unit']:.3g} m)"  # car-S: 0.522 m
    assert "vehicle front" not in [t.get_text() for t in ax.texts]  # a thesis grid does not say where it is
    plt.close(fig)


def test_a_front_given_to_the_source_is_marked_and_must_be_horizontal():
    inst = cpo.instance("car-S", profile="thesis", front="-z")  # thesis grids: y up, x and z across
    assert inst.meta["source_params"]["front"] == "-z"
    r = cpo.solve(inst, n=2, method="greedy")
    fig, ax = plt.subplots()
    draw_top(ax, inst, list(r.cameras), _views(inst, list(r.cameras)), "t")
    assert "vehicle front" in [t.get_text() for t in ax.texts]
    (arrow,) = [a for a in ax.texts if a.get_text() == "" and hasattr(a, "xyann")]
    d = np.subtract(arrow.xy, arrow.xyann)  # in axes fractions: the plot's second axis is z here
    assert ax.get_ylabel().startswith("z") and d[0] == 0 and d[1] < 0
    plt.close(fig)
    with pytest.raises(cpo.InputError, match="up axis; expected a horizontal one"):
        cpo.instance("car-S", profile="thesis", front="+y")
    with pytest.raises(cpo.InputError, match="front: expected one of"):
        cpo.instance("car-S", front="ahead")


def test_floor_plan_cells_follow_the_sampling():
    from cpo.analysis.pictures import _cell_sizes

    g = np.stack(np.meshgrid(np.arange(10) * 0.5, np.arange(6) * 0.5, indexing="ij"), axis=-1).reshape(-1, 2)
    rnd = np.random.default_rng(1).uniform([10.0, 0.0], [12.0, 2.5], size=(2000, 2))  # dense random samples
    sizes = _cell_sizes(np.concatenate([g, rnd]))
    assert np.allclose(sizes[: len(g) - 12], 0.5)  # the grid's spacing (away from the random block)
    assert np.median(sizes[len(g) :]) < 0.1  # dense random samples get small squares, not the grid's
