"""The commands of the ``cpo`` command line: each turns parsed arguments into one call of the
Python API (:mod:`cpo.api`), prints the report and writes the files."""

from __future__ import annotations

import dataclasses
import json
import math
import os
import sys
import tempfile
import time
from datetime import datetime
from pathlib import Path

from cpo import api, designer
from cpo.analysis.dask_grid import dask_client
from cpo.analysis.harness import load_grid, read_results
from cpo.analysis.pictures import compare_picture, front_picture, result_picture
from cpo.analysis.scene import write_scene
from cpo.analysis.tables import build_tables
from cpo.core.atomic import atomic_write_text, reserve
from cpo.core.errors import InputError, OutputError
from cpo.core.memory import memory_limit
from cpo.core.params import apply_overrides, coerce
from cpo.core.paths import cache_dir, results_dir
from cpo.core.quality import parse
from cpo.core.timing import Deadline
from cpo.design import start_poses
from cpo.generators.mesh_parts import MESH_SUFFIXES
from cpo.generators.point_clouds import OUT_SUFFIXES, read_cloud, write_labels
from cpo.generators.rules import rule_of
from cpo.generators.scene import dense_seconds, evaluate_dense, evaluation_points, spec_of
from cpo.generators.supervoxels import surface_area
from cpo.instances.build import (
    build_instance,
    instance_of_result,
    model_parts,
    open_instance,
    parameter_table,
    safe_name,
)
from cpo.instances.catalog import CATALOG, samples
from cpo.instances.data import FILES, DataStore
from cpo.instances.orlib import read_set_cover
from cpo.instances.parameters import overrides_from
from cpo.models.specs import KCoverage, MaxCoverage, SetCover, field_names, model_class, scene_model
from cpo.solvers import registry
from cpo.solvers.registry import markdown_table
from cpo.solvers.result import load_result

from .report import front_table, instance_summary, parts_table, result_summary

MODEL_KEYS = {
    "n": "cameras (default 5; on a scene, the scene's)",
    "exact_n": "exactly n (true, default) or at most n (false)",
    "one_per_position": "at most one camera per mount (default true)",
    "cost_column": "poses column of camera costs",
    "budget": "largest total camera cost",
    "p": "set cover, biobjective: share of the point weight to cover",
    "view_values": "k-coverage: f(1),f(2),... (default 1,1.5)",
    "quality": "k-coverage by a quality: at-least:K, clipped:K, random:SEED[:K] or marginals 0.5,0.3,0.2",
    "n_max": "pareto: the largest n (default 10)",
    "form": "max coverage: compact or linearized",
    "products": "linearized form: all (the thesis) or seen",
    "max_products": "linearized form: most product variables allowed",
    "reduce": "apply the exact reductions (default true)",
    "min_distance_m": "no two cameras closer than this (metres)",
    "continuous": "max coverage with free yaw and pitch",
    "unicost": "an OR-Library file: ignore its costs",
}


def _model_from(args, orlib: bool):
    """The typed model of ``--model`` and ``-p KEY=VALUE`` (validated before anything is
    built); sets ``args.n_max`` for pareto."""
    values = dict(args.model_params)
    unknown = sorted(set(values) - set(MODEL_KEYS))
    if unknown:
        raise InputError(f"-p {unknown[0]}: not a model field; expected one of {', '.join(MODEL_KEYS)}")
    quality = values.pop("quality", None)
    args.n_max = int(values.pop("n_max", 10))
    unicost = coerce(values.pop("unicost", "false"), bool, "-p unicost")
    if quality and "view_values" in values:
        raise InputError("give either -p quality=... or -p view_values=..., not both")
    if args.model is None:  # k-coverage when a quality is given; an OR-Library file is a set cover
        cls, base = (KCoverage if (quality or "view_values" in values) else SetCover if orlib else MaxCoverage), {}
    elif orlib and args.model == "max-coverage":
        cls, base = SetCover, {}
    else:
        cls, base = (MaxCoverage, {}) if args.model == "pareto" else model_class(args.model)
    base["one_per_position"] = not orlib
    if "cost_column" in field_names(cls):
        base["cost_column"] = "cost" if orlib and not unicost else None
    if cls is KCoverage and quality:
        base["view_values"] = parse(quality).values
    try:
        model = apply_overrides(cls(**base), values)
    except InputError as e:
        kind = args.model or cls(**base).kind
        raise InputError(f"-p: {e} (the fields of {kind}: {', '.join(field_names(cls))})") from None
    return model


