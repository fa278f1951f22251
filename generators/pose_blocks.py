"""The physical profile's poses, built in blocks of candidate mounts.

Everything a pose of the physical profile sees depends on its mount alone (line of sight
from the mount to every point, then the field of view of each orientation, cov_min and the
self-occlusion share), so the mounts can be cut into blocks, each block computed on its
own (in this process, or as a Dask task on a worker), and the blocks merged into exactly the
serial build's matrix: the poses are put back in the k-major order of the whole instance.

On Dask each block is written as one partition of a parquet dataset (``part-NNNNN.parquet``:
position_id, orientation, self_fraction, and the list of points each pose sees), which the
builder reads back and merges; workers need the folder (a shared filesystem, as on a
LocalCluster). The mesh, the mounts, their orientations and the points are sent to every
worker once.
"""

from __future__ import annotations

import itertools
import math
import os
import resource
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import scipy.sparse as sp

from .field_of_view import count_in_view, list_in_view
from .mounts import Mounts, Orientations
from .occlusion import mount_point_visibility, self_occlusion_fraction
from .raycast import RayCaster


@dataclass(frozen=True)
class PoseBlock:
    """The kept poses of a block of mounts: pos_ids, ks (P,) int64 (pos_ids global), the
    self-occlusion share (P,), the (J, P) CSC visibility, and the filters' counts."""

    pos_ids: np.ndarray
    ks: np.ndarray
    self_fraction: np.ndarray
    matrix: sp.csc_matrix
    counts: dict = field(default_factory=dict)


@dataclass(frozen=True)
class KeptPoses:
    """The kept poses (k-major order): mount pos_ids, orientation ks, self-occlusion
    fraction (P,), and the (J, P) CSC visibility; counts of what each filter removed."""

    pos_ids: np.ndarray
    ks: np.ndarray
    self_fraction: np.ndarray
    matrix: sp.csc_matrix
    counts: dict


def kept_poses(mounts: Mounts, orient: Orientations, los: sp.csr_matrix, points, params, caster, cov_min):
    """Step 4 of :mod:`cpo.generators.physical` (params: its PhysicalParams): count, filter
    and list the points each pose sees."""
    cam = params.camera.as_array()
    ptr, idx = los.indptr.astype(np.int64), los.indices.astype(np.int64)
    n_mounts, k_n = orient.valid.shape
    counts = np.empty((n_mounts, k_n), np.int64)
    count_in_view(
        mounts.positions, orient.views, orient.rights, orient.ups, orient.valid, ptr, idx, points, cam, counts
    )
    pi, ki = np.nonzero((counts >= cov_min) & orient.valid)
    frac = np.zeros(len(pi))
    if len(pi) and params.self_max_fraction < 1.0:
        frac = self_occlusion_fraction(
            mounts.positions[pi],
            orient.views[pi, ki],
            orient.rights[pi, ki],
            orient.ups[pi, ki],
            params.camera,
            params.self_samples,
            caster,
        )
    keep = frac <= params.self_max_fraction + 1e-12
    order = np.argsort(ki[keep].astype(np.int64) * n_mounts + pi[keep], kind="stable")  # k-major, as the thesis
    pos_ids, ks = pi[keep][order].astype(np.int64), ki[keep][order].astype(np.int64)
    indptr = np.zeros(len(pos_ids) + 1, np.int64)
    np.cumsum(counts[pos_ids, ks], out=indptr[1:])
    indices = np.empty(int(indptr[-1]), np.int64)
    list_in_view(
        pos_ids, ks, mounts.positions, orient.views, orient.rights, orient.ups, ptr, idx, points, cam, indptr, indices
    )
    matrix = sp.csc_matrix(
        (np.ones(len(indices), bool), indices.astype(np.int32), indptr), shape=(len(points), len(pos_ids))
    )
    filtered = {
        "rejected_into_surface": int((~orient.valid).sum()),
        "rejected_coverage": int((orient.valid & (counts < cov_min)).sum()),
        "rejected_self": int((~keep).sum()),
    }
    return KeptPoses(pos_ids, ks, frac[keep][order], matrix, filtered)


def block_of(mounts: Mounts, orient: Orientations, a: int, b: int) -> tuple[Mounts, Orientations]:
    """Mounts [a, b) and their orientations."""
    m = Mounts(mounts.positions[a:b], mounts.normals[a:b], mounts.headings[a:b], {})
    o = Orientations(
        orient.views[a:b],
        orient.rights[a:b],
        orient.ups[a:b],
        orient.valid[a:b],
        orient.heading[a:b],
        orient.yaw_offset_deg,
        orient.pitch_deg,
    )
    return m, o


def pose_block(mounts, orient, points, params, caster, cov_min: int, a: int, b: int) -> PoseBlock:
    """Steps 3 and 4 of :mod:`cpo.generators.physical` for mounts [a, b)."""
    m, o = block_of(mounts, orient, a, b)
    los, occ_counts = mount_point_visibility(
        m.positions,
        m.normals,
        points,
        params.camera,
        params.orientations.max_view_to_normal_deg,
        caster if params.occlusion else None,
    )
    kept = kept_poses(m, o, los, points, params, caster, cov_min)
    return PoseBlock(kept.pos_ids + a, kept.ks, kept.self_fraction, kept.matrix, occ_counts | kept.counts)


