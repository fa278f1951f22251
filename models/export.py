"""Writing a model for any MIP solver (MPS or LP) with a JSON sidecar that maps variable
names back to pose ids (and point variables to point ids)."""

from __future__ import annotations

import json
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

from cpo.core.atomic import atomic_write_text, publish_mode
from cpo.core.errors import InputError
from cpo.generators.continuous import continuous_model

from . import pyomo_model
from .highs_model import new_highs, write_model
from .matrix import build_matrix
from .minlp import build, write_nl
from .paths import choose_path
from .problem import Model
from .reductions import reduce_problem

FORMATS = ("mps", "lp")  # and "nl" for the continuous-orientation MINLP

NOT_IN_THE_FILE = (
    "the file holds the model after cpo's exact reductions only: not its LP-based fixing, warm start or "
    "Lagrangian bound, so a MIP solver given the file may work much harder than `cpo solve --method highs`, "
    "which uses them; `cpo export --reduced` writes the model after LP fixing (max coverage)"
)


@dataclass(frozen=True)
class Exported:
    """What :func:`export_model` wrote: the model file, the names file (JSON: variable
    names -> pose ids and point ids, the reductions, the instance's provenance), the model's
    size as the file states it (rows, columns, nonzeros, read back; None for .nl) and bytes."""

    model_file: Path
    names_file: Path
    format: str
    rows: int | None
    columns: int | None
    nonzeros: int | None
    size_bytes: int
    note: str = ""

    def summary(self) -> str:
        size = (
            f"{self.rows:,} rows x {self.columns:,} columns, {self.nonzeros:,} nonzeros, "
            if self.rows is not None
            else ""
        )
        return f"{self.model_file} ({self.format}: {size}{self.size_bytes / 2**20:.1f} MiB)"


def _read_back(path: Path) -> tuple[int, int, int]:
    """(rows, columns, nonzeros) of an MPS or LP file, as HiGHS reads it."""
    import highspy

    h = new_highs()
    if h.readModel(str(path)) != highspy.HighsStatus.kOk:
        raise InputError(f"{path}: HiGHS cannot read back the model file just written")
    return int(h.getNumRow()), int(h.getNumCol()), int(h.getNumNz())


FIXED_NOTE = (
    "the file holds the model after cpo's exact reductions and its LP reduced-cost fixing against "
    "the incumbent {incumbent:g} (kept in the file): every solution better than the incumbent, and the "
    "incumbent itself, is in it, so its optimum is the instance's; cpo's warm start and Lagrangian bound "
    "are not in it"
)


def check_target(path: str | os.PathLike) -> Path:
    """The model file to write, refused before any work when it is a folder or its folder
    cannot be made (a clear error, not a traceback after the reductions)."""
    path = Path(path)
    if path.is_dir():
        raise InputError(f"{path}: a folder; expected a model file to write (e.g. {path / 'model.mps'})")
    if path.parent.exists() and not path.parent.is_dir():
        raise InputError(f"{path}: {path.parent} is not a folder")
    return path


def _format_of(path: Path, fmt: str | None) -> str:
    """The format to write: ``fmt``, or the file's suffix; a suffix naming another format is refused."""
    given = path.suffix.lstrip(".").lower()
    if fmt and given in (*FORMATS, "nl") and given != fmt.lower():
        raise InputError(f"{path.name}: a .{given} file cannot hold the {fmt} format; name it .{fmt.lower()}")
    return (fmt or given).lower()


