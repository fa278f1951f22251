"""Sizes are counted, and refused when absurd, before anything is allocated: orientation
grids, rotation crosses, scene mount regions."""

import itertools

import pytest

import cpo
from cpo.core.errors import InputError
from cpo.generators.orientations import MAX_ORIENTATIONS, OrientationSpec, ThesisCross


@pytest.mark.parametrize(
    ("yaw_range", "yaw_step", "pmin", "pmax", "pstep"),
    [(60, 15, 10, 70, 15), (180, 7, 10, 70, 15), (200, 1, -90, 90, 1), (37, 5.5, 3, 71, 4.3), (0, 3, 0, 0, 1)],
)
def test_the_count_is_the_grids_length(yaw_range, yaw_step, pmin, pmax, pstep):
    spec = OrientationSpec(yaw_range, yaw_step, pmin, pmax, pstep)
    assert spec.count() == len(spec.grid()[0])


def test_absurd_grids_are_refused_without_allocating(monkeypatch):
    import cpo.generators.orientations as o

    def no_grid(*_a):
        raise AssertionError("the grid was made before the refusal")

    monkeypatch.setattr(o, "yaw_pitch_grid", no_grid)
    for step in (1e-6, 1e-3):  # 600 M / 600 k yaws (4.8 GB / 4.8 MB of offsets)
        with pytest.raises(cpo.InputError, match=r"orientations per mount; at most 100,000"):
            OrientationSpec(yaw_step_deg=step)
    whole = OrientationSpec(yaw_range_deg=180, yaw_step_deg=1, pitch_min_deg=-90, pitch_max_deg=89, pitch_step_deg=1)
    assert whole.count() == 64_800 <= MAX_ORIENTATIONS


def test_thesis_rotation_steps_beyond_a_full_turn_are_refused():
    for steps, step in itertools.product((73, 1_000_000), (5.0,)):
        with pytest.raises(cpo.InputError, match=r"rotation steps: expected 0\.\.72 steps of 5 deg"):
            ThesisCross(step, steps)
    with pytest.raises(cpo.InputError, match="rotation steps"):
        cpo.instance("car-S", profile="thesis", steps=1_000_000)
    assert ThesisCross(5.0, 72).count == 289


def test_scene_mount_regions_are_counted_before_sampling():
    from cpo.generators.scene_spec import MAX_MOUNTS, MountRegion

    with pytest.raises(cpo.InputError, match=r"10,000,000 mounts; at most 1,000,000 per region"):
        MountRegion(count=10_000_000, name="ceiling")
    with pytest.raises(cpo.InputError, match=r"mounts; at most"):  # a 10 x 10 m patch every 1 mm
        MountRegion(sampling="regular", spacing_m=0.001, u=(10, 0, 0), v=(0, 10, 0))
    ok = MountRegion(sampling="regular", spacing_m=0.5, u=(10, 0, 0), v=(0, 10, 0))
    assert ok.planned() == 21 * 21 <= MAX_MOUNTS


def test_scene_orientations_per_mount_are_capped():
    from cpo.generators.scene_spec import OrientationSampling

    with pytest.raises(cpo.InputError, match=r"1,000,000,000 orientations per mount; at most 100,000"):
        OrientationSampling(kind="random", count=10**9)
    assert OrientationSampling(kind="random", count=100_000).per_mount == 100_000


def test_more_cameras_than_the_instance_holds_are_refused_before_solving():
    import numpy as np
    import scipy.sparse as sp

    a = sp.random(20, 12, density=0.3, random_state=np.random.default_rng(0), format="csc") > 0
    inst = cpo.Instance.from_matrix(a, positions=np.repeat(np.arange(6), 2), name="tiny")
    with pytest.raises(cpo.InputError, match=r"n = 7 cameras: tiny has 6 mounts .* at most n = 6"):
        cpo.solve(inst, n=7, method="greedy-lazy")  # one camera per mount
    with pytest.raises(cpo.InputError, match=r"13 cameras: tiny has 12 candidate poses"):
        cpo.solve(inst, n=13, method="greedy")  # the thesis's greedy: several per mount
    relaxed = cpo.solve(inst, n=12, method="greedy")
    assert len(relaxed.cameras) == 12 and relaxed.params["one_per_position"] is False
    assert len(cpo.solve(inst, cpo.MaxCoverage(n=12, one_per_position=False), method="highs").cameras) == 12
    at_most = cpo.solve(inst, cpo.MaxCoverage(n=50, exact_n=False), method="greedy-lazy")
    assert at_most.verified and len(at_most.cameras) <= 6


@pytest.mark.parametrize(
    ("fmt", "text", "said"),
    [
        ("rail", "1000 1000000000000\n1 1 1\n", "announces 1,000,000,000,000 columns, but the file holds only 5"),
        ("gecco", "500000000 500000000\n1 2\n", "announces 500,000,000 rows, but the file holds only 4 numbers"),
        ("orlib", "3 99999999999999999999999\n1 2 1\n", "a number beyond 64-bit integers"),
    ],
)
def test_set_cover_headers_are_checked_against_the_file_before_allocating(tmp_path, fmt, text, said):
    from cpo.instances.orlib import read_set_cover

    (tmp_path / "f.txt").write_text(text)
    with pytest.raises(InputError, match=said):
        read_set_cover(tmp_path / "f.txt", fmt)


def test_a_gzip_bomb_is_refused_while_it_is_read(tmp_path, monkeypatch):
    import gzip

    from cpo.core.errors import ResourceError
    from cpo.instances.orlib import read_set_cover

    monkeypatch.setenv("CPO_MAX_MEMORY", "100M")
    with gzip.open(tmp_path / "bomb.txt.gz", "wb") as f:
        for _ in range(40):
            f.write(b"1 " * 500_000)  # 40 MB of text in a file of about 40 kB
    assert (tmp_path / "bomb.txt.gz").stat().st_size < 200_000
    with pytest.raises(ResourceError, match=r"more than 4\.0 MiB of text decompressed"):
        read_set_cover(tmp_path / "bomb.txt.gz", "orlib")
