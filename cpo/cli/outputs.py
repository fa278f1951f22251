"""What a command writes: the result folder (checked writable before any work), the
Result files, the scene file and the picture, and the time kept for them."""

from __future__ import annotations

import dataclasses
import os
import tempfile
from datetime import datetime
from pathlib import Path

from cpo.analysis.pictures import result_picture
from cpo.analysis.scene import write_scene
from cpo.core.atomic import reserve
from cpo.core.errors import InputError, OutputError
from cpo.core.paths import cache_dir, inside, results_dir, safe_name
from cpo.core.timing import Deadline

from .report import result_summary

EXIT_INFEASIBLE = 3  # the model has no solution (the Result, with the reason, is still written)
PICTURE_S = 1.5  # about what a result picture costs (matplotlib's import and drawing)
OUTPUTS_S = PICTURE_S + 1.5  # the picture, the scene file, the JSON and what a method overruns by


def leave_time_for_outputs(args, deadline: Deadline, dense_s: float = 0.0) -> Deadline:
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


def results_folder(args, inst) -> Path:
    """Where a command's result files go: --out, else the results folder's subfolder named
    after the instance as a safe name (a name read from a file never climbs out of it)."""
    if args.out:
        return Path(args.out)
    return inside(results_dir() / safe_name(inst.name, "instance"), results_dir(), "the results folder")


def check_outputs(args, inst=None) -> None:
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
        targets.append((results_folder(args, inst), "--out" if args.out else "the results folder"))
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


def write_outputs(args, inst, results, folder, summaries: bool = True, deadline=None) -> None:

    stamp = datetime.now().strftime("%Y%m%d-%H%M%S")
    out_dir = results_folder(args, inst)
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
