"""The ``cpo`` command line: argument parsing only; every command calls the Python API
(:mod:`cpo.commands`). Makefile targets are thin wrappers around it.

One grammar for everything that is not the source or a limit: model fields as
``-p KEY=VALUE`` (``-p n=5 -p exact_n=false``), method options as ``-o KEY=VALUE`` (or in
the method spec, ``--method multires:highs@k=95``), instance parameters as ``-s KEY=VALUE``
(short names or dotted keys; ``cpo params PROFILE`` lists them). The flags of 0.2 keep
working for one release: each prints the new spelling on stderr (:data:`LEGACY`)."""

from __future__ import annotations

import argparse
import importlib
import sys
import time

from cpo.core.errors import Error, InputError
from cpo.core.memory import memory_limit
from cpo.core.params import parse_assignments
from cpo.core.provenance import version
from cpo.core.timing import process_start
from cpo.instances.catalog import DEFAULT_INSTANCE

# the model kinds as the command line spells them (cpo.models.problem.ModelKind, and pareto);
# written out so that parsing loads nothing of the models
MODELS = (
    "max-coverage",
    "max-coverage-linearized",
    "max-coverage-continuous",
    "set-cover",
    "k-coverage",
    "biobjective",
    "pareto",
)
PROFILES = ("thesis", "physical", "pub4", "scene")
LIST_KEYS = ("zones", "points.zones")  # instance parameters that take one value per -s

# The flags of 0.2, kept for one release: flag -> (where, key, argparse keywords, value of a
# switch). where: "s" an instance parameter, "p" a model field, "o" a method option, or an
# attribute of the parsed arguments ("method", "seed", "threads").
_INSTANCE = {
    "--n-cameras": ("n_cameras", {"type": int}),
    "--cov-min": ("cov_min", {"type": int}),
    "--length": ("length", {"type": float}),
    "--unit": ("unit", {}),
    "--up": ("up", {}),
    "--size": ("size", {"type": int}),
    "--remove-ground": ("remove_ground", {}),
    "--spacing": ("spacing", {"type": float}),
    "--min-height": ("min_height", {"type": float}),
    "--camera": ("camera", {}),
    "--hfov": ("hfov", {"type": float}),
    "--vfov": ("vfov", {"type": float}),
    "--near": ("near", {"type": float}),
    "--far": ("far", {"type": float}),
    "--intrinsics": ("intrinsics", {}),
    "--yaw-range": ("yaw_range", {"type": float}),
    "--yaw-step": ("yaw_step", {"type": float}),
    "--pitch-min": ("pitch_min", {"type": float}),
    "--pitch-max": ("pitch_max", {"type": float}),
    "--pitch-step": ("pitch_step", {"type": float}),
    "--points": ("points", {}),
    "--point-spacing": ("point_spacing", {"type": float}),
    "--ring-inner": ("ring_inner", {"type": float}),
    "--ring-outer": ("ring_outer", {"type": float}),
    "--zone": ("zones", {"action": "append"}),
    "--self-max": ("self_max", {"type": float}),
    "--ray-backend": ("ray_backend", {}),
    "--step": ("step", {"type": float}),
    "--steps": ("steps", {"type": int}),
    "--on-plane": ("on_plane", {}),
    "--no-centre": ("centre", {"nargs": 0}, "false"),
}
LEGACY: dict[str, tuple] = {
    "--seed": ("s", "seed", {"type": int}),  # instance and design only: on solve, --seed is the method's
    **{flag: ("s", *spec) for flag, spec in _INSTANCE.items()},
    "--n": ("p", "n", {"type": int}),
    "--at-most": ("p", "exact_n", {"nargs": 0}, "false"),
    "--allow-shared-positions": ("p", "one_per_position", {"nargs": 0}, "false"),
    "--cost-column": ("p", "cost_column", {}),
    "--budget": ("p", "budget", {"type": float}),
    "--p": ("p", "p", {"type": float}),
    "--view-values": ("p", "view_values", {}),
    "--quality": ("p", "quality", {}),
    "--n-max": ("p", "n_max", {"type": int}),
    "--max-products": ("p", "max_products", {"type": int}),
    "--products": ("p", "products", {}),
    "--no-reduce": ("p", "reduce", {"nargs": 0}, "false"),
    "--unicost": ("p", "unicost", {"nargs": 0}, "true"),
    "--orlib-format": ("s", "format", {}),
    "--solver": ("method", "method", {}),
    "--inner": ("o", "inner", {}),
    "--k": ("o", "k", {"action": "append"}),
    "--l": ("o", "l", {}),
    "--mr-m": ("o", "m", {"action": "append"}),
    "--mr-rules": ("o", "rules", {}),
    "--target": ("o", "target", {}),
    "--path": ("o", "path", {}),
    "--log-file": ("o", "log_file", {}),
    "--verbose": ("o", "verbose", {"nargs": 0}, "true"),
    "--solver-threads": ("threads", "threads", {"type": int}),
    "--solver-seed": ("seed", "seed", {"type": int}),
}
_DEFAULTS = {"method": "highs", "seed": 0, "threads": None}
_MODEL_FLAGS = [f for f, v in LEGACY.items() if v[0] == "p"]
_METHOD_FLAGS = [f for f, v in LEGACY.items() if v[0] in ("o", "method", "threads", "seed")]


