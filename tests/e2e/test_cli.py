"""The command line: building instances from names and files, and clear errors."""

import json
import subprocess
import sys

import numpy as np
import pytest
import trimesh

from cpo.cli import main
from cpo.generators.voxel_io import write_vtk


def test_list(capsys):
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    for name in (
        "bulldozer-128",
        "jcb-32",
        "mining-truck-256",
        "tractor-scraper-64",
        "pub1-excavator",
        "car-M",
        "bus-H",
        "dozer",
    ):
        assert name in out


def test_instance_from_voxel_file(tmp_path, capsys):
    occ = np.zeros((32, 32, 32), bool)
    occ[10:22, 0:8, 4:28] = True  # a box standing on the ground, long along x
    f = write_vtk(tmp_path / "box.vtk", occ)
    rc = main(["instance", "--voxels", str(f), "--profile", "thesis", "--out", str(tmp_path / "out"), "--json"])
    assert rc == 0
    info = json.loads(capsys.readouterr().out)
    assert info["counts"]["n_points"] > 0 and info["counts"]["n_poses"] > 0
    assert (tmp_path / "out" / "box-thesis" / "meta.json").is_file()
    rc = main(["instance", "--voxels", str(f), "--length", "5", "--spacing", "0.5", "--out", str(tmp_path / "out")])
    assert rc == 0
    out = capsys.readouterr().out
    assert "profile=physical" in out and "box-physical" in out and "time (s)" in out


def test_instance_from_mesh_file(tmp_path, capsys):
    m = trimesh.creation.box(extents=(4.0, 1.5, 2.0))
    f = tmp_path / "van.stl"
    m.export(f)
    rc = main(
        [
            "instance",
            "--mesh",
            str(f),
            "--up",
            "y",
            "--length",
            "4",
            "--spacing",
            "0.5",
            "--hfov",
            "120",
            "--out",
            str(tmp_path / "o"),
            "--name",
            "myvan",
        ]
    )
    assert rc == 0
    meta = json.loads((tmp_path / "o" / "myvan" / "meta.json").read_text())
    assert meta["params"]["camera"]["hfov_deg"] == 120 and meta["source"]["mesh_report"]["watertight"]


@pytest.mark.parametrize(
    "args, message",
    [
        (["instance", "--voxels", "{tmp}/missing.vtk"], "no such file"),
        (["instance", "--voxels", "{tmp}/bad.vtk"], "truncated"),
        (["instance", "--mesh", "{tmp}/bad.obj"], "no faces"),
        (["instance", "nonsense-7"], "unknown instance"),
        (["instance", "car-S", "-s", "hfov=-3"], "camera: pinhole fields of view must be in (0, 180)"),
        (["instance", "car-S", "--set", "camera.hfov_deg"], "KEY=VALUE"),
        (["instance", "car-S", "--profile", "thesis", "--set", "steps=-2"], "steps"),
        # the method's seed on an instance whose randomness is its sampling, refused before the build
        (
            ["solve", "pub1-bulldozer", "--seed", "3"],
            "highs does not depend on it; this instance's randomness is its sampling (now seed 0): give -s seed=3",
        ),
        (["solve", "pub1-bulldozer", "-s", "seed=2", "--seed", "3", "--method", "greedy-position"], "(now seed 2)"),
    ],
)
def test_bad_input_exits_2_with_a_message(tmp_path, capsys, args, message):
    (tmp_path / "bad.vtk").write_bytes(
        b"# vtk DataFile Version 3.0\nt\nBINARY\nDATASET STRUCTURED_POINTS\n"
        b"DIMENSIONS 2 2 2\nPOINT_DATA 8\nSCALARS v unsigned_char\n"
        b"LOOKUP_TABLE default\n\x01"
    )
    (tmp_path / "bad.obj").write_bytes(b"v 0 0 0\n")
    argv = [a.replace("{tmp}", str(tmp_path)) for a in args] + ["--out", str(tmp_path / "o")]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and message in err and "Traceback" not in err
    left = [p.name for p in (tmp_path / "o").iterdir()] if (tmp_path / "o").exists() else []
    assert left in ([], [".locks"]), left  # no instance folder, half-written or not (only the builders' lock files)


