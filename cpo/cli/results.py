"""The commands on saved Results: ``cpo show``, ``cpo compare`` and ``cpo design``."""

from __future__ import annotations

from pathlib import Path

from cpo import designer
from cpo.analysis.pictures import compare_picture, result_picture
from cpo.core.atomic import reserve
from cpo.core.errors import InputError
from cpo.generators.rules import rule_of
from cpo.instances.build import (
    instance_of_result,
)
from cpo.solvers.result import load_result
from cpo.solvers.settle import reverified

from .report import result_summary
from .source import open_source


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


def _png(out) -> None:
    if out and Path(out).suffix.lower() != ".png":
        raise InputError(f"--out {out}: the picture is a PNG; name the file .png")


def cmd_show(args) -> int:
    _png(args.out)
    saved = load_result(args.result)
    inst = instance_of_result(saved.provenance)
    r = reverified(inst, saved)  # what the cameras give, never what the file claims
    print(result_summary(inst, r))
    for line in _foreign_poses(inst, r.cameras):
        print(f"  note: {line}")
    was = r.extra.get("saved")
    if was:
        obj = "-" if was["objective"] is None else f"{was['objective']:.6g}"
        print(
            f"  re-evaluated from the cameras: DIFFERENT from the file, which says objective {obj}, "
            f"{was['coverage_pct']:.2f} %, verified={was['verified']}"
        )
    elif r.cameras:
        print(f"  re-evaluated from the cameras: {r.coverage_pct:.2f} % (the same as saved)")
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


def cmd_compare(args) -> int:
    _png(args.out)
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

    inst, _, _, _ = open_source(args)
    result = None
    if args.result:
        result = load_result(args.result)
    app = designer.run(inst, result, port=args.port, open_browser=not args.no_browser)
    print(f"designer of {inst.name} (profile {inst.meta.get('profile')}) at {app.url}  (Ctrl-C stops it)", flush=True)
    app.serve_forever()
    return 0
