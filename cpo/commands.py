"""The commands of the ``cpo`` command line: each turns parsed arguments into one call of the
Python API (:mod:`cpo.api`), prints the report and writes the files."""

from __future__ import annotations

import json
import sys
from datetime import datetime
from pathlib import Path

from cpo.errors import InputError


def _model_from(args, orlib: bool):
    """The typed model of the arguments (validated before anything is built)."""
    from cpo.models.specs import Biobjective, KCoverage, MaxCoverage, SetCover

    opp = not args.allow_shared_positions and not orlib
    if args.quality and args.view_values:
        raise InputError("give either --quality or --view-values, not both")
    kind = args.model or ("k-coverage" if (args.quality or args.view_values) else "max-coverage")
    if orlib and kind == "max-coverage":
        kind = "set-cover"
    n = 5 if args.n is None else args.n
    cost = args.cost_column or ("cost" if orlib and not args.unicost else None)
    if kind in ("max-coverage", "max-coverage-linearized", "max-coverage-continuous", "pareto"):
        kw = {
            "n": n,
            "exact_n": not args.at_most,
            "one_per_position": opp,
            "cost_column": cost,
            "budget": args.budget,
            "reduce": not args.no_reduce,
            "products": args.products,
            "form": "linearized" if kind == "max-coverage-linearized" else "compact",
            "continuous": kind == "max-coverage-continuous",
        }
        if args.max_products:
            kw["max_products"] = args.max_products
        model = MaxCoverage(**kw)
    elif kind == "set-cover":
        model = SetCover(
            p=1.0 if args.p is None else args.p, one_per_position=opp, cost_column=cost, reduce=not args.no_reduce
        )
    elif kind == "k-coverage":
        kw = {"n": n, "exact_n": not args.at_most, "one_per_position": opp, "reduce": not args.no_reduce}
        if args.quality:
            from cpo.models.quality import parse

            kw["view_values"] = parse(args.quality).values
        if args.view_values:
            try:
                kw["view_values"] = tuple(float(v) for v in args.view_values.split(","))
            except ValueError:
                raise InputError(f"--view-values: expected numbers like 1,1.5, got {args.view_values!r}") from None
        model = KCoverage(**kw)
    else:
        model = Biobjective(p=0.95 if args.p is None else args.p, one_per_position=opp)
    if hasattr(model, "spec"):
        model.spec()  # validates n, p, view values, ...
    return model


def _method_values(args) -> dict:
    """Method options given by their own flags and by --option KEY=VALUE."""
    from cpo.params import parse_assignments

    v: dict = {}
    for flag, key in (
        ("inner", "inner"),
        ("l", "l"),
        ("mr_rules", "rules"),
        ("target", "target"),
        ("path", "path"),
        ("log_file", "log_file"),
    ):
        if getattr(args, flag, None) is not None:
            v[key] = getattr(args, flag)
    if args.k:
        v["k"] = tuple(args.k)
    if args.mr_m:
        v["m"] = tuple(args.mr_m)
    if args.verbose:
        v["verbose"] = True
    v.update(parse_assignments(args.option))
    return v


def _open(args, client=None):
    """(instance, folder or None, cache hit, seconds) of the command's source (client: a
    distributed.Client for a physical build)."""
    import time

    from cpo.instances.build import build_instance, open_instance
    from cpo.instances.parameters import overrides_from

    from .cli import instance_values

    t = time.perf_counter()
    if getattr(args, "orlib", None):
        from cpo.instances.orlib import read_set_cover

        inst = read_set_cover(args.orlib, fmt=args.orlib_format, unicost=args.unicost)
        return inst, None, True, time.perf_counter() - t
    over = overrides_from(instance_values(args))
    preset = getattr(args, "preset", None)
    if args.name is not None:
        from cpo.instances.catalog import CATALOG

        if args.name in CATALOG:
            res = build_instance(
                args.name,
                profile=args.profile,
                overrides=over,
                preset=preset,
                instance_name=args.instance_name,
                force=getattr(args, "force", False),
                out_dir=getattr(args, "out", None) if args.command == "instance" else None,
                client=client,
            )
        else:
            res = open_instance(args.name, profile=args.profile, overrides=over, preset=preset)
    else:
        res = build_instance(
            voxels=args.voxels,
            mesh=args.mesh,
            scene=args.scene,
            profile=args.profile,
            overrides=over,
            preset=preset,
            instance_name=args.instance_name,
            force=getattr(args, "force", False),
            out_dir=getattr(args, "out", None) if args.command == "instance" else None,
            client=client,
        )
    return res.instance, res.folder, res.cache_hit, time.perf_counter() - t