class _Legacy(argparse.Action):
    """A flag of 0.2: remembered with its new spelling (applied by :func:`normalize`)."""

    def __call__(self, parser, namespace, values, option_string=None):  # noqa: ARG002 (argparse's signature)
        where, key, _, *switch = LEGACY[self.option_strings[0]]
        value = switch[0] if switch else values
        namespace._legacy = [*getattr(namespace, "_legacy", []), (option_string, where, key, value)]


def _add_legacy(p: argparse.ArgumentParser, flags) -> None:
    for flag in flags:
        _, _, kw, *_ = LEGACY[flag]
        kw = {k: v for k, v in kw.items() if k != "action"}
        p.add_argument(flag, action=_Legacy, help=argparse.SUPPRESS, default=argparse.SUPPRESS, **kw)


def _new_spelling(where: str, key, value) -> str:
    if where in ("s", "p", "o"):
        return f"-{where} {key}={value}"
    return f"--{where} {value}"


def _assign(items, what: str) -> dict:
    try:
        return parse_assignments(items)
    except InputError as e:
        raise InputError(f"{what}: {e}") from None


def normalize(args) -> argparse.Namespace:
    """The parsed arguments in the new spelling: ``instance_params``, ``model_params`` and
    ``options`` dicts (strings, converted by the fields' types where they are applied);
    flags of 0.2 are folded in with a deprecation note on stderr."""
    inst: dict = {}
    for item in getattr(args, "set", None) or []:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise InputError(f"-s: expected KEY=VALUE, got {item!r}")
        key = key.strip()
        if key in LIST_KEYS:
            inst.setdefault(key, []).append(value.strip())
        else:
            inst[key] = value.strip()
    model = _assign(getattr(args, "param", None), "-p")
    options = _assign(getattr(args, "option", None), "-o")
    given = {"s": inst, "p": model, "o": options}
    for flag, where, key, value in getattr(args, "_legacy", []):
        print(
            f"cpo: {flag} is deprecated (removed in 0.4); write {_new_spelling(where, key, value)}",
            file=sys.stderr,
        )
        if key in LIST_KEYS or (where == "o" and key in ("k", "m")):
            target = given[where].setdefault(key, [])
            if isinstance(target, list):
                target.append(str(value))
        elif where in given:
            given[where].setdefault(key, str(value))
        elif getattr(args, where, None) == _DEFAULTS[where]:  # the new flag, when given, wins
            setattr(args, where, value)
    for key in ("k", "m"):
        if isinstance(options.get(key), list):
            options[key] = ",".join(options[key])
    args.instance_params, args.model_params, args.options = inst, model, options
    return args


