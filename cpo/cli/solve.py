"""``cpo solve``: a model and a method from the command line, the solve (or the Pareto
front), a scene's dense evaluation, the written results. It imports only what a solve
uses (not the API's benchmark, export or supervoxel layers)."""

from __future__ import annotations

import dataclasses
import math
from datetime import datetime

from cpo.analysis.pictures import front_picture
from cpo.analysis.scene_eval import dense_seconds, evaluate_dense
from cpo.core.errors import InputError
from cpo.core.params import apply_overrides, coerce
from cpo.core.quality import parse
from cpo.core.timing import Deadline
from cpo.generators.rules import rule_of
from cpo.generators.scene import evaluation_points, spec_of
from cpo.instances.catalog import samples
from cpo.models.specs import KCoverage, MaxCoverage, SetCover, field_names, model_class
from cpo.solvers import registry
from cpo.solvers.plan import Plan, deadline_of, execute, plan
from cpo.solvers.result import load_result
from cpo.solvers.starts import start_poses

from . import outputs
from .keys import MODEL_KEYS
from .report import front_table, instance_summary
from .source import open_source


def model_from(args, orlib: bool):
    """The typed model of ``--model`` and ``-p KEY=VALUE`` (validated before anything is
    built)."""
    values = dict(args.model_params)
    unknown = sorted(set(values) - set(MODEL_KEYS))
    if unknown:
        raise InputError(f"-p {unknown[0]}: not a model field; expected one of {', '.join(MODEL_KEYS)}")
    quality = values.pop("quality", None)
    unicost = coerce(values.pop("unicost", "false"), bool, "-p unicost")
    if quality and "view_values" in values:
        raise InputError("give either -p quality=... or -p view_values=..., not both")
    if getattr(args, "pareto", None) is not None:  # the front is of max coverage, on an OR-Library file too
        if args.model not in (None, "max-coverage"):
            raise InputError(f"--pareto: the Pareto front is of max coverage, not of --model {args.model}")
        cls, base = MaxCoverage, {}
    elif args.model is None:  # k-coverage when a quality is given; an OR-Library file is a set cover
        cls, base = (KCoverage if (quality or "view_values" in values) else SetCover if orlib else MaxCoverage), {}
    elif orlib and args.model == "max-coverage":
        cls, base = SetCover, {}
    else:
        cls, base = model_class(args.model)
    base["one_per_position"] = not orlib
    if "cost_column" in field_names(cls) and (cls is SetCover or "budget" in values):  # costs count there only
        base["cost_column"] = "cost" if orlib and not unicost else None
    if cls is KCoverage and quality:
        base["view_values"] = parse(quality).values
    try:
        model = apply_overrides(cls(**base), values)
    except InputError as e:
        kind = args.model or cls(**base).kind
        raise InputError(f"-p: {e} (the fields of {kind}: {', '.join(field_names(cls))})") from None
    return model


def plan_of(args) -> Plan:
    """The command's validated plan (:func:`cpo.solvers.plan.plan`): the model of --model
    and -p (on a scene without --model, the scene's own with the -p fields), the method
    spec with -o options, --gap, --seed, --threads, --pareto."""
    if args.time_limit is not None and not (args.time_limit > 0 and math.isfinite(args.time_limit)):
        raise InputError(f"--time-limit: the time limit must be a positive number of seconds, got {args.time_limit}")
    if not 0 <= args.gap < 1:  # before the instance is built or loaded
        raise InputError(f"--gap: the relative gap must be in [0, 1), got {args.gap}")
    model = model_from(args, bool(args.orlib))
    given = None
    if args.model is None and args.pareto is None:
        given = {k: v for k, v in args.model_params.items() if k not in ("quality", "unicost")}
    p = plan(
        model,
        args.method,
        gap=args.gap,
        seed=args.seed,
        threads=args.threads,
        pareto=args.pareto,
        scene_default=given,
        scene_quality=args.model_params.get("quality"),
        **args.options,
    )
    if args.start and "start" not in {f.name for f in dataclasses.fields(p.options)}:
        raise InputError(f"--start: {p.name} does not start from a design (the exact methods and local-search do)")
    return p


def _dense_seconds(args, inst, model) -> float:
    """What a scene's dense evaluation of the design will take (0 when none is wanted)."""
    if inst.meta.get("profile") != "scene" or args.no_dense or args.pareto is not None:
        return 0.0
    spec = spec_of(inst)
    return dense_seconds(spec, int(getattr(model, "n", None) or spec.n_cameras))