def _open(args, client=None):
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
    return res.instance, res.folder, res.cache_hit, time.perf_counter() - t


def cmd_instance(args) -> int:

    if args.dask is None:
        if args.workers is not None:
            raise InputError("--workers sizes the LocalCluster of --dask")
        inst, folder, hit, _ = _open(args)
    else:
        with dask_client(None if args.dask == "local" else args.dask, args.workers) as client:
            inst, folder, hit, _ = _open(args, client)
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


EXIT_INFEASIBLE = 3  # the model has no solution (the Result, with the reason, is still written)
PICTURE_S = 1.5  # about what a result picture costs (matplotlib's import and drawing)
OUTPUTS_S = PICTURE_S + 1.5  # the picture, the scene file, the JSON and what a method overruns by


def _leave_time_for_outputs(args, deadline: Deadline, dense_s: float = 0.0) -> Deadline:
    """The deadline the solve gets: the command's, less the time its picture and scene file
    (and a scene's dense evaluation, ``dense_s``) take when they are wanted and the limit
    leaves room for them (same start, so a Result's time still counts from the command's
    start)."""
    reserve = (0.0 if args.no_picture and args.no_scene else OUTPUTS_S) + dense_s
    if deadline.limit is None or reserve == 0.0:
        return deadline
    left = deadline.remaining()
    if left is None or left < 4 * reserve:
        return deadline
    return dataclasses.replace(deadline, limit=deadline.limit - reserve, outer=deadline.user_limit)


def _dense_seconds(args, inst, model) -> float:
    """What a scene's dense evaluation of the design will take (0 when none is wanted)."""
    if inst.meta.get("profile") != "scene" or args.no_dense or args.model == "pareto":
        return 0.0
    spec = spec_of(inst)
    return dense_seconds(spec, int(getattr(model, "n", None) or spec.n_cameras))


def _with_dense(args, inst, results, deadline: Deadline) -> list:
    """Each scene Result with its score on the scene's dense evaluation sampling
    (``extra["dense_evaluation"]``, :func:`cpo.generators.scene.evaluate_dense`), or the
    reason it has none (``extra["dense_note"]``: the time limit is spent)."""
    if inst.meta.get("profile") != "scene" or args.no_dense:
        return results
    spec, points, out = spec_of(inst), None, []
    if spec.evaluation_spacing_m is None:
        return results
    for r in results:
        if not r.cameras:
            out.append(r)
            continue
        need, left = dense_seconds(spec, len(r.cameras)), deadline.remaining()
        if left is not None and left < need + OUTPUTS_S:
            note = (
                f"not computed: it takes about {need:.0f} s and {max(0.0, left):.0f} s of the time limit are left "
                "(a longer --time-limit, or evaluate_dense in Python)"
            )
            out.append(dataclasses.replace(r, extra={**r.extra, "dense_note": note}))
            continue
        if points is None:
            points = evaluation_points(spec, rule_of(inst).caster)
        out.append(
            dataclasses.replace(
                r, extra={**r.extra, "dense_evaluation": evaluate_dense(inst, r.cameras, points=points)}
            )
        )
    return out


def _out_dir(args, inst) -> Path:
    """Where a command's result files go: --out, else the results folder's subfolder named
    after the instance as a safe name (a name read from a file never climbs out of it)."""
    if args.out:
        return Path(args.out)
    return results_dir() / safe_name(inst.name, "instance")