def _add_source(p: argparse.ArgumentParser, orlib: bool) -> None:
    p.add_argument(
        "name",
        nargs="?",
        help="catalog name, instance folder, or an instance built earlier (default: the embedded dozer)",
    )
    g = p.add_argument_group("instance")
    g.add_argument("--mesh", help="a mesh file of your own (OBJ, PLY, STL, GLB/GLTF, OFF)")
    g.add_argument("--voxels", help="a voxel file of your own (VTK or binvox)")
    g.add_argument("--scene", help="a scene description of your own (TOML or JSON; the scene profile)")
    if orlib:
        g.add_argument(
            "--orlib", help="an OR-Library (rail, GECCO-2020) set-cover file, solved as set cover (-s format=rail)"
        )
    g.add_argument("--profile", choices=PROFILES, help="generator profile (default: the entry's)")
    g.add_argument("--preset", help="a named parameter set (`cpo presets`), e.g. thesis-gmatrix-95")
    g.add_argument(
        "-s",
        "--set",
        action="append",
        metavar="KEY=VALUE",
        help="an instance parameter: a short name or dotted key (`cpo params PROFILE`), e.g. -s length=9.5",
    )
    g.add_argument("--name", dest="instance_name", help="name of the instance folder")
    g.add_argument(
        "--max-memory",
        help="the memory budget of the whole command: builds refuse, refine stops above it (e.g. 8G; default 60%% RAM)",
    )
    kept = [f for f, v in LEGACY.items() if v[0] == "s" and f != "--seed" and (orlib or v[1] != "format")]
    # instance and design have no method seed, so 0.2's --seed (the Pub1 sampling) keeps its meaning there
    _add_legacy(p, kept + ([] if orlib else ["--seed"]))