def _with_dense(args, inst, results, deadline: Deadline) -> list:
    """Each scene Result with its score on the scene's dense evaluation sampling
    (``extra["dense_evaluation"]``, :func:`cpo.analysis.scene_eval.evaluate_dense`), or the
    reason it has none (``extra["dense_note"]``: the time limit is spent)."""
    if inst.meta.get("profile") != "scene" or args.no_dense:
        return results
    spec, points, out = spec_of(inst), None, []
    if spec.evaluation_spacing_m is None:
        return results
    for r in results:
        need, left = dense_seconds(spec, len(r.cameras)), deadline.remaining()
        if not r.cameras:
            out.append(r)
        elif left is not None and left < need + outputs.OUTPUTS_S:
            note = (
                f"not computed: it takes about {need:.0f} s and {max(0.0, left):.0f} s of the time limit are left "
                "(a longer --time-limit, or evaluate_dense in Python)"
            )
            out.append(dataclasses.replace(r, extra={**r.extra, "dense_note": note}))
        else:
            points = evaluation_points(spec, rule_of(inst).caster) if points is None else points
            dense = evaluate_dense(inst, r.cameras, points=points)
            out.append(dataclasses.replace(r, extra={**r.extra, "dense_evaluation": dense}))
    return out


def _start(args, inst) -> dict:
    """--start: the method option ``start``, the saved Result's cameras as this instance's poses."""
    if not args.start:
        return {}
    begin = load_result(args.start)
    if (begin.provenance or {}).get("params_digest") != inst.meta.get("cache_key"):
        raise InputError(f"--start {args.start}: that result is on another instance (or other parameters)")
    return {"start": start_poses(inst, begin)}


def cmd_solve(args) -> int:
    p = plan_of(args)  # validated before anything is built
    # the limit covers the whole command: from the process's start when run as a program
    deadline = deadline_of(args.time_limit, args.started)
    outputs.check_outputs(args)  # --json and --out, before the instance is built
    if args.name is not None and samples(args.name):  # before the build (Plan.on checks any instance again)
        sampling = coerce(args.instance_params.get("seed", 0), int, "-s seed")
        registry.check_seed(args.name, sampling, args.method, args.seed)
    inst, folder, hit, t_inst = open_source(args)
    outputs.check_outputs(args, inst)  # the instance's results folder, before the solve
    if not hit:
        print(instance_summary(inst, folder, False))
    if args.start:
        p = dataclasses.replace(p, options=dataclasses.replace(p.options, **_start(args, inst)))
    solve_by = outputs.leave_time_for_outputs(args, deadline, _dense_seconds(args, inst, p.model_on(inst)))
    answer = execute(p, inst, solve_by, progress=None if not args.quiet else False)
    results = list(answer.results) if p.pareto is not None else [answer]
    # start-up: the interpreter's start and cpo's imports before the command ran (they count
    # towards --time-limit when run as a program; 0 when main() is called in a process)
    first = {"start-up": round(args.entered - deadline.start, 4), "instance": round(t_inst, 4)}
    results = [dataclasses.replace(r, timings_s={**first, **r.timings_s}) for r in results]
    if p.pareto is None:
        outputs.write_outputs(args, inst, _with_dense(args, inst, results, deadline), folder, deadline=deadline)
    else:
        _write_front(args, inst, p, answer, results, folder, deadline)
    bad = [r for r in results if r.status == "error" or (r.has_solution and not r.verified)]
    if bad:
        return 1
    return outputs.EXIT_INFEASIBLE if any(r.status == "infeasible" for r in results) else 0


def _write_front(args, inst, p: Plan, front, results, folder, deadline: Deadline) -> None:
    """A Pareto front's files: one Result per n solved (the n the time limit left no time
    for get none; the table lists them), the table, the front's picture."""
    written = [r for r in results if r.has_solution]
    if len(written) < len(results):
        print(f"  n = {len(written) + 1}..{len(results)}: not started, the time limit was spent (no files)")
    outputs.write_outputs(args, inst, written, folder, summaries=False, deadline=deadline)
    print(f"pareto front with {p.name} on {inst.name} (profile {inst.meta.get('profile')}):")
    print(front_table(front))
    if args.no_picture:
        return
    if deadline.limit is not None and deadline.remaining() < outputs.PICTURE_S:
        print("  no front picture: the time limit is spent")
        return
    stamp = datetime.now().strftime("%Y%m%d-%H%M%S")
    target = outputs.results_folder(args, inst) / f"{stamp}-pareto-n1-{p.pareto}.png"
    print(f"  front: {front_picture(front, target)}")