def _check_outputs(args, inst=None) -> None:
    """Refuse, before any work, outputs that could not be written: --json naming a folder or
    a file in a folder that cannot be written, an --out that cannot be made or written (no
    instance needed: before it is built), the instance's results folder (with ``inst``)."""
    targets = []
    if inst is None and args.json:
        j = Path(args.json)
        if j.is_dir():
            raise InputError(f"--json {j}: a folder; give the Result file's path (or --out FOLDER)")
        targets.append((j.parent if str(j.parent) else Path("."), "--json"))
    needs_folder = not args.json or not (args.no_picture and args.no_scene) or args.model == "pareto"
    if needs_folder and (args.out if inst is None else not args.out):
        targets.append((_out_dir(args, inst), "--out" if args.out else "the results folder"))
    for folder, what in targets:
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise InputError(
                f"{what} {folder}: cannot be made a folder ({e.strerror or e}); give a writable one"
            ) from None
        try:  # a real write: permissions, a read-only mount and a full disk all show here
            with tempfile.TemporaryFile(dir=folder, prefix=".cpo-probe-") as probe:
                probe.write(b"\0" * PROBE_BYTES)
                probe.flush()
                os.fsync(probe.fileno())
        except OSError as e:
            raise InputError(
                f"{what} {folder}: not a writable folder ({e.strerror or e}); nothing was solved (give another --out)"
            ) from None


def _write_outputs(args, inst, results, folder, summaries: bool = True, deadline=None) -> None:

    stamp = datetime.now().strftime("%Y%m%d-%H%M%S")
    out_dir = _out_dir(args, inst)
    for i, r in enumerate(results):
        if summaries:
            print(result_summary(inst, r))
        what = f"n{len(r.cameras)}" if r.cameras else r.status.value  # "infeasible", not "n0"
        run = f"{stamp}-{r.model}-{r.method.replace(':', '-')}-{what}"
        try:
            if args.json and len(results) == 1:
                target = Path(args.json)
                r.to_json(target)
            else:  # a name of its own even when another run started in the same second
                target = reserve(out_dir, run, ".json")
                run = target.stem
                try:
                    r.to_json(target)
                except BaseException:
                    target.unlink(missing_ok=True)  # no empty file left behind
                    raise
        except OSError as e:  # the folder filled up or went away during the solve: keep the Results
            kept = [_keep_elsewhere(x, f"{stamp}-{x.model}-{x.method.replace(':', '-')}") for x in results[i:]]
            raise OutputError(
                f"could not write the Result{'s' if len(kept) > 1 else ''} into "
                f"{out_dir if not args.json else Path(args.json).parent} ({e.strerror or e}); "
                f"it is kept in {', '.join(map(str, kept))}"
            ) from None
        print(f"  files: {target}" if summaries else f"  n = {len(r.cameras)}: {target}")
        if not summaries:
            continue
        try:
            if not args.no_scene and r.cameras and inst.has_geometry:
                scene = out_dir / f"{run}-scene.vtk"
                write_scene(inst, r.cameras, scene)
                print(f"         {scene}  (ParaView: colour by 'part')")
            if not args.no_picture and r.cameras and inst.has_geometry:
                if deadline is not None and deadline.limit is not None and deadline.remaining() < PICTURE_S:
                    print(f"         no picture: the time limit is spent (cpo show {target} draws it)")
                else:
                    print(f"         {result_picture(inst, r, target.with_suffix('.png'))}")
        except OSError as e:  # the Result is written; say what is missing
            print(f"         no scene file or picture: {e.strerror or e} (cpo show {target} draws the picture)")
        if folder is not None:
            print(f"         instance: {folder}/")


PROBE_BYTES = 64 * 1024  # written (and synced) into an output folder before the work: a full disk shows


def _keep_elsewhere(r, run: str) -> Path:
    """Write Result ``r`` where it can still go (the system's temporary folder, then the
    cache) when its own folder refused it; the path written."""
    for base in (Path(tempfile.gettempdir()) / "cpo-unsaved", cache_dir() / "unsaved"):
        try:
            base.mkdir(parents=True, exist_ok=True)
            target = reserve(base, run, ".json")
            r.to_json(target)
            return target
        except OSError:
            continue
    raise OutputError(f"the Result could not be written anywhere (its objective {r.objective}, cameras {r.selected})")


