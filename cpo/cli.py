"""The ``cpo`` command line: argument parsing only; every command calls the Python API
(:mod:`cpo.commands`). Makefile targets are thin wrappers around it."""

from __future__ import annotations

import argparse
import sys

from cpo.errors import Error
from cpo.instances.parameters import SHORTCUTS

MODELS = (
    "max-coverage",
    "max-coverage-linearized",
    "max-coverage-continuous",
    "set-cover",
    "k-coverage",
    "biobjective",
    "pareto",
)

# flag -> (short name in cpo.instances.parameters.SHORTCUTS, argparse keywords)
_INSTANCE_FLAGS = {
    "common parameters": [
        ("--n-cameras", "n_cameras", {"type": int, "help": "n in the cov_min rule (default 5)"}),
        ("--cov-min", "cov_min", {"type": int, "help": "minimum points a pose must see"}),
        ("--length", "length", {"type": float, "help": "vehicle length in metres (physical profile)"}),
        ("--unit", "unit", {"choices": ["m", "cm", "mm", "in", "ft"], "help": "length unit of a mesh file"}),
        ("--up", "up", {"choices": ["x", "y", "z", "-x", "-y", "-z"], "help": "up axis of a mesh or voxel file"}),
        ("--size", "size", {"type": int, "choices": [32, 64, 128, 256], "help": "voxel cube of a mesh (thesis)"}),
        (
            "--remove-ground",
            "remove_ground",
            {"choices": ["auto", "yes", "no"], "help": "remove a ground plane baked into a mesh"},
        ),
    ],
    "physical profile": [
        ("--spacing", "spacing", {"type": float, "help": "mount spacing in metres (default 0.25)"}),
        ("--min-height", "min_height", {"type": float, "help": "lowest mount height in metres"}),
        ("--camera", "camera", {"choices": ["pinhole", "fisheye"], "help": "camera model"}),
        ("--hfov", "hfov", {"type": float, "help": "horizontal (fisheye: full) field of view, degrees"}),
        ("--vfov", "vfov", {"type": float, "help": "vertical field of view, degrees"}),
        ("--near", "near", {"type": float, "help": "nearest seen distance, metres"}),
        ("--far", "far", {"type": float, "help": "farthest seen distance, metres"}),
        ("--intrinsics", "intrinsics", {"help": "fx,fy,cx,cy,width,height in pixels (pinhole)"}),
        ("--yaw-range", "yaw_range", {"type": float, "help": "yaw offsets up to +-this, degrees"}),
        ("--yaw-step", "yaw_step", {"type": float, "help": "yaw step, degrees"}),
        ("--pitch-min", "pitch_min", {"type": float, "help": "smallest pitch below the horizon, degrees"}),
        ("--pitch-max", "pitch_max", {"type": float, "help": "largest pitch below the horizon, degrees"}),
        ("--pitch-step", "pitch_step", {"type": float, "help": "pitch step, degrees"}),
        ("--points", "points", {"choices": ["ring", "bowl"], "help": "control-point layout"}),
        ("--point-spacing", "point_spacing", {"type": float, "help": "control-point spacing, metres"}),
        ("--ring-inner", "ring_inner", {"type": float, "help": "ring starts this far from the vehicle"}),
        ("--ring-outer", "ring_outer", {"type": float, "help": "ring ends this far from the vehicle"}),
        (
            "--zone",
            "zones",
            {"action": "append", "help": "weighted zone: box:XMIN,XMAX,YMIN,YMAX:W or band:DMIN,DMAX:W (repeatable)"},
        ),
        ("--self-max", "self_max", {"type": float, "help": "largest share of the image the vehicle may fill"}),
        ("--ray-backend", "ray_backend", {"choices": ["auto", "open3d", "embree"]}),
    ],
    "thesis profile": [
        ("--step", "step", {"type": float, "help": "rotation step, degrees (default 5)"}),
        ("--steps", "steps", {"type": int, "help": "rotation steps each way (default 24: +-120 degrees)"}),
        ("--seed", "seed", {"type": int, "help": "seed of the Pub1 random sampling"}),
        (
            "--on-plane",
            "on_plane",
            {
                "choices": ["inside", "outside"],
                "help": "points exactly on a pyramid plane count as inside (default) or outside",
            },
        ),
    ],
}