def _add_model(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("model")
    g.add_argument(
        "--model", choices=MODELS, help="what to optimize (default max-coverage; on a scene, its k-coverage)"
    )
    g.add_argument(
        "-p",
        "--param",
        action="append",
        metavar="KEY=VALUE",
        help="a model field (repeatable): n=5, exact_n=false, one_per_position=false, cost_column=C, budget=B, "
        "p=0.95, view_values=1,1.5, quality=at-least:2, n_max=10, form, products, max_products, reduce=false, "
        "unicost=true",
    )
    _add_legacy(p, _MODEL_FLAGS)


def _add_method(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("method (`cpo methods` lists them with their options)")
    g.add_argument(
        "--method",
        default="highs",
        metavar="SPEC",
        help="a method spec NAME[:INNER][@KEY=VALUE,...]: highs, scip, cbc, greedy, rwls, multires:highs, "
        "multires:greedy@rules=thesis, ... (default highs)",
    )
    g.add_argument(
        "-o", "--option", action="append", metavar="KEY=VALUE", help="a method option (repeatable), e.g. -o k=95"
    )
    g.add_argument("--time-limit", type=float, help="seconds for the whole command")
    g.add_argument("--gap", type=float, default=1e-4, help="relative gap at which a result is optimal (default 1e-4)")
    g.add_argument("--seed", type=int, default=0, help="the method's random seed (the Pub1 sampling: -s seed=N)")
    g.add_argument("--threads", type=int, help="threads of the solver and of the compiled kernels")
    _add_legacy(p, _METHOD_FLAGS)


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="cpo", description="Camera placement optimization for vehicle surround view.")
    ap.add_argument("--version", action="version", version=f"cpo {version()}")
    ap.add_argument("--threads", dest="global_threads", type=int, help=argparse.SUPPRESS)  # 0.2; see normalize
    sub = ap.add_subparsers(dest="command", required=True)

    p = sub.add_parser("instance", help="build an instance (or reuse the cached one)")
    _add_source(p, orlib=False)
    p.add_argument("--out", help="folder for instances (default: CPO_INSTANCE_DIR or ~/.cache/cpo/instances)")
    p.add_argument("--force", action="store_true", help="regenerate even if the cached instance matches")
    p.add_argument("--json", nargs="?", const="-", metavar="FILE", help="write the summary as JSON (to stdout: -)")
    p.add_argument("--threads", type=int, help="threads of the compiled kernels (default: all cores)")
    _add_dask_options(p, "build the physical profile's poses on Dask")
    p.set_defaults(func="cmd_instance")

    p = sub.add_parser("solve", help="solve an instance (built first when needed) and write the result")
    _add_source(p, orlib=True)
    _add_model(p)
    _add_method(p)
    g = p.add_argument_group("output")
    g.add_argument("--start", help="start from a Result JSON's cameras (a saved design; exact methods, local-search)")
    g.add_argument("--out", help="folder for the result files (default: ./results/<instance>/, or CPO_RESULTS_DIR)")
    g.add_argument("--json", help="write the Result here (default: in --out)")
    g.add_argument("--no-scene", action="store_true", help="skip the ParaView scene")
    g.add_argument("--no-picture", action="store_true", help="skip the PNG picture")
    g.add_argument(
        "--no-dense", action="store_true", help="skip a scene's dense evaluation (its evaluation_spacing_m sampling)"
    )
    g.add_argument("--quiet", action="store_true", help="no progress lines")
    p.set_defaults(func="cmd_solve")

    p = sub.add_parser("export", help="write a model as MPS or LP for any MIP solver")
    _add_source(p, orlib=True)
    _add_model(p)
    p.add_argument("--out", dest="out_file", required=True, help="model file (.mps, .lp or .nl)")
    p.add_argument(
        "--format", dest="fmt", choices=["mps", "lp", "nl"], help="model file format (default: from --out's suffix)"
    )
    p.add_argument(
        "--path",
        choices=["auto", "pyomo", "matrix"],
        default="auto",
        help="Pyomo's writer or HiGHS's from the sparse model (auto: as for solving)",
    )
    p.add_argument(
        "--reduced",
        action="store_true",
        help="max coverage after cpo's LP reduced-cost fixing too (the model cpo's MIP solves; same optimum)",
    )
    p.set_defaults(func="cmd_export")

    _add_other_commands(sub)
    return ap


def _add_other_commands(sub) -> None:
    """bench, tables, design, show, compare, list, presets, params, methods, info, data."""
    p = sub.add_parser("bench", help="run (or resume) a benchmark grid: one JSON line per run")
    p.add_argument("grid", help="grid file (TOML or JSON, see cpo.analysis.harness)")
    p.add_argument("--out", help="results file (default: results/bench/<grid name>.jsonl)")
    p.add_argument("--max-runs", type=int, help="stop after this many new runs")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    _add_dask_options(p, "run the cells on Dask")
    p.add_argument(
        "--share",
        choices=["folder", "dask"],
        default="folder",
        help="how instances reach Dask workers: the instance directory (shared filesystem) or Dask itself",
    )
    p.add_argument("--threads", type=int, help="solver threads per cell (serial runs)")
    p.add_argument("--solver-threads", dest="threads", type=int, help=argparse.SUPPRESS)  # 0.2
    p.set_defaults(func="cmd_bench")

    p = sub.add_parser("tables", help="rebuild the thesis's tables from benchmark results")
    p.add_argument("results", nargs="*", help="results files (default: results/bench/*.jsonl)")
    p.add_argument("--out", help="folder (default: results/tables)")
    p.add_argument("--no-plots", action="store_true")
    p.set_defaults(func="cmd_tables")

    p = sub.add_parser("design", help="the camera designer in the browser (served on 127.0.0.1)")
    _add_source(p, orlib=False)
    p.add_argument("--result", help="open a Result JSON (a saved design, or any cpo solve result)")
    p.add_argument("--port", type=int, default=8080, help="port on 127.0.0.1 (default 8080; 0: any free port)")
    p.add_argument("--no-browser", action="store_true", help="do not open a browser")
    p.set_defaults(func="cmd_design", force=False, out=None)

    p = sub.add_parser("show", help="redraw a result's picture (top and 3-D view) and re-evaluate its cameras")
    p.add_argument("result", help="a Result JSON file")
    p.add_argument("--out", help="PNG file (default: beside the result, a new name when that picture exists)")
    p.add_argument("--overwrite", action="store_true", help="replace the picture beside the result")
    p.set_defaults(func="cmd_show")

    p = sub.add_parser("compare", help="two designs side by side, with what only one of them covers")
    p.add_argument("a", help="a Result JSON file")
    p.add_argument("b", help="another Result JSON file on the same instance")
    p.add_argument("--out", help="PNG file (default: beside B)")
    p.set_defaults(func="cmd_compare")

    p = sub.add_parser(
        "supervoxels",
        help="supervoxels of a point cloud file with the thesis's Pub3 method (colour, normals, re-seeding)",
    )
    p.add_argument("cloud", help="a point cloud file: .ply, .pcd, .xyz, .xyzn, .xyzrgb or .pts")
    p.add_argument("--k", type=int, default=None, help="supervoxels asked for (default: from --resolution, else 1000)")
    p.add_argument("--resolution", type=float, help="the search radius S in the cloud's units (e.g. 0.2 for metres)")
    p.add_argument("--variant", default="pub3", help="pub3 (default), slic3d (positions only) or thesis-cpo")
    p.add_argument("--normalizers", default="squared", help="Pub3's distance: squared (default) or as-written")
    p.add_argument("--seed", type=int, default=0, help="picks the seed voxel of each normal bin (default 0)")
    p.add_argument("--no-color", action="store_true", help="ignore the file's colours")
    p.add_argument("--out", help="labels as .npy or a labelled .ply (default: CLOUD-supervoxels.ply beside it)")
    p.add_argument("--max-memory", help="refuse a cloud estimated above this (e.g. 8G)")
    p.set_defaults(func="cmd_supervoxels")

    sub.add_parser("list", help="list the catalog of named instances").set_defaults(func="cmd_list")
    sub.add_parser("presets", help="list the named parameter presets").set_defaults(func="cmd_presets")
    p = sub.add_parser("params", help="the instance parameters of a profile (for -s KEY=VALUE)")
    p.add_argument("profile", choices=PROFILES)
    p.set_defaults(func="cmd_params")
    p = sub.add_parser("methods", help="list the methods with their families, models and options")
    p.add_argument("--family", choices=["exact", "heuristic", "meta", "continuous"])
    p.add_argument("--markdown", action="store_true", help="the README's table")
    p.set_defaults(func="cmd_methods")

    p = sub.add_parser(
        "info", help="summarize a built instance (name or folder), or list the parts of a mesh file or folder"
    )
    p.add_argument("target")
    p.add_argument("--profile", choices=PROFILES)
    p.add_argument(
        "-s", "--set", action="append", metavar="KEY=VALUE", help="a mesh's parameters: up, unit, mount_parts, ..."
    )
    p.add_argument("--max-memory", help="refuse reading a mesh estimated above this (e.g. 8G)")
    p.set_defaults(func="cmd_info")

    p = sub.add_parser("data", help="where the public data (thesis grids and meshes, OR-Library) is, or download it")
    p.add_argument("action", choices=["where", "fetch"])
    p.add_argument(
        "files", nargs="*", help="data files (voxels/bulldoser_256.vtk, orlib-scp/scp41.txt) or collections (orlib-scp)"
    )
    p.set_defaults(func="cmd_data")


def _add_dask_options(p, what: str) -> None:
    p.add_argument(
        "--dask",
        nargs="?",
        const="local",
        metavar="ADDRESS",
        help=f"{what}: a scheduler ADDRESS, or without one a LocalCluster (one 1-thread worker per core)",
    )
    p.add_argument("--workers", type=int, help="LocalCluster workers for --dask without an address")


def _kernel_threads(n: int | None) -> None:
    if n:
        import numba

        numba.set_num_threads(max(1, min(int(n), numba.config.NUMBA_NUM_THREADS)))


def program() -> int:
    """The ``cpo`` program (console script and ``python -m cpo``): :func:`main` with the
    command's clock started at the process's start."""
    return main(started=process_start())


def main(argv: list[str] | None = None, started: float | None = None) -> int:
    """Run the command line ``argv`` (sys.argv's); ``started``: the perf_counter reading
    the command's time limit counts from (default: now)."""
    started = time.perf_counter() if started is None else started
    ap = build_parser()
    args = ap.parse_args(argv)
    args.started = started
    try:
        normalize(args)
    except Error as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    if args.command == "instance" and not (args.name or args.voxels or args.mesh or args.scene):
        ap.error("instance: give a catalog NAME, --voxels FILE, --mesh FILE or --scene FILE")
    if args.command in ("solve", "export") and not (args.name or args.voxels or args.mesh or args.scene or args.orlib):
        args.name = DEFAULT_INSTANCE
    if args.global_threads:
        print(
            f"cpo: cpo --threads N is deprecated (removed in 0.4); write cpo {args.command} ... --threads N",
            file=sys.stderr,
        )
    _kernel_threads(args.global_threads or (getattr(args, "threads", None) if args.command != "bench" else None))
    restore = _stop_on_ctrl_c()
    try:
        # the commands (and with them numpy, scipy, numba and every layer) load when one
        # runs, so that --help, --version and a mistyped flag answer at once
        run = getattr(importlib.import_module("cpo.commands"), args.func)
        args.entered = time.perf_counter()  # the interpreter's start and the imports end here
        with memory_limit(getattr(args, "max_memory", None)):  # the whole command, builds and solves
            return int(run(args) or 0)
    except Error as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    finally:
        restore()


INTERRUPT_GRACE_S = 3.0


def _stop_on_ctrl_c():
    """Ctrl-C raises KeyboardInterrupt as usual (the command stops, prints `interrupted`
    and exits 130). A watcher thread also hears the signal (through the wakeup file
    descriptor that Python's C-level handler writes to, so even while the main thread is
    inside a solver's C code, where no Python handler can run); if the process is still
    alive INTERRUPT_GRACE_S later (HiGHS ignores its interrupt flag in some phases, an LP
    solve holds the main thread), it prints `interrupted` and exits 130 at once. Every file
    cpo writes goes to a temporary name first and is then renamed, so nothing half-written
    is left. Returns a function that undoes this."""
    import signal
    import socket
    import threading

    if threading.current_thread() is not threading.main_thread():
        return lambda: None
    if signal.getsignal(signal.SIGINT) is not signal.default_int_handler:
        return lambda: None  # ignored (a background job) or handled by an embedding program
    r, w = socket.socketpair()
    w.setblocking(False)
    try:
        previous = signal.set_wakeup_fd(w.fileno(), warn_on_full_buffer=False)
    except ValueError:
        r.close()
        w.close()
        return lambda: None

    done = threading.Event()

    def watch() -> None:
        import os

        while True:
            try:
                data = r.recv(64)
            except OSError:
                return
            if not data:
                return
            if signal.SIGINT in data:
                if done.wait(INTERRUPT_GRACE_S):
                    return  # the command stopped by itself
                print("interrupted", file=sys.stderr, flush=True)
                os._exit(130)

    threading.Thread(target=watch, name="cpo-ctrl-c", daemon=True).start()

    def restore() -> None:
        done.set()
        signal.set_wakeup_fd(previous)
        w.close()
        r.close()

    return restore


if __name__ == "__main__":
    sys.exit(main())