def cmd_solve(args) -> int:

    if args.time_limit is not None and not (args.time_limit > 0 and math.isfinite(args.time_limit)):
        raise InputError(f"--time-limit: the time limit must be a positive number of seconds, got {args.time_limit}")
    if not 0 <= args.gap < 1:  # before the instance is built or loaded
        raise InputError(f"--gap: the relative gap must be in [0, 1), got {args.gap}")
    # the limit covers the whole command: from the process's start when run as a program
    deadline = Deadline.of(args.time_limit, getattr(args, "started", None))
    orlib = bool(args.orlib)
    model = _model_from(args, orlib)
    method, spec_values = registry.parse(args.method)
    values = spec_values | args.options
    method.make_options(values)  # validate before building anything
    if args.model == "pareto" and method.family != "exact":
        raise InputError(f"--model pareto needs an exact method, got {method.name}")
    registry.for_model(args.method, model.kind)
    _check_outputs(args)  # --json and --out, before the instance is built
    if args.name is not None and samples(args.name):  # before the build (run_method checks any instance again)
        sampling = coerce(args.instance_params.get("seed", 0), int, "-s seed")
        registry.check_seed(args.name, sampling, args.method, args.seed)
    inst, folder, hit, t_inst = _open(args)
    _check_outputs(args, inst)  # the instance's results folder, before the solve
    if not hit:
        print(instance_summary(inst, folder, False))
    if args.model is None and inst.meta.get("profile") == "scene":
        given = {k: v for k, v in args.model_params.items() if k not in ("quality", "n_max", "unicost")}
        model = apply_overrides(scene_model(inst, quality=args.model_params.get("quality")), given)
        registry.check_model(method, model.kind)
    progress = None if not args.quiet else False
    solve_by = _leave_time_for_outputs(args, deadline, _dense_seconds(args, inst, model))
    if args.model == "pareto":
        front = api.pareto(
            inst,
            args.n_max,
            method.name,
            gap=args.gap,
            seed=args.seed,
            threads=args.threads,
            one_per_position=model.one_per_position,
            progress=progress,
            deadline=solve_by,
        )

        results = list(front.results)
    else:
        extra = {}
        if args.start:
            begin = load_result(args.start)
            if (begin.provenance or {}).get("params_digest") != inst.meta.get("cache_key"):
                raise InputError(f"--start {args.start}: that result is on another instance (or other parameters)")
            extra["start"] = start_poses(inst, begin)
        results = [
            api.solve(
                inst,
                model,
                args.method,
                gap=args.gap,
                seed=args.seed,
                threads=args.threads,
                progress=progress,
                deadline=solve_by,
                **args.options,
                **extra,
            )
        ]
    # start-up: the interpreter's start and cpo's imports before the command ran (they count
    # towards --time-limit when run as a program; 0 when main() is called in a process)
    first = {
        "start-up": round(getattr(args, "entered", deadline.start) - deadline.start, 4),
        "instance": round(t_inst, 4),
    }
    results = [dataclasses.replace(r, timings_s={**first, **r.timings_s}) for r in results]
    if args.model != "pareto":
        results = _with_dense(args, inst, results, deadline)
        written = results
    else:  # the front's n the time limit left no time for get no file (the table lists them)
        written = [r for r in results if r.has_solution]
        if len(written) < len(results):
            print(f"  n = {len(written) + 1}..{len(results)}: not started, the time limit was spent (no files)")
    _write_outputs(args, inst, written, folder, summaries=args.model != "pareto", deadline=deadline)
    if args.model == "pareto":
        print(f"pareto front with {method.name} on {inst.name} (profile {inst.meta.get('profile')}):")
        print(front_table(front))
        if args.no_picture:
            pass
        elif deadline.limit is not None and deadline.remaining() < PICTURE_S:
            print("  no front picture: the time limit is spent")
        else:
            out_dir = _out_dir(args, inst)
            stamp = datetime.now().strftime("%Y%m%d-%H%M%S")
            print(f"  front: {front_picture(front, out_dir / f'{stamp}-pareto-n1-{args.n_max}.png')}")
    bad = [r for r in results if r.status == "error" or (r.has_solution and not r.verified)]
    if bad:
        return 1
    return EXIT_INFEASIBLE if any(r.status == "infeasible" for r in results) else 0


