"""Faults: damaged instance files, a writer killed mid-write, two builders at once, an
instance dir that cannot be written, a missing solver package. Each gets a clear error or a
correct instance, never a wrong result."""

import contextlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import cpo
from cpo.core.instance import load_instance_folder
from cpo.instances.build import build_instance

BUILD = (
    "import sys, cpo; from cpo.instances.build import build_instance; "
    "r = build_instance(sys.argv[1], profile='thesis', out_dir=sys.argv[2]); print(r.cache_hit, r.instance.n_poses)"
)


@pytest.fixture
def built(tmp_path):
    return build_instance("car-S", profile="thesis", out_dir=tmp_path)


@pytest.mark.parametrize("name", ["poses.parquet", "visibility.parquet", "points.parquet", "occluders.parquet"])
def test_corrupt_and_truncated_parquet_files(built, name):
    f = built.folder / name
    data = f.read_bytes()
    f.write_bytes(data[: len(data) // 2])  # truncated
    with pytest.raises(cpo.InputError, match=r"unreadable|corrupt|damaged"):
        load_instance_folder(built.folder)
    f.write_bytes(b"PAR1" + os.urandom(200) + b"PAR1")  # garbage with the right magic
    with pytest.raises(cpo.InputError):
        load_instance_folder(built.folder)
    # building again finds the damage and regenerates a correct instance
    again = build_instance("car-S", profile="thesis", out_dir=built.folder.parent)
    assert not again.cache_hit and again.instance.n_poses == built.instance.n_poses
    assert load_instance_folder(built.folder).nnz == built.instance.nnz


def test_corrupt_metadata(built):
    meta = built.folder / "meta.json"
    meta.write_text(meta.read_text()[:50])
    with pytest.raises(cpo.InputError, match="not a valid instance metadata"):
        load_instance_folder(built.folder)
    meta.write_text(json.dumps({"name": "car-S-thesis", "format_version": 1}))
    with pytest.raises(cpo.InputError, match="instance format 1"):
        load_instance_folder(built.folder)
    assert not build_instance("car-S", profile="thesis", out_dir=built.folder.parent).cache_hit


def test_a_writer_killed_mid_write_leaves_a_usable_state(tmp_path):
    """kill -9 while the instance is written: no folder (or the old one) is left, a later
    build removes the dead writer's temporary folder and succeeds."""
    out = tmp_path / "inst"
    p = subprocess.Popen(
        [sys.executable, "-c", BUILD, "bus-H", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE
    )
    deadline = time.time() + 120
    while time.time() < deadline and not list(out.glob(".bus-H-thesis.*.tmp")):
        time.sleep(0.005)
    assert list(out.glob(".bus-H-thesis.*.tmp")), "the writer never started writing"
    os.kill(p.pid, signal.SIGKILL)
    p.wait()
    if (out / "bus-H-thesis").exists():  # the writer won the race and renamed first: a whole instance
        load_instance_folder(out / "bus-H-thesis")
    r = build_instance("bus-H", profile="thesis", out_dir=out)
    assert load_instance_folder(r.folder).n_poses == r.instance.n_poses
    assert not list(out.glob(".bus-H-thesis.*")), "the dead writer's temporary folder is left"


def test_two_builders_at_once_take_turns(tmp_path):
    out = tmp_path / "inst"
    procs = [
        subprocess.Popen([sys.executable, "-c", BUILD, "car-H", str(out)], stdout=subprocess.PIPE, text=True)
        for _ in range(2)
    ]
    lines = [p.communicate(timeout=300)[0].split() for p in procs]
    assert all(p.returncode == 0 for p in procs)
    assert sorted(x[0] for x in lines) == ["False", "True"]  # one built, the other waited and loaded it
    assert lines[0][1] == lines[1][1]
    assert load_instance_folder(out / "car-H-thesis").n_poses == int(lines[0][1])


def test_an_instance_dir_that_cannot_be_written(tmp_path):
    blocker = tmp_path / "not-a-folder"
    blocker.write_text("a file where the instance dir should be")
    with pytest.raises(cpo.InputError, match="cannot write instances here"):
        build_instance("car-S", profile="thesis", out_dir=blocker / "instances")
    # a finished instance in a read-only place still loads
    good = build_instance("car-S", profile="thesis", out_dir=tmp_path / "ro")
    os.chmod(good.folder, 0o555)
    try:
        assert build_instance("car-S", profile="thesis", out_dir=tmp_path / "ro").cache_hit
    finally:
        os.chmod(good.folder, 0o755)


def test_missing_solver_packages_are_refused_clearly(built, hide_package):
    for method, pkg in (("scip", "pyscipopt"), ("cbc", "pulp"), ("cvxpy-highs", "cvxpy")):
        hide_package(pkg)
        with pytest.raises(cpo.SolverError, match=f"needs the Python package '{pkg}'"):
            cpo.solve(built.instance, n=5, method=method, path="matrix")
    r = cpo.solve(built.instance, n=5, method="highs")  # the others still work
    assert r.verified


def test_runs_in_the_same_second_get_their_own_result_files(tmp_path):
    from concurrent.futures import ThreadPoolExecutor

    from cpo.core.atomic import reserve

    with ThreadPoolExecutor(8) as pool:
        names = list(pool.map(lambda _: reserve(tmp_path, "20261218-093358-max-coverage-rwls-n5", ".json"), range(8)))
    assert len(set(names)) == 8 and all(p.is_file() for p in names)
    assert sorted(p.name for p in names)[:2] == [
        "20261218-093358-max-coverage-rwls-n5-2.json",
        "20261218-093358-max-coverage-rwls-n5-3.json",
    ]


def test_two_solves_in_one_second_keep_both_results(tmp_path, monkeypatch):
    import datetime as dt

    import cpo.cli.outputs
    from cpo.cli import main

    class Frozen(dt.datetime):
        @classmethod
        def now(cls, tz=None):
            return dt.datetime(2026, 12, 18, 9, 33, 58, tzinfo=tz)

    monkeypatch.setattr(cpo.cli.outputs, "datetime", Frozen)  # both runs start in the same second
    for seed in (1, 2):
        args = ["solve", "dozer", "--method", "rwls", "--seed", str(seed), "--out", str(tmp_path)]
        assert main([*args, "--no-picture", "--no-scene", "--quiet"]) == 0
    files = sorted(tmp_path.glob("*-max-coverage-rwls-n5*.json"))
    assert [f.name for f in files] == [
        "20261218-093358-max-coverage-rwls-n5-2.json",
        "20261218-093358-max-coverage-rwls-n5.json",
    ]
    assert {json.loads(f.read_text())["seed"] for f in files} == {1, 2}


def test_atomic_writes_keep_links_modes_and_refuse_what_is_not_a_file(tmp_path):
    from cpo.core.atomic import atomic_write_text
    from cpo.core.errors import InputError

    target = tmp_path / "target.json"
    target.write_text("old")
    os.chmod(target, 0o600)
    link = tmp_path / "link.json"
    link.symlink_to(target)
    atomic_write_text(link, "new")
    assert link.is_symlink() and target.read_text() == "new"  # written through the link
    assert (os.stat(target).st_mode & 0o777) == 0o600  # the file's mode kept
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    with pytest.raises(InputError, match="not a regular file"):
        atomic_write_text(fifo, "x")
    with pytest.raises(InputError, match="a folder"):
        atomic_write_text(tmp_path, "x")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link.json", "pipe", "target.json"]  # no leftovers


def test_every_bit_flip_of_a_cached_instance_is_found_and_rebuilt(tmp_path):
    """240 random single-bit flips, spread over every file of the folder (meta.json too):
    each is refused on load, none loads silently."""
    import random
    import shutil

    built = build_instance("car-S", out_dir=tmp_path / "cache")  # physical: vehicle.ply too
    data_files = sorted(p.name for p in built.folder.iterdir() if p.name != "meta.json")
    meta = json.loads((built.folder / "meta.json").read_text())
    assert "vehicle.ply" in data_files and set(meta["files"]) == set(data_files)
    assert meta["format_version"] == 3 and len(meta["meta_sha256"]) == 64
    files = [*data_files, "meta.json"]
    rng = random.Random(7)
    copy = tmp_path / "flip"
    for k in range(240):
        shutil.copytree(built.folder, copy)
        f = copy / files[k % len(files)]
        data = bytearray(f.read_bytes())
        i = rng.randrange(len(data))
        data[i] ^= 1 << rng.randrange(8)
        f.write_bytes(bytes(data))
        with pytest.raises(cpo.InputError) as e:
            load_instance_folder(copy)
        if f.name == "meta.json":  # its own checksum, its version or its syntax
            assert "meta.json" in str(e.value), str(e.value)
        else:
            assert "differs from what meta.json records" in str(e.value), str(e.value)
        shutil.rmtree(copy)
    # in the cache, a damaged instance is rebuilt, not loaded
    vis = built.folder / "visibility.parquet"
    data = bytearray(vis.read_bytes())
    data[len(data) // 2] ^= 4
    vis.write_bytes(bytes(data))
    again = build_instance("car-S", out_dir=tmp_path / "cache")
    assert not again.cache_hit and (again.instance.visibility != built.instance.visibility).nnz == 0


def test_weights_must_be_finite_and_not_negative(built):
    import numpy as np
    import pyarrow as pa

    inst = built.instance
    i = inst.points.column_names.index("weight")
    for bad in (np.nan, -1.0, np.inf):
        w = inst.weights.copy()
        w[3] = bad
        points = inst.points.set_column(i, "weight", pa.array(w))
        with pytest.raises(cpo.InputError, match="every weight must be a finite number >= 0"):
            cpo.Instance(inst.poses, points, inst.visibility, inst.positions, dict(inst.meta))


@pytest.mark.parametrize("text", ["[1, 2]", '{"counts": "x", "format_version": 2}', "\u00ff\u00fe", "[" * 50_000])
def test_metadata_that_is_not_a_table(built, text):
    (built.folder / "meta.json").write_text(text)
    with pytest.raises(cpo.InputError, match=r"instance metadata|corrupt metadata"):
        load_instance_folder(built.folder)


def test_eight_concurrent_solves_leave_eight_results(tmp_path):
    """8 processes solving the same instance into one folder at once: 8 distinct Result
    files, each its own run's (its seed), none overwritten."""
    env = dict(os.environ, CPO_INSTANCE_DIR=str(tmp_path / "instances"), CPO_PROGRESS="0")
    out = tmp_path / "results"
    subprocess.run([sys.executable, "-m", "cpo", "instance", "dozer"], env=env, check=True, capture_output=True)
    args = [sys.executable, "-m", "cpo", "solve", "dozer", "--method", "rwls", "--out", str(out), "--no-picture"]
    args += ["--no-scene", "--quiet"]
    pipes = {"stdout": subprocess.PIPE, "stderr": subprocess.PIPE, "text": True}
    procs = [subprocess.Popen([*args, "--seed", str(seed)], env=env, **pipes) for seed in range(8)]
    for p in procs:
        _, err = p.communicate(timeout=600)
        assert p.returncode == 0, err
    files = sorted(out.rglob("*.json"))
    assert len(files) == 8
    assert sorted(json.loads(f.read_text())["seed"] for f in files) == list(range(8))


@pytest.fixture
def small_mount(tmp_path):
    """A 256 kB tmpfs (root only; skipped where mounting is not allowed), unmounted after."""
    import shutil

    where = tmp_path / "mnt"
    where.mkdir()
    if os.geteuid() != 0 or shutil.which("mount") is None:
        pytest.skip("mounting a small tmpfs needs root")
    if subprocess.run(["mount", "-t", "tmpfs", "-o", "size=256k", "tmpfs", str(where)], capture_output=True).returncode:
        pytest.skip("this machine does not allow mounting a tmpfs")
    yield where
    subprocess.run(["umount", "-l", str(where)], check=False)


def test_a_full_or_read_only_results_folder_is_refused_before_the_solve(small_mount, capsys):
    from cpo.cli import main

    args = ["solve", "car-S", "--method", "greedy", "--out", str(small_mount), "--no-picture"]
    fd = os.open(small_mount / "filler", os.O_WRONLY | os.O_CREAT)  # the disk full to the last byte
    with contextlib.suppress(OSError):
        while True:
            os.write(fd, b"\0" * 4096)
    os.close(fd)
    assert main(args) == 2
    err = capsys.readouterr().err
    assert "not a writable folder (No space left on device); nothing was solved" in err, err
    assert sorted(p.name for p in small_mount.iterdir()) == ["filler"]  # no empty or partial file left
    # a folder that fills up while the solve runs (here: the check before it skipped): the
    # Result is kept elsewhere, the message says where, nothing half-written is left
    import cpo.cli.outputs

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(cpo.cli.outputs, "check_outputs", lambda *_a, **_k: None)
        assert main(args) == 2
    err = capsys.readouterr().err
    assert "could not write the Result into" in err and "(No space left on device); it is kept in" in err, err
    kept = Path(err.rsplit("it is kept in ", 1)[1].strip())
    assert cpo.load_result(kept).verified and kept.parent.name == "cpo-unsaved"
    kept.unlink()
    assert sorted(p.name for p in small_mount.iterdir()) == ["filler"]
    (small_mount / "filler").unlink()
    subprocess.run(["mount", "-o", "remount,ro", str(small_mount)], check=True)
    assert main(args) == 2
    assert "not a writable folder (Read-only file system); nothing was solved" in capsys.readouterr().err


def test_a_build_killed_between_its_last_write_and_its_rename_leaves_nothing_half_written(tmp_path):
    """The fault-injection points of atomic_directory: killed (SIGKILL) after the new folder
    is written, and after the old one is moved aside; the next build finds a whole instance
    or builds one, and no .tmp or .old folder is left."""
    env = dict(os.environ, CPO_INSTANCE_DIR=str(tmp_path), CPO_PROGRESS="0")

    def build(*extra, fault=None):
        e = dict(env, **({"CPO_FAULT": fault} if fault else {}))
        return subprocess.run([sys.executable, "-m", "cpo", "instance", "dozer", *extra], env=e, capture_output=True)

    assert build(fault="atomic-directory:written").returncode == -9  # killed before the first rename
    assert not (tmp_path / "dozer").exists()
    assert build().returncode == 0
    assert build("--force", fault="atomic-directory:old-moved").returncode == -9  # the old copy moved aside
    assert build().returncode == 0
    assert [p.name for p in tmp_path.iterdir() if p.name.endswith((".tmp", ".old"))] == []
    code = "import cpo; print(cpo.instance('dozer').n_poses)"
    r = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert r.returncode == 0 and int(r.stdout) > 0
