"""The commands that obtain instances and data: ``cpo instance``, ``cpo info``, ``cpo data``."""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from cpo.analysis.dask_grid import dask_client
from cpo.core.atomic import atomic_write_text
from cpo.core.errors import InputError
from cpo.core.memory import memory_limit
from cpo.core.params import coerce
from cpo.generators.mesh_parts import MESH_SUFFIXES
from cpo.instances.build import (
    build_instance,
    model_parts,
    open_instance,
)
from cpo.instances.catalog import CATALOG
from cpo.instances.data import FILES, DataStore
from cpo.instances.orlib import read_set_cover
from cpo.instances.parameters import overrides_from

from .report import instance_summary, parts_table


def open_source(args, client=None):
    """(instance, folder or None, cache hit, seconds) of the command's source (client: a
    distributed.Client for a physical build)."""
    t = time.perf_counter()
    params = dict(args.instance_params)
    if getattr(args, "orlib", None):
        fmt = params.pop("format", None)
        if params:
            raise InputError(f"--orlib: an OR-Library file takes only -s format=orlib|rail|gecco, got {sorted(params)}")
        unicost = coerce(args.model_params.get("unicost", "false"), bool, "-p unicost")
        inst = read_set_cover(args.orlib, fmt=fmt, unicost=unicost)
        return inst, None, True, time.perf_counter() - t
    over = overrides_from(params)
    common = {"profile": args.profile, "overrides": over, "preset": getattr(args, "preset", None)}
    build = {
        **common,
        "instance_name": args.instance_name,
        "force": getattr(args, "force", False),
        "out_dir": getattr(args, "out", None) if args.command == "instance" else None,
        "client": client,
    }
    with memory_limit(getattr(args, "max_memory", None)):
        if args.name is not None and args.name in CATALOG:
            res = build_instance(args.name, **build)
        elif args.name is not None:
            res = open_instance(args.name, **common)
        else:
            res = build_instance(voxels=args.voxels, mesh=args.mesh, scene=args.scene, **build)
    if res.rebuilt:
        print(f"note: the cached instance was rebuilt: {res.rebuilt}", file=sys.stderr)
    return res.instance, res.folder, res.cache_hit, time.perf_counter() - t


def cmd_instance(args) -> int:

    if args.dask is None:
        if args.workers is not None:
            raise InputError("--workers sizes the LocalCluster of --dask")
        inst, folder, hit, _ = open_source(args)
    else:
        with dask_client(None if args.dask == "local" else args.dask, args.workers) as client:
            inst, folder, hit, _ = open_source(args, client)
    if args.json:
        summary = {
            "folder": str(folder),
            "cache_hit": hit,
            "counts": inst.summary(),
            "provenance": inst.provenance(),
            "timings_s": dict(inst.meta.get("timings_s", {})),
        }
        text = json.dumps(summary, indent=2, default=str)
        if args.json == "-":
            print(text)
        else:
            print(f"{instance_summary(inst, folder, hit)}\n  summary: {atomic_write_text(args.json, text + chr(10))}")
    else:
        print(instance_summary(inst, folder, hit))
    return 0


def cmd_info(args) -> int:

    target = Path(args.target)
    if (target.is_dir() and not (target / "meta.json").is_file()) or target.suffix.lower() in MESH_SUFFIXES:
        with memory_limit(args.max_memory):
            rows, rep = model_parts(target, overrides_from(args.instance_params))
        ext = " x ".join(f"{e:.3g}" for e in rep["extents"])
        print(f"{target}: {len(rows)} parts, {rep['n_faces']} triangles; vehicle {ext} m, up axis {rep['up_axis']}")
        print(parts_table(rows, [r["mountable"] for r in rows], "m"))
        for n in rep["notes"]:
            print(f"  note: {n}")
        return 0
    res = open_instance(args.target, profile=args.profile)
    print(instance_summary(res.instance, res.folder, True))
    return 0


def cmd_data(args) -> int:

    store = DataStore(download=args.action == "fetch")
    names = args.files or (sorted(FILES) if args.action == "where" else [])
    if args.action == "fetch" and not names:
        raise InputError(
            "name the files to fetch, e.g. `cpo data fetch voxels/bulldoser_256.vtk`, or a collection: "
            "voxels, meshes, orlib-scp"
        )
    # a collection's name stands for every file in it
    names = [f for n in names for f in (sorted(k for k in FILES if k.startswith(n.rstrip("/") + "/")) or [n])]
    for n in names:
        if args.action == "where":
            p = store.find(n)
            print(f"{n:36s} {p if p else 'not found (downloadable from ' + store.entry(n).url + ')'}")
        else:
            print(f"{n:36s} {store.path(n)}")
    sys.stdout.flush()
    return 0