def _foreign_poses(inst, cameras) -> list[str]:
    """What a Result's cameras claim that the instance does not bear out: a pose id it does
    not have, or a pose id whose position is not the camera's (each camera is drawn and
    evaluated from its own geometry either way)."""
    out = []
    for k, c in enumerate(cameras, 1):
        if c.pose_id is None:
            continue
        if not 0 <= c.pose_id < inst.n_poses:
            out.append(
                f"camera {k} names pose {c.pose_id}, which {inst.name} does not have (0..{inst.n_poses - 1}); "
                "drawn and evaluated from its own position and view"
            )
            continue
        pose = inst.pose(c.pose_id)
        if c.position is not None and max(abs(a - pose[b]) for a, b in zip(c.position, "xyz", strict=True)) > 1e-6:
            out.append(
                f"camera {k} names pose {c.pose_id}, but stands at {tuple(round(v, 3) for v in c.position)}, not at "
                f"that pose's {tuple(round(pose[b], 3) for b in 'xyz')}; drawn and evaluated from its own geometry"
            )
    return out


def cmd_show(args) -> int:

    r = load_result(args.result)
    inst = instance_of_result(r.provenance)
    again = rule_of(inst).evaluate(r.cameras).views if r.cameras else None
    print(result_summary(inst, r))
    for line in _foreign_poses(inst, r.cameras):
        print(f"  note: {line}")
    if again is not None:
        seen = float(inst.weights[again > 0].sum())
        same = "the same as saved" if seen == r.covered_weight else "DIFFERENT from the saved value"
        print(f"  re-evaluated now: {100 * seen / float(inst.weights.sum()):.2f} % ({same})")
    out = Path(args.out) if args.out else Path(args.result).with_suffix(".png")
    fresh = not args.out and not args.overwrite and out.exists()
    if fresh:  # the solve's own picture stays
        out = reserve(out.parent, out.stem + "-shown", ".png")
    try:
        print(f"  picture: {result_picture(inst, r, out)}")
    except BaseException:
        if fresh:
            out.unlink(missing_ok=True)  # no empty file left behind
        raise
    return 0


def cmd_supervoxels(args) -> int:

    src = Path(args.cloud)
    out = Path(args.out) if args.out else src.with_name(src.stem + "-supervoxels.ply")
    if out.suffix.lower() not in OUT_SUFFIXES:
        raise InputError(f"--out {out}: expected a .ply or .npy file")
    if out.resolve() == src.resolve():
        raise InputError(f"--out {out}: would replace the input cloud")
    if args.k is not None and args.k < 1:
        raise InputError(f"--k: expected an integer >= 1, got {args.k}")
    if args.resolution is not None and not (math.isfinite(args.resolution) and args.resolution > 0):
        raise InputError(f"--resolution: expected a finite number > 0 (the cloud's units), got {args.resolution}")
    with memory_limit(args.max_memory):
        t0 = time.perf_counter()
        pts, col, nrm = read_cloud(src)
        t_read = time.perf_counter() - t0
        k = args.k
        if k is None:
            k = max(1, round(surface_area(pts) / args.resolution**2)) if args.resolution else 1000
        t1 = time.perf_counter()
        estimated = nrm is None and args.variant == "pub3"  # SLIC-3D needs none
        sv = api.supervoxels(
            pts, None if args.no_color else col, nrm, k, variant=args.variant, radius=args.resolution,
            seed=args.seed, normalizers=args.normalizers,
        )  # fmt: skip
        secs = time.perf_counter() - t1
    what = "colour, normals" if (col is not None and not args.no_color) else "no colour, normals"
    print(
        f"{src.name}: {len(pts):,} points ({what}{' estimated' if estimated else ''}), read in {t_read:.2f} s\n"
        f"  {sv.variant}: {sv.n_clusters:,} supervoxels (asked {sv.k:,}), {sv.n_outliers:,} unassigned, "
        f"radius S = {sv.radius:.4g}, {sv.iterations} rounds, {secs:.2f} s ({len(pts) / max(secs, 1e-9):,.0f} points/s)"
    )
    print(f"  labels: {write_labels(out, pts, sv.labels)}")
    return 0