def instance_values(args) -> dict:
    """The instance parameters given on the command line: short names and dotted keys."""
    from cpo.params import parse_assignments

    out = {}
    for flags in _INSTANCE_FLAGS.values():
        for _, short, _ in flags:
            v = getattr(args, short, None)
            if v is not None:
                out[short] = v
    if getattr(args, "no_centre", False):
        out["centre"] = False
    out.update(parse_assignments(getattr(args, "set", None)))
    return out


def _add_dask_options(p, what: str) -> None:
    p.add_argument(
        "--dask",
        nargs="?",
        const="local",
        metavar="ADDRESS",
        help=f"{what}: a scheduler ADDRESS, or without one a LocalCluster (one 1-thread worker per core)",
    )
    p.add_argument("--workers", type=int, help="LocalCluster workers for --dask without an address")


def _add_instance_options(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--profile", choices=["thesis", "physical", "pub4", "scene"], help="generator profile (default: the entry's)"
    )
    p.add_argument("--preset", help="a named parameter set (`cpo presets`), e.g. thesis-gmatrix-95")
    p.add_argument(
        "--set",
        action="append",
        metavar="KEY=VALUE",
        help="any parameter by its dotted key, e.g. camera.far_m=15 or cov_min=40 (repeatable)",
    )
    p.add_argument(
        "--max-memory", dest="max_memory", help="refuse builds estimated above this (e.g. 8G; default 60%% of RAM)"
    )
    for group, flags in _INSTANCE_FLAGS.items():
        g = p.add_argument_group(group)
        for flag, short, kw in flags:
            assert short in SHORTCUTS, short
            g.add_argument(flag, dest=short, **kw)
    p.add_argument(
        "--no-centre",
        dest="no_centre",
        action="store_true",
        help="keep a mesh's x-y placement instead of centring its footprint",
    )


def _add_source(p: argparse.ArgumentParser, orlib: bool) -> None:
    p.add_argument("--threads", type=int, default=argparse.SUPPRESS, help=argparse.SUPPRESS)
    p.add_argument(
        "name",
        nargs="?",
        help="catalog name, instance folder, or an instance built earlier (default: the embedded dozer)",
    )
    p.add_argument("--voxels", help="a voxel file of your own (VTK or binvox)")
    p.add_argument("--mesh", help="a mesh file of your own (OBJ, PLY, STL, GLB/GLTF, OFF)")
    p.add_argument("--scene", help="a scene description of your own (TOML or JSON; the scene profile)")
    p.add_argument("--name", dest="instance_name", help="name of the instance folder")
    if orlib:
        p.add_argument("--orlib", help="an OR-Library (or rail, GECCO-2020 OCP) set-cover file: solved as set cover")
        p.add_argument(
            "--orlib-format",
            dest="orlib_format",
            choices=["orlib", "rail", "gecco"],
            help="format of --orlib (default: from its name and contents)",
        )
        p.add_argument("--unicost", action="store_true", help="--orlib: ignore the costs (minimize the count)")


def _add_model_options(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("model")
    g.add_argument(
        "--model",
        choices=MODELS,
        help="what to optimize (default max-coverage; on a scene, k-coverage with the scene's quality)",
    )
    g.add_argument("--n", type=int, help="number of cameras (default 5; on a scene, the scene's)")
    g.add_argument("--at-most", action="store_true", help="at most n cameras instead of exactly n")
    g.add_argument(
        "--allow-shared-positions", action="store_true", help="allow several orientations at one mount position"
    )
    g.add_argument("--cost-column", help="poses column holding camera costs (default: every camera costs 1)")
    g.add_argument("--budget", type=float, help="largest total camera cost")
    g.add_argument("--p", type=float, help="set cover / biobjective: share of the point weight to cover")
    g.add_argument("--view-values", help="k-coverage: f(1),f(2),... e.g. 1,1.5 (default)")
    g.add_argument(
        "--quality",
        help="k-coverage by a quality function: at-least:K, clipped:K, random:SEED[:K] or marginals 0.5,0.3,0.2",
    )
    g.add_argument("--n-max", type=int, default=10, help="pareto: largest n (default 10)")
    g.add_argument("--max-products", type=int, help="linearized form: most product variables allowed")
    g.add_argument(
        "--products",
        choices=("all", "seen"),
        default="all",
        help="linearized form: a product per (point, pose) pair as the thesis (all, default) or per pair seen",
    )
    g.add_argument("--no-reduce", action="store_true", help="skip the exact reductions")


def _add_method_options(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("method (`cpo methods` lists them with their options)")
    g.add_argument(
        "--solver",
        "--method",
        dest="method",
        default="highs",
        metavar="METHOD",
        help="a method or method spec: highs, scip, cbc, cvxpy-highs, cvxpy-scip, greedy, rwls, "
        "multires:highs, multires:greedy@rules=thesis, ... (default highs)",
    )
    g.add_argument("--option", action="append", metavar="KEY=VALUE", help="any option of the method (repeatable)")
    g.add_argument("--inner", help="multires: the method of every level")
    g.add_argument("--k", type=int, action="append", help="multires: clusters per level (repeat for a sweep)")
    g.add_argument("--l", type=int, help="multires: stop clustering at this many positions")
    g.add_argument("--mr-m", type=float, action="append", help="multires: clustering spatial weight (repeatable)")
    g.add_argument("--mr-rules", choices=["cpo", "thesis"], help="multires: cpo's rules (default) or the thesis's")
    g.add_argument("--target", type=int, help="rwls set cover: stop once a cover of at most this many cameras is found")
    g.add_argument(
        "--path",
        choices=["auto", "pyomo", "matrix"],
        help="exact methods: Pyomo models or the direct matrix path (auto: by size)",
    )
    g.add_argument("--log-file", help="exact methods: the solver's log file")
    g.add_argument("--verbose", action="store_true", help="exact methods: show the solver's log")
    g.add_argument("--time-limit", type=float, help="seconds for the whole command")
    g.add_argument("--gap", type=float, default=1e-4, help="relative gap at which a result is optimal (default 1e-4)")
    g.add_argument("--solver-threads", type=int, dest="solver_threads", help="solver threads")
    g.add_argument("--solver-seed", type=int, dest="solver_seed", default=0, help="random seed of the method")
    g.add_argument("--quiet", action="store_true", help="no progress lines")


def _version() -> str:
    import cpo

    return cpo.__version__


def build_parser() -> argparse.ArgumentParser:
    from cpo import commands as c

    ap = argparse.ArgumentParser(prog="cpo", description="Camera placement optimization for vehicle surround view.")
    ap.add_argument("--version", action="version", version=f"cpo {_version()}")
    ap.add_argument("--threads", type=int, help="threads for the compiled kernels (default: all cores)")
    sub = ap.add_subparsers(dest="command", required=True)

    p = sub.add_parser("instance", help="build an instance (or reuse the cached one)")
    _add_source(p, orlib=False)
    p.add_argument("--out", help="folder for instances (default: CPO_INSTANCE_DIR or ~/.cache/cpo/instances)")
    p.add_argument("--force", action="store_true", help="regenerate even if the cached instance matches")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    _add_dask_options(p, "build the physical profile's poses on Dask")
    _add_instance_options(p)
    p.set_defaults(func=c.cmd_instance)

    p = sub.add_parser("solve", help="solve an instance (built first when needed) and write the result")
    _add_source(p, orlib=True)
    p.add_argument("--json", help="write the Result here (default: results/<instance>/<run>.json)")
    p.add_argument("--out", help="folder for results (default: ./results/<instance>/, or CPO_RESULTS_DIR)")
    p.add_argument("--no-scene", action="store_true", help="skip the ParaView scene")
    p.add_argument("--no-picture", action="store_true", help="skip the PNG picture")
    p.add_argument("--start", help="start from a Result JSON's cameras (a saved design; exact methods, local-search)")
    _add_model_options(p)
    _add_method_options(p)
    _add_instance_options(p)
    p.set_defaults(func=c.cmd_solve)

    p = sub.add_parser("export", help="write a model as MPS or LP for any MIP solver")
    _add_source(p, orlib=True)
    p.add_argument("--out", dest="out_file", required=True, help="model file (.mps or .lp)")
    p.add_argument(
        "--format",
        dest="fmt",
        choices=["mps", "lp", "nl"],
        help="model file format (default: from --out; nl: the continuous MINLP)",
    )
    p.add_argument(
        "--path",
        choices=["auto", "pyomo", "matrix"],
        default="auto",
        help="Pyomo's writer or HiGHS's from the sparse model (auto: as for solving)",
    )
    _add_model_options(p)
    _add_instance_options(p)
    p.set_defaults(func=c.cmd_export)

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
    p.add_argument("--solver-threads", type=int, dest="solver_threads", help="solver threads per cell (serial runs)")
    p.set_defaults(func=c.cmd_bench)

    p = sub.add_parser("tables", help="rebuild the thesis's tables from benchmark results")
    p.add_argument("results", nargs="*", help="results files (default: results/bench/*.jsonl)")
    p.add_argument("--out", help="folder (default: results/tables)")
    p.add_argument("--no-plots", action="store_true")
    p.set_defaults(func=c.cmd_tables)

    p = sub.add_parser("design", help="the camera designer in the browser (served on 127.0.0.1)")
    _add_source(p, orlib=False)
    p.add_argument("--result", help="open a Result JSON (a saved design, or any cpo solve result)")
    p.add_argument("--port", type=int, default=8080, help="port on 127.0.0.1 (default 8080)")
    p.add_argument("--no-browser", action="store_true", help="do not open a browser")
    _add_instance_options(p)
    p.set_defaults(func=c.cmd_design, force=False, out=None)

    p = sub.add_parser("show", help="redraw a result's picture (top and 3-D view) and re-evaluate its cameras")
    p.add_argument("result", help="a Result JSON file")
    p.add_argument("--out", help="PNG file (default: beside the result)")
    p.set_defaults(func=c.cmd_show)

    p = sub.add_parser("compare", help="two designs side by side, with what only one of them covers")
    p.add_argument("a", help="a Result JSON file")
    p.add_argument("b", help="another Result JSON file on the same instance")
    p.add_argument("--out", help="PNG file (default: beside B)")
    p.set_defaults(func=c.cmd_compare)

    sub.add_parser("list", help="list the catalog of named instances").set_defaults(func=c.cmd_list)
    sub.add_parser("presets", help="list the named parameter presets").set_defaults(func=c.cmd_presets)
    p = sub.add_parser("methods", help="list the methods with their families, models and options")
    p.add_argument("--family", choices=["exact", "heuristic", "meta", "continuous"])
    p.add_argument("--markdown", action="store_true", help="the README's table")
    p.set_defaults(func=c.cmd_methods)

    p = sub.add_parser("info", help="summarize a built instance (name or folder)")
    p.add_argument("target")
    p.add_argument("--profile", choices=["thesis", "physical", "pub4", "scene"])
    p.set_defaults(func=c.cmd_info)

    p = sub.add_parser("data", help="where the public data (thesis grids and meshes, OR-Library) is, or download it")
    p.add_argument("action", choices=["where", "fetch"])
    p.add_argument(
        "files", nargs="*", help="data files (voxels/bulldoser_256.vtk, orlib-scp/scp41.txt) or collections (orlib-scp)"
    )
    p.set_defaults(func=c.cmd_data)
    return ap


def main(argv: list[str] | None = None) -> int:
    ap = build_parser()
    args = ap.parse_args(argv)
    if args.command == "instance" and not (args.name or args.voxels or args.mesh or args.scene):
        ap.error("instance: give a catalog NAME, --voxels FILE, --mesh FILE or --scene FILE")
    if args.command in ("solve", "export") and not (args.name or args.voxels or args.mesh or args.scene or args.orlib):
        from cpo.instances.catalog import DEFAULT_INSTANCE

        args.name = DEFAULT_INSTANCE
    if getattr(args, "max_memory", None):
        import os

        from cpo.guards import parse_size

        try:
            os.environ["CPO_MAX_MEMORY"] = str(parse_size(args.max_memory))
        except Error as e:
            ap.error(str(e))
    if args.threads:
        import numba

        numba.set_num_threads(max(1, min(int(args.threads), numba.config.NUMBA_NUM_THREADS)))
    restore = _stop_on_ctrl_c()
    try:
        return int(args.func(args) or 0)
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