def cmd_instance(args) -> int:
    from .report import instance_summary

    if args.dask is None:
        if args.workers is not None:
            raise InputError("--workers sizes the LocalCluster of --dask")
        inst, folder, hit, _ = _open(args)
    else:
        from cpo.analysis.dask_grid import dask_client

        with dask_client(None if args.dask == "local" else args.dask, args.workers) as client:
            inst, folder, hit, _ = _open(args, client)
    if args.json:
        print(
            json.dumps(
                {
                    "folder": str(folder),
                    "cache_hit": hit,
                    "counts": inst.summary(),
                    "provenance": inst.provenance(),
                    "timings_s": dict(inst.meta.get("timings_s", {})),
                },
                indent=2,
                default=str,
            )
        )
    else:
        print(instance_summary(inst, folder, hit))
    return 0


PICTURE_S = 1.5  # about what a result picture costs (matplotlib's import and drawing)


def _write_outputs(args, inst, results, folder, summaries: bool = True, deadline=None) -> None:
    from cpo.paths import results_dir

    from .report import result_summary

    stamp = datetime.now().strftime("%Y%m%d-%H%M%S")
    out_dir = Path(args.out) if args.out else results_dir() / (inst.name or "instance")
    for r in results:
        if summaries:
            print(result_summary(inst, r))
        run = f"{stamp}-{r.model}-{r.method.replace(':', '-')}-n{len(r.cameras)}"
        target = Path(args.json) if args.json and len(results) == 1 else out_dir / f"{run}.json"
        r.to_json(target)
        print(f"  files: {target}" if summaries else f"  n = {len(r.cameras)}: {target}")
        if not summaries:
            continue
        if not args.no_scene and r.cameras and inst.has_geometry:
            from cpo.analysis.scene import write_scene

            scene = out_dir / f"{run}-scene.vtk"
            write_scene(inst, r.cameras, scene)
            print(f"         {scene}  (ParaView: colour by 'part')")
        if not args.no_picture and r.cameras and inst.has_geometry:
            if deadline is not None and deadline.limit is not None and deadline.remaining() < PICTURE_S:
                print(f"         no picture: the time limit is spent (cpo show {target} draws it)")
            else:
                from cpo.analysis.pictures import result_picture

                print(f"         {result_picture(inst, r, target.with_suffix('.png'))}")
        if folder is not None:
            print(f"         instance: {folder}/")


def cmd_solve(args) -> int:
    import dataclasses

    from cpo import api
    from cpo.solvers import registry
    from cpo.timing import Deadline

    if args.time_limit is not None and not args.time_limit > 0:
        raise InputError(f"--time-limit: the time limit must be positive (seconds), got {args.time_limit}")
    deadline = Deadline.of(args.time_limit)  # the limit covers the whole command
    orlib = bool(args.orlib)
    model = _model_from(args, orlib)
    method, spec_values = registry.parse(args.method)
    values = spec_values | _method_values(args)
    method.make_options(values)  # validate before building anything
    if args.model == "pareto" and method.family != "exact":
        raise InputError(f"--model pareto needs an exact method, got {method.name}")
    if hasattr(model, "spec"):
        registry.check_model(method, model.spec().kind)
    inst, folder, hit, t_inst = _open(args)
    if not hit:
        from .report import instance_summary

        print(instance_summary(inst, folder, False))
    if args.model is None and inst.meta.get("profile") == "scene":
        model = api.scene_model(
            inst,
            n=args.n,
            quality=args.quality,
            view_values=model.view_values if args.view_values else None,
            exact_n=not args.at_most,
            one_per_position=not args.allow_shared_positions,
        )
        registry.check_model(method, "k-coverage")
    progress = None if not args.quiet else False
    if args.model == "pareto":
        front = api.pareto(
            inst,
            args.n_max,
            method.name,
            gap=args.gap,
            seed=args.solver_seed,
            threads=args.solver_threads,
            one_per_position=model.one_per_position,
            progress=progress,
            deadline=deadline,
        )
        from .report import front_table

        results = list(front.results)
    else:
        extra = {}
        if args.start:
            from cpo.design import start_poses
            from cpo.solvers.result import load_result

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
                seed=args.solver_seed,
                threads=args.solver_threads,
                progress=progress,
                deadline=deadline,
                **_method_values(args),
                **extra,
            )
        ]
    results = [dataclasses.replace(r, timings_s={"instance": round(t_inst, 4), **r.timings_s}) for r in results]
    _write_outputs(args, inst, results, folder, summaries=args.model != "pareto", deadline=deadline)
    if args.model == "pareto":
        print(f"pareto front with {method.name} on {inst.name} (profile {inst.meta.get('profile')}):")
        print(front_table(front))
        if args.no_picture:
            pass
        elif deadline.limit is not None and deadline.remaining() < PICTURE_S:
            print("  no front picture: the time limit is spent")
        else:
            from cpo.analysis.pictures import front_picture
            from cpo.paths import results_dir

            out_dir = Path(args.out) if args.out else results_dir() / (inst.name or "instance")
            stamp = datetime.now().strftime("%Y%m%d-%H%M%S")
            print(f"  front: {front_picture(front, out_dir / f'{stamp}-pareto-n1-{args.n_max}.png')}")
    bad = [r for r in results if r.status == "error" or (r.has_solution and not r.verified)]
    return 1 if bad else 0