def cmd_compare(args) -> int:

    a, b = load_result(args.a), load_result(args.b)
    if (a.provenance or {}).get("params_digest") != (b.provenance or {}).get("params_digest"):
        raise InputError(
            f"{args.a} and {args.b} are results on different instances (parameter digests "
            f"{str(a.provenance.get('params_digest'))[:10]} and {str(b.provenance.get('params_digest'))[:10]})"
        )
    inst = instance_of_result(a.provenance)
    va, vb = rule_of(inst).evaluate(a.cameras).views, rule_of(inst).evaluate(b.cameras).views
    w = inst.weights
    print(f"A: {a.method} {a.coverage_pct:.2f} %   B: {b.method} {b.coverage_pct:.2f} %")
    only_a, only_b = (va > 0) & (vb == 0), (vb > 0) & (va == 0)
    print(
        f"  only A covers {int(only_a.sum())} points ({float(w[only_a].sum()):g} weight), "
        f"only B {int(only_b.sum())} ({float(w[only_b].sum()):g}), both {int(((va > 0) & (vb > 0)).sum())}"
    )
    out = (
        Path(args.out) if args.out else Path(args.b).with_name(Path(args.b).stem + "-vs-" + Path(args.a).stem + ".png")
    )
    print(f"  picture: {compare_picture(inst, a, b, out)}")
    return 0


def cmd_design(args) -> int:

    inst, _, _, _ = _open(args)
    result = None
    if args.result:
        result = load_result(args.result)
    app = designer.run(inst, result, port=args.port, open_browser=not args.no_browser)
    print(f"designer of {inst.name} (profile {inst.meta.get('profile')}) at {app.url}  (Ctrl-C stops it)", flush=True)
    app.serve_forever()
    return 0


def cmd_export(args) -> int:

    model = _model_from(args, bool(args.orlib))
    inst, _, _, _ = _open(args)
    done = api.export(inst, args.out_file, model, args.fmt, args.path, reduced=args.reduced)
    print(f"wrote {done.summary()}; {model.kind}, {'maximize' if model.maximize else 'minimize'}")
    print(f"      {done.names_file} (variable names -> pose ids)")
    if done.note:
        print(f"note: {done.note}")
    return 0


def cmd_bench(args) -> int:

    grid = load_grid(args.grid)
    if args.workers is not None and args.dask is None:
        raise InputError("--workers sizes the LocalCluster of --dask")
    path = api.bench(
        grid,
        args.out,
        dask=args.dask,
        workers=args.workers,
        share=args.share,
        max_runs=args.max_runs,
        threads=args.threads,
        progress=False if args.quiet else None,
    )
    rows = [r for r in read_results(path) if r.get("grid") == grid.name]
    bad = [r for r in rows if r.get("status") == "error" or (r.get("objective") is not None and not r.get("verified"))]
    print(f"{len(rows)} runs in {path}" + (f"; {len(bad)} failed or unverified" if bad else ""))
    return 1 if bad else 0


def cmd_tables(args) -> int:
    for f in args.results or []:
        if not Path(f).is_file():
            raise InputError(f"{f}: no such results file (a .jsonl file that cpo bench wrote)")
    for p in build_tables(args.results or None, args.out, plots=not args.no_plots):
        print(p)
    return 0


def cmd_list(_args) -> int:

    for e in api.catalog():
        print(f"{e['name']:24s} {e['profile']:9s} {e['description']}")
    return 0


def cmd_params(args) -> int:
    """The instance parameters of a profile, for ``-s KEY=VALUE``."""
    rows = parameter_table(args.profile)
    print(f"instance parameters of the {args.profile} profile (-s KEY=VALUE; a short name or the dotted key):")
    width = max(len(r[0]) for r in rows)
    for key, short, kind, default in rows:
        print(f"  {key:{width}s}  {short:14s} {kind:18s} {default!r}")
    return 0


def cmd_presets(_args) -> int:

    for p in api.presets():
        over = " ".join(f"{k}={v}" for k, v in p["overrides"].items())
        print(f"{p['name']:20s} {p['profile']:9s} {over}\n{'':31s}{p['description']}")
    return 0


def cmd_methods(args) -> int:

    if args.markdown:
        print(markdown_table())
        return 0
    for m in api.methods(args.family):
        opts = ", ".join(f"{k}={v}" for k, v in m["options"].items()) or "-"
        print(
            f"{m['name']:16s} {m['family']:10s} {'/'.join(m['models'])}\n{'':28s}{m['summary']}\n{'':28s}options: "
            f"{opts}"
        )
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
