"""Benchmark grids on Dask: a 2-worker LocalCluster gives the serial run's lines (timings
aside), records failures without stopping, resumes, shares instances either way, and loses
no line and writes none twice when a worker process is killed mid-grid."""

import os
import signal
import threading
import time
from pathlib import Path

import pytest

import cpo
from cpo.analysis.harness import load_grid, read_results, same_results

SMOKE = Path(__file__).resolve().parents[2] / "analysis" / "grids" / "smoke.toml"


@pytest.fixture(scope="module")
def client():
    from distributed import Client

    from cpo.analysis.dask_grid import local_cluster

    cluster = local_cluster(2)
    c = Client(cluster)
    yield c
    c.close()
    cluster.close()


def _grid(tmp_path, text: str):
    p = tmp_path / "grid.toml"
    p.write_text(text)
    return load_grid(p)


def test_smoke_grid_on_two_workers_equals_the_serial_run(tmp_path, client):
    """The smoke grid's methods on its smaller vehicle (make bench-smoke runs the whole grid;
    make bench-repro runs it serially beside CPU hogs against Dask): serially through the
    command line, as make bench-smoke; on Dask the same lines. (The tables, which compare with
    the thesis's published ones, are tested from a fixed results file in test_harness.)"""
    from cpo.analysis.dask_grid import threads_per_cell
    from cpo.cli import main

    text = SMOKE.read_text().replace('instances = ["car-S", "car-M"]', 'instances = ["car-S"]')
    assert text != SMOKE.read_text()
    (tmp_path / "smoke.toml").write_text(text)
    grid = load_grid(tmp_path / "smoke.toml")
    threads = max(1, (os.cpu_count() or 1) // 2)
    assert set(threads_per_cell(client).values()) == {threads}
    serial = tmp_path / "serial.jsonl"
    assert main(["bench", str(tmp_path / "smoke.toml"), "--out", str(serial), "--solver-threads", str(threads)]) == 0
    dask = cpo.bench(grid, tmp_path / "dask.jsonl", client=client)
    a, b = read_results(serial), read_results(dask)
    assert len(a) == len(b) == len(list(grid.runs())) == 11  # the deterministic methods once
    assert same_results(a, b) == []
    assert all(r["status"] != "error" and r["verified"] for r in b)


def test_failures_are_recorded_and_the_grid_resumes(tmp_path, client):
    grid = _grid(
        tmp_path,
        'name = "f"\ninstances = ["car-S", "no-such-vehicle"]\nprofile = "thesis"\n'
        'methods = ["greedy", "greedy-lazy", "local-search@start=99999"]\nn = 3\n',
    )
    out = tmp_path / "f.jsonl"
    cpo.bench(grid, out, client=client, max_runs=2)
    assert len(read_results(out)) == 2
    cpo.bench(grid, out, client=client, share="dask")
    rows = read_results(out)
    assert len(rows) == 6 and len({r["run_key"] for r in rows}) == 6
    bad = {(r["instance"], r["method"]): r["error"] for r in rows if r["status"] == "error"}
    assert set(bad) == {
        ("no-such-vehicle", "greedy"),
        ("no-such-vehicle", "greedy-lazy"),
        ("no-such-vehicle", "local-search@start=99999"),
        ("car-S", "local-search@start=99999"),
    }
    assert bad["no-such-vehicle", "greedy"].startswith("building the instance: ")
    assert "not poses of this instance" in bad["car-S", "local-search@start=99999"]
    assert {r["method"] for r in rows if r["status"] != "error"} == {"greedy", "greedy-lazy"}


def test_a_killed_worker_loses_no_line_and_writes_none_twice(tmp_path):
    from distributed import Client

    from cpo.analysis.dask_grid import local_cluster

    grid = _grid(
        tmp_path,
        'name = "k"\ninstances = ["car-S", "car-M"]\nprofile = "thesis"\nmethods = ["ils"]\n'
        "seeds = [0, 1, 2, 3, 4, 5]\nn = 4\n[params.ils]\nrestarts = 150\npatience = 150\n",  # cells of ~1 s
    )
    out = tmp_path / "k.jsonl"
    cluster = local_cluster(2)
    c = Client(cluster)
    try:
        pids = c.run(os.getpid)
        done: dict = {}
        t = threading.Thread(target=lambda: done.setdefault("path", cpo.bench(grid, out, client=c)))
        t.start()
        deadline = time.time() + 120
        while (not out.exists() or len(read_results(out)) < 2) and time.time() < deadline:
            time.sleep(0.1)
        os.kill(next(iter(pids.values())), signal.SIGKILL)  # mid-grid: the other cells are running or queued
        t.join(timeout=300)
        assert not t.is_alive()
        rows = read_results(out)
        keys = [r["run_key"] for r in rows]
        assert len(keys) == len(set(keys)) == 12
        assert all(r["status"] != "error" and r["verified"] for r in rows), [r.get("error") for r in rows]
        assert c.run(os.getpid).values() != pids.values()  # the nanny replaced the killed process
    finally:
        c.close()
        cluster.close()


def test_physical_visibility_built_in_blocks_on_dask_equals_the_serial_build(tmp_path, client):
    serial = cpo.instance("dozer", folder="dozer-serial", force=True)
    dask = cpo.instance("dozer", folder="dozer-dask", force=True, client=client)
    report = dask.meta["built_on_dask"]
    assert report["blocks"] >= 2 and report["workers"] == 2 and len(report["peak_rss_per_worker_mb"]) >= 1
    A, B = serial.visibility.tocsc(), dask.visibility.tocsc()
    assert A.shape == B.shape and A.nnz == B.nnz > 0
    assert (A.indptr == B.indptr).all() and (A.indices == B.indices).all()  # entry by entry
    assert serial.poses.equals(dask.poses) and serial.points.equals(dask.points)
    assert serial.meta["counts"] == dask.meta["counts"]
    assert serial.provenance()["params_digest"] == dask.provenance()["params_digest"]
    left = [p for p in Path(os.environ["CPO_INSTANCE_DIR"]).iterdir() if p.name.startswith(".visibility-parts-")]
    assert left == []  # the partitions are removed once merged


def test_pose_blocks_round_trip_through_parquet(tmp_path):
    import numpy as np
    import scipy.sparse as sp

    from cpo.generators.pose_blocks import PoseBlock, merge_blocks, read_block, write_block

    m = sp.csc_matrix(np.array([[1, 0, 1], [0, 0, 1], [1, 1, 0]], bool))
    b = PoseBlock(np.array([4, 2, 3]), np.array([1, 0, 1]), np.array([0.0, 0.1, 0.2]), m, {"rejected_self": 2})
    r = read_block(write_block(tmp_path / "part-00000.parquet", b))
    assert (r.pos_ids == b.pos_ids).all() and (r.ks == b.ks).all() and (r.matrix != m).nnz == 0
    assert r.counts == {"rejected_self": 2}
    merged = merge_blocks([r, b], n_mounts=5, n_points=3)
    assert merged.ks.tolist() == [0, 0, 1, 1, 1, 1] and merged.pos_ids.tolist() == [2, 2, 3, 3, 4, 4]
    assert merged.counts == {"rejected_self": 4}


def test_a_foreign_client_is_refused_and_nothing_listens_beyond_loopback(client):
    from distributed import Client

    address = client.scheduler.address
    assert address.startswith("tls://127.0.0.1:")
    for other in (address.replace("tls://", "tcp://"), address):  # plain TCP, and TLS without the credentials
        with pytest.raises(Exception) as e:
            Client(other, timeout=3)
        assert "refused" in str(e.value).lower() or "tls" in str(e.value).lower() or "closed" in str(e.value).lower()
    info = client.scheduler_info()
    assert all(w.startswith("tls://127.0.0.1:") for w in info["workers"])
    http = client.run_on_scheduler(
        lambda dask_scheduler: [s.getsockname()[0] for s in dask_scheduler.http_server._sockets.values()]
    )
    assert set(http) == {"127.0.0.1"}