def cmd_show(args) -> int:
    from cpo.analysis.pictures import result_picture
    from cpo.instances.build import instance_of_result
    from cpo.solvers.result import load_result

    from .report import result_summary

    r = load_result(args.result)
    inst = instance_of_result(r.provenance)
    again = inst.rule.evaluate(r.cameras).views if r.cameras else None
    print(result_summary(inst, r))
    if again is not None:
        seen = float(inst.weights[again > 0].sum())
        same = "the same as saved" if seen == r.covered_weight else "DIFFERENT from the saved value"
        print(f"  re-evaluated now: {100 * seen / float(inst.weights.sum()):.2f} % ({same})")
    out = Path(args.out) if args.out else Path(args.result).with_suffix(".png")
    print(f"  picture: {result_picture(inst, r, out)}")
    return 0


def cmd_compare(args) -> int:
    from cpo.analysis.pictures import compare_picture
    from cpo.instances.build import instance_of_result
    from cpo.solvers.result import load_result

    a, b = load_result(args.a), load_result(args.b)
    if (a.provenance or {}).get("params_digest") != (b.provenance or {}).get("params_digest"):
        raise InputError(
            f"{args.a} and {args.b} are results on different instances (parameter digests "
            f"{str(a.provenance.get('params_digest'))[:10]} and {str(b.provenance.get('params_digest'))[:10]})"
        )
    inst = instance_of_result(a.provenance)
    va, vb = inst.rule.evaluate(a.cameras).views, inst.rule.evaluate(b.cameras).views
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
    from cpo import designer

    inst, _, _, _ = _open(args)
    result = None
    if args.result:
        from cpo.solvers.result import load_result

        result = load_result(args.result)
    app = designer.run(inst, result, port=args.port, open_browser=not args.no_browser)
    print(f"designer of {inst.name} (profile {inst.meta.get('profile')}) at {app.url}  (Ctrl-C stops it)", flush=True)
    app.serve_forever()
    return 0


def cmd_export(args) -> int:
    from cpo import api

    model = _model_from(args, bool(args.orlib))
    inst, _, _, _ = _open(args)
    model_path, sidecar = api.export(inst, args.out_file, model, args.fmt, args.path)
    spec = model.spec()
    print(f"wrote {model_path} ({spec.kind}, {'maximize' if spec.maximize else 'minimize'})")
    print(f"      {sidecar} (variable names -> pose ids)")
    return 0


def cmd_bench(args) -> int:
    from cpo import api
    from cpo.analysis.harness import load_grid, read_results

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
        threads=args.solver_threads,
        progress=False if args.quiet else None,
    )
    rows = [r for r in read_results(path) if r.get("grid") == grid.name]
    bad = [r for r in rows if r.get("status") == "error" or (r.get("objective") is not None and not r.get("verified"))]
    print(f"{len(rows)} runs in {path}" + (f"; {len(bad)} failed or unverified" if bad else ""))
    return 1 if bad else 0


def cmd_tables(args) -> int:
    from cpo.analysis.tables import build_tables

    for p in build_tables(args.results or None, args.out, plots=not args.no_plots):
        print(p)
    return 0


def cmd_list(args) -> int:
    from cpo import api

    for e in api.catalog():
        print(f"{e['name']:24s} {e['profile']:9s} {e['description']}")
    return 0


def cmd_presets(args) -> int:
    from cpo import api

    for p in api.presets():
        over = " ".join(f"{k}={v}" for k, v in p["overrides"].items())
        print(f"{p['name']:20s} {p['profile']:9s} {over}\n{'':31s}{p['description']}")
    return 0


def cmd_methods(args) -> int:
    from cpo import api

    if args.markdown:
        from cpo.solvers.registry import markdown_table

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
    from cpo.instances.build import open_instance

    from .report import instance_summary

    res = open_instance(args.target, profile=args.profile)
    print(instance_summary(res.instance, res.folder, True))
    return 0


def cmd_data(args) -> int:
    from cpo.instances.data import FILES, DataStore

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