def export_model(
    instance,
    spec: Model,
    path: str | os.PathLike,
    fmt: str | None = None,
    modelling: str = "auto",
    reduced=None,
) -> Exported:
    """Write ``spec`` on ``instance`` to ``path``; returns what was written (:class:`Exported`).

    fmt: "mps" or "lp" (default: from the suffix); modelling: "pyomo" (Pyomo's writers,
    symbolic names), "matrix" (HiGHS's writer from the sparse model) or "auto", chosen as
    for solving (:func:`cpo.models.paths.choose_path`); reduced: (the problem to write, a
    Reduced over the instance's poses, and what made it: {"incumbent": ..., ...}) instead of
    the exact reductions alone (``cpo export --reduced``: after LP fixing)."""
    path = check_target(path)
    fmt = _format_of(path, fmt)
    if spec.continuous:
        if fmt != "nl":
            raise InputError(f"the continuous model is a MINLP: export it as nl (AMPL), got {fmt!r}")
        return _export_minlp(instance, spec, path)
    if fmt not in FORMATS:
        raise InputError(
            f"export format must be mps or lp (nl for the continuous model), got {fmt!r} (from {path.name})"
        )
    red, made = (reduce_problem(instance, spec), None) if reduced is None else reduced
    note = NOT_IN_THE_FILE if made is None else FIXED_NOTE.format(incumbent=made["incumbent"])
    layer = choose_path(modelling)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=".cpo-export-", suffix=f".{fmt}", dir=path.parent)
    os.close(fd)
    try:
        if layer == "pyomo":
            m = pyomo_model(red, spec)
            _, smap_id = m.write(tmp, format=fmt, io_options={"symbolic_solver_labels": True})
            smap = m.solutions.symbol_map[smap_id]
            sym = smap.byObject
            x_names = {sym[id(m.x[p])]: int(red.pose_ids[p]) for p in m.P if id(m.x[p]) in sym}
            c_names = (
                {sym[id(m.c[j])]: int(red.point_ids[j]) for j in m.J if id(m.c[j]) in sym} if hasattr(m, "c") else {}
            )
        else:
            mm = build_matrix(red, spec)
            write_model(mm, tmp)
            names = mm.var_names()
            x_names = {names[i]: int(red.pose_ids[i]) for i in range(mm.n_x)}
            c_names = {}
            if "c" in mm.blocks:
                a, b = mm.blocks["c"]
                c_names = {names[a + j]: int(red.point_ids[j]) for j in range(b - a)}
        rows, cols, nnz = _read_back(Path(tmp))  # the temporary file has the format's suffix
        publish_mode(tmp)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    names = _sidecar(
        path,
        instance,
        spec,
        {
            "exact_n": spec.exact_n,
            "one_per_position": spec.one_per_position,
            "sense": "maximize" if spec.maximize else "minimize",
            "format": fmt,
            "path": layer,
            "pose_variables": x_names,
            "point_variables": c_names,
            "uncoverable_points": [int(u) for u in red.uncoverable],
            "reductions": red.report,
            "note": "the objective of the file equals the model's objective on the instance: reductions are exact; "
            "merged points carry summed weights",
            "not_in_the_file": note,
            "fixing": made,
            "rows": rows,
            "columns": cols,
            "nonzeros": nnz,
        },
    )
    return Exported(path, names, fmt, rows, cols, nnz, path.stat().st_size, note)


def _export_minlp(instance, spec: Model, path: Path) -> Exported:
    """The continuous-orientation MINLP (:mod:`cpo.models.minlp`) as an AMPL .nl file, with
    a sidecar naming its mount variables (x[m]: camera at mount m; psi[m], theta[m]: its yaw
    offset from the mount's heading and its pitch, radians)."""

    model = continuous_model(instance)
    m = build(model, spec.n)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=".cpo-export-", suffix=".nl", dir=path.parent)
    os.close(fd)
    try:
        write_nl(m, tmp)
        publish_mode(tmp)
        os.replace(tmp, path)
        row = Path(tmp).with_suffix(".row")
        col = Path(tmp).with_suffix(".col")
        for f, ext in ((row, ".row"), (col, ".col")):  # Pyomo's symbolic names beside the .nl
            if f.exists():
                publish_mode(f)
                os.replace(f, path.with_suffix(ext))
    except BaseException:
        for f in (Path(tmp), Path(tmp).with_suffix(".row"), Path(tmp).with_suffix(".col")):
            f.unlink(missing_ok=True)
        raise
    names = _sidecar(
        path,
        instance,
        spec,
        {
            "sense": "maximize",
            "format": "nl",
            "mounts": [int(k) for k in m.M],
            "variables": "x[m] binary: a camera at mount m; psi[m], theta[m]: its yaw offset from the mount's "
            "heading and its pitch (radians); z[m,j]: m sees point j; c[j]: point j covered",
            "pairs": len(m._pairs[0]),
        },
    )
    return Exported(path, names, "nl", None, None, None, path.stat().st_size)


def _sidecar(path: Path, instance, spec: Model, fields: dict) -> Path:
    """The JSON beside a model file: the instance, its provenance, the model and ``fields``."""
    sidecar = path.with_name(path.name + ".json")
    head = {"instance": instance.name, "provenance": instance.provenance(), "model": spec.kind, "n": spec.n}
    return atomic_write_text(sidecar, json.dumps(head | fields, indent=1) + "\n")