def test_console_entry_point(tmp_path):
    r = subprocess.run(
        [sys.executable, "-m", "cpo", "instance", "car-S", "--profile", "thesis", "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr
    assert "n_points=323" in r.stdout and "car-S-thesis" in r.stdout


def test_version_names_the_release_and_the_revision(capsys):
    import re

    import cpo
    from cpo.core.provenance import git_revision

    with pytest.raises(SystemExit) as e:
        main(["--version"])
    assert e.value.code == 0
    out = capsys.readouterr().out.strip()
    assert out == f"cpo {cpo.__version__}" and cpo.__version__.startswith(cpo.RELEASE)
    rev = git_revision()
    if rev:  # run from a checkout: the revision is the PEP 440 local part
        assert re.fullmatch(re.escape(cpo.RELEASE) + r"\+g[0-9a-f]+(\.dirty)?", cpo.__version__)
        assert rev.split("-")[0] in cpo.__version__


def test_parsing_loads_no_layer_below_the_command_line():
    """--help, --version and a mistyped flag answer at once: the commands (and numpy, scipy,
    numba, Pyomo with them) load only when one runs."""
    import subprocess
    import sys

    code = (
        "import sys, cpo.cli; p = cpo.cli.build_parser(); p.parse_args(['solve', 'dozer', '-p', 'n=3']); "
        "heavy = sorted(m for m in ('numpy', 'scipy', 'numba', 'pyomo', 'cpo.cli.solve', 'cpo.cli.source', "
        "'cpo.models') "
        "if m in sys.modules); print(heavy)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]", out


def test_solve_lists_at_most_25_options():
    from cpo.cli import build_parser

    sub = next(a for a in build_parser()._actions if a.dest == "command").choices["solve"]
    listed = [a for a in sub._actions if a.option_strings and a.help != "==SUPPRESS=="]
    assert len(listed) <= 25, [a.option_strings for a in listed]


def test_the_flags_of_0_2_work_with_their_new_spelling_and_give_the_same_result(tmp_path, capsys):
    common = ["solve", "car-S", "--no-picture", "--no-scene", "--quiet", "--time-limit", "300"]
    old = [*common, "--solver", "ils", "--n", "3", "--at-most", "--solver-seed", "2", "--option", "restarts=5"]
    new = [*common, "--method", "ils", "-p", "n=3", "-p", "exact_n=false", "--seed", "2", "-o", "restarts=5"]
    assert main([*old, "--json", str(tmp_path / "old.json")]) == 0
    err = capsys.readouterr().err
    for flag, spelling in (("--solver", "--method ils"), ("--n", "-p n=3"), ("--at-most", "-p exact_n=false")):
        assert f"cpo: {flag} is deprecated" in err and f"write {spelling}" in err, err
    assert "--option" not in err  # the long name of -o, not deprecated
    assert main([*new, "--json", str(tmp_path / "new.json")]) == 0
    assert "deprecated" not in capsys.readouterr().err
    a, b = (json.loads((tmp_path / f"{w}.json").read_text()) for w in ("old", "new"))
    assert (a["method"], a["seed"], a["params"]["n"], a["params"]["restarts"]) == ("ils", 2, 3, 5)
    assert (a["objective"], a["selected"], a["params"]) == (b["objective"], b["selected"], b["params"])


def test_instance_parameters_by_short_name_dotted_key_or_old_flag_are_one_instance(tmp_path, capsys):
    runs = (["-s", "far=8"], ["-s", "camera.far_m=8"], ["--far", "8"])
    digests = set()
    for extra in runs:
        assert main(["instance", "car-S", "--profile", "physical", *extra, "--json", "-"]) == 0
        digests.add(json.loads(capsys.readouterr().out)["provenance"]["params_digest"])
    assert len(digests) == 1


def test_a_solve_of_a_built_instance_imports_only_what_it_uses(tmp_path):
    """`cpo solve` on a built instance with the default (matrix) path and --no-picture loads
    neither Pyomo nor open3d (Embree through embreex verifies), Dask, matplotlib or pandas."""
    import subprocess
    import sys

    assert main(["instance", "car-S"]) == 0  # built (or found) in the run's instance folder
    code = (
        "import sys; from cpo.cli import main; "
        "rc = main(['solve', 'car-S', '-p', 'n=3', '--no-picture', '--no-scene', '--quiet', "
        f"'--out', {str(tmp_path)!r}]); "
        "heavy = sorted(m for m in ('pyomo', 'open3d', 'dask', 'distributed', 'matplotlib', 'pandas', 'trimesh') "
        "if m in sys.modules); print(rc, heavy)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip().splitlines()[-1] == "0 []", out