def merge_blocks(blocks: list[PoseBlock], n_mounts: int, n_points: int) -> PoseBlock:
    """One block of all, poses in k-major order (orientation, then mount), counts summed."""
    if not blocks:
        return PoseBlock(
            np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0), sp.csc_matrix((n_points, 0), dtype=bool)
        )
    pos = np.concatenate([b.pos_ids for b in blocks])
    ks = np.concatenate([b.ks for b in blocks])
    frac = np.concatenate([b.self_fraction for b in blocks])
    mat = sp.hstack([b.matrix for b in blocks], format="csc")
    order = np.argsort(ks * n_mounts + pos, kind="stable")
    counts: dict = {}
    for b in blocks:
        for k, v in b.counts.items():
            counts[k] = counts.get(k, 0) + v
    m = sp.csc_matrix(mat[:, order], dtype=bool)
    m.sort_indices()
    return PoseBlock(pos[order], ks[order], frac[order], m, counts)


def write_block(path: Path, block: PoseBlock) -> Path:
    """One partition of the dataset (atomically: a temporary file, then a rename)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    m = block.matrix.tocsc()
    m.sort_indices()
    seen = pa.LargeListArray.from_arrays(
        pa.array(m.indptr.astype(np.int64)), pa.array(m.indices.astype(np.int32)), type=pa.large_list(pa.int32())
    )
    table = pa.table(
        {
            "position_id": pa.array(block.pos_ids.astype(np.int64)),
            "orientation": pa.array(block.ks.astype(np.int64)),
            "self_fraction": pa.array(block.self_fraction.astype(np.float64)),
            "points": seen,
        },
        metadata={"counts": repr(block.counts), "n_points": str(m.shape[0])},
    )
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    pq.write_table(table, tmp)
    os.replace(tmp, path)
    return path


def read_block(path: Path) -> PoseBlock:
    import ast

    import pyarrow.parquet as pq

    t = pq.read_table(path)
    meta = t.schema.metadata or {}
    n_points = int(meta[b"n_points"])
    pts = t.column("points").combine_chunks()
    indptr = np.asarray(pts.offsets, dtype=np.int64)
    indices = np.asarray(pts.values, dtype=np.int32)
    m = sp.csc_matrix((np.ones(len(indices), bool), indices, indptr), shape=(n_points, t.num_rows))
    return PoseBlock(
        t.column("position_id").to_numpy(),
        t.column("orientation").to_numpy(),
        t.column("self_fraction").to_numpy(),
        m,
        ast.literal_eval(meta[b"counts"].decode()),
    )


def _task(i, a, b, data, params, cov_min, folder: str) -> dict:
    """A Dask task: block [a, b) written as partition i; returns its file and peak memory."""
    import numba

    try:  # the compiled kernels use this worker's threads, not the whole host's cores
        from distributed import get_worker

        numba.set_num_threads(max(1, min(int(get_worker().state.nthreads), numba.config.NUMBA_NUM_THREADS)))
    except (ImportError, ValueError, AttributeError):
        pass
    verts, faces, mounts, orient, points = data
    caster = RayCaster(verts, faces, backend=params.ray_backend)
    block = pose_block(mounts, orient, points, params, caster, cov_min, a, b)
    path = write_block(Path(folder) / f"part-{i:05d}.parquet", block)
    return {"path": str(path), "peak_rss": peak_rss(), "pid": os.getpid(), "poses": len(block.pos_ids)}


def peak_rss() -> int:
    """This process's peak resident memory in bytes: VmHWM of /proc/self/status on Linux
    (getrusage's ru_maxrss would count the memory of the parent a worker was spawned from),
    else ru_maxrss."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) * 1024
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024


def blocks_on_dask(client, verts, faces, mounts, orient, points, params, cov_min, folder: Path, blocks=None):
    """Build the poses as Dask tasks of mount blocks (default: four per worker thread), each
    written to ``folder`` as a parquet partition, then read back and merged. Returns
    (merged PoseBlock, report: blocks, peak memory per worker process, seconds)."""
    import time

    from distributed import wait

    t = time.perf_counter()
    n = len(mounts.positions)
    threads = sum(w["nthreads"] for w in client.scheduler_info(n_workers=-1)["workers"].values()) or 1
    k = max(1, min(n, int(blocks or 4 * threads)))
    edges = np.linspace(0, n, k + 1).round().astype(int)
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    [data] = client.scatter([(verts, faces, mounts, orient, points)], broadcast=True)
    futs = [
        client.submit(_task, i, int(a), int(b), data, params, cov_min, str(folder), pure=False)
        for i, (a, b) in enumerate(itertools.pairwise(edges))
        if b > a
    ]
    wait(futs)
    out = client.gather(futs)
    merged = merge_blocks([read_block(Path(o["path"])) for o in out], n, len(points))
    peaks: dict[int, int] = {}
    for o in out:
        peaks[o["pid"]] = max(peaks.get(o["pid"], 0), o["peak_rss"])
    report = {
        "blocks": len(futs),
        "workers": len(client.scheduler_info(n_workers=-1)["workers"]),
        "peak_rss_per_worker_mb": sorted(math.ceil(v / 2**20) for v in peaks.values()),
        "seconds": round(time.perf_counter() - t, 3),
    }
    return merged, report
