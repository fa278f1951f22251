"""The ``cpo`` argument parser: every command's flags (parsing loads nothing of the
models, the solvers or numpy, so that --help and a mistyped flag answer at once).

One grammar for everything that is not the source or a limit: model fields as
``-p KEY=VALUE`` (``-p n=5 -p exact_n=false``), method options as ``-o KEY=VALUE`` (or in
the method spec, ``--method multires:highs@k=95``), instance parameters as ``-s KEY=VALUE``
(short names or dotted keys; ``cpo params PROFILE`` lists them)."""

from __future__ import annotations

import argparse

from cpo.core.errors import InputError
from cpo.core.params import number_text
from cpo.core.provenance import version

from .legacy import _METHOD_FLAGS, _MODEL_FLAGS, LEGACY, _add_legacy

PROFILES = ("thesis", "physical", "pub4", "scene")


def whole(text: str) -> int:
    """A whole number in ASCII decimal (argparse's type; int() would take "1_0" and "٥")."""
    try:
        v = number_text(text, "")
    except InputError:
        raise argparse.ArgumentTypeError(f"expected a whole number in ASCII decimal, got {text!r}") from None
    if not isinstance(v, int):
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}")
    return v


def decimal(text: str) -> float:
    """A number in ASCII decimal (argparse's type; float() would take "1_0" and "٥")."""
    try:
        return float(number_text(text, ""))
    except InputError:
        raise argparse.ArgumentTypeError(f"expected a number in ASCII decimal, got {text!r}") from None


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
    # the instance folder's name: listed where an instance is the output (cpo instance),
    # accepted by every command that builds one
    g.add_argument(
        "--name", dest="instance_name", help="name of the instance folder" if not orlib else argparse.SUPPRESS
    )
    g.add_argument(
        "--max-memory",
        help="the memory budget of the whole command: builds refuse, refine stops above it (e.g. 8G; default 60%% RAM)",
    )
    kept = [f for f, v in LEGACY.items() if v[0] == "s" and f != "--seed" and (orlib or v[1] != "format")]
    # instance and design have no method seed, so 0.2's --seed (the Pub1 sampling) keeps its meaning there
    _add_legacy(p, kept + ([] if orlib else ["--seed"]))


def _add_model(p: argparse.ArgumentParser, pareto: bool = False) -> None:
    g = p.add_argument_group("model")
    if pareto:
        g.add_argument(
            "--pareto",
            type=whole,
            metavar="N_MAX",
            help="the Pareto front instead of one solve: the best max coverage for n = 1..N_MAX (an exact method)",
        )
    g.add_argument(
        "--model",
        metavar="KIND",  # a registered model kind, checked when the command runs (parsing loads no model)
        help="what to optimize: max-coverage (default; on a scene, its k-coverage), set-cover, k-coverage, "
        "biobjective, ... (`cpo params model` lists every kind and field)",
    )
    g.add_argument(
        "-p",
        "--param",
        action="append",
        metavar="KEY=VALUE",
        help="a model field (repeatable), e.g. n=5, exact_n=false, quality=at-least:2; `cpo params model` lists "
        "every field of every model",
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
    g.add_argument("--time-limit", type=decimal, help="seconds for the whole command")
    g.add_argument("--gap", type=decimal, default=1e-4, help="relative gap at which a result is optimal (default 1e-4)")
    g.add_argument("--seed", type=whole, default=0, help="the method's random seed (the Pub1 sampling: -s seed=N)")
    g.add_argument("--threads", type=whole, help="threads of the solver and of the compiled kernels")
    _add_legacy(p, _METHOD_FLAGS)


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="cpo", description="Camera placement optimization for vehicle surround view.")
    ap.add_argument("--version", action="version", version=f"cpo {version()}")
    ap.add_argument("--threads", dest="global_threads", type=whole, help=argparse.SUPPRESS)  # 0.2; see normalize
    sub = ap.add_subparsers(dest="command", required=True)

    p = sub.add_parser("instance", help="build an instance (or reuse the cached one)")
    _add_source(p, orlib=False)
    p.add_argument("--out", help="folder for instances (default: CPO_INSTANCE_DIR or ~/.cache/cpo/instances)")
    p.add_argument("--force", action="store_true", help="regenerate even if the cached instance matches")
    p.add_argument("--json", nargs="?", const="-", metavar="FILE", help="write the summary as JSON (to stdout: -)")
    p.add_argument("--threads", type=whole, help="threads of the compiled kernels (default: all cores)")
    _add_dask_options(p, "build the physical profile's poses on Dask")
    p.set_defaults(func="source:cmd_instance")

    p = sub.add_parser("solve", help="solve an instance (built first when needed) and write the result")
    _add_source(p, orlib=True)
    _add_model(p, pareto=True)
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
    p.set_defaults(func="solve:cmd_solve")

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
    p.set_defaults(func="export:cmd_export")

    _add_other_commands(sub)
    return ap


def _add_other_commands(sub) -> None:
    """bench, tables, design, show, compare, supervoxels, list, presets, params, methods, info, data."""
    _add_bench_commands(sub)
    _add_result_commands(sub)
    _add_listing_commands(sub)


def _add_bench_commands(sub) -> None:
    """bench, tables."""
    p = sub.add_parser("bench", help="run (or resume) a benchmark grid: one JSON line per run")
    p.add_argument("grid", help="grid file (TOML or JSON, see cpo.analysis.harness)")
    p.add_argument("--out", help="results file (default: results/bench/<grid name>.jsonl)")
    p.add_argument("--max-runs", type=whole, help="stop after this many new runs")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    _add_dask_options(p, "run the cells on Dask")
    p.add_argument(
        "--share",
        choices=["folder", "dask"],
        default="folder",
        help="how instances reach Dask workers: the instance directory (shared filesystem) or Dask itself",
    )
    p.add_argument("--threads", type=whole, help="solver threads per cell (serial runs)")
    p.add_argument("--solver-threads", dest="threads", type=whole, help=argparse.SUPPRESS)  # 0.2
    p.set_defaults(func="bench:cmd_bench")

    p = sub.add_parser("tables", help="rebuild the thesis's tables from benchmark results")
    p.add_argument("results", nargs="*", help="results files (default: results/bench/*.jsonl)")
    p.add_argument("--out", help="folder (default: results/tables)")
    p.add_argument("--no-plots", action="store_true")
    p.set_defaults(func="bench:cmd_tables")


def _add_result_commands(sub) -> None:
    """design, show, compare, supervoxels: the commands on designs, Results and clouds."""
    p = sub.add_parser("design", help="the camera designer in the browser (served on 127.0.0.1)")
    _add_source(p, orlib=False)
    p.add_argument("--result", help="open a Result JSON (a saved design, or any cpo solve result)")
    p.add_argument("--port", type=whole, default=8080, help="port on 127.0.0.1 (default 8080; 0: any free port)")
    p.add_argument("--no-browser", action="store_true", help="do not open a browser")
    p.set_defaults(func="results:cmd_design", force=False, out=None)

    p = sub.add_parser("show", help="redraw a result's picture (top and 3-D view) and re-evaluate its cameras")
    p.add_argument("result", help="a Result JSON file")
    p.add_argument("--out", help="PNG file (default: beside the result, a new name when that picture exists)")
    p.add_argument("--overwrite", action="store_true", help="replace the picture beside the result")
    p.set_defaults(func="results:cmd_show")

    p = sub.add_parser("compare", help="two designs side by side, with what only one of them covers")
    p.add_argument("a", help="a Result JSON file")
    p.add_argument("b", help="another Result JSON file on the same instance")
    p.add_argument("--out", help="PNG file (default: beside B)")
    p.set_defaults(func="results:cmd_compare")

    p = sub.add_parser(
        "supervoxels",
        help="supervoxels of a point cloud file with the thesis's Pub3 method (colour, normals, re-seeding)",
    )
    p.add_argument("cloud", help="a point cloud file: .ply, .pcd, .xyz, .xyzn, .xyzrgb or .pts")
    p.add_argument(
        "--k", type=whole, default=None, help="supervoxels asked for (default: from --resolution, else 1000)"
    )
    p.add_argument("--resolution", type=decimal, help="the search radius S in the cloud's units (e.g. 0.2 for metres)")
    p.add_argument("--variant", default="pub3", help="pub3 (default), slic3d (positions only) or thesis-cpo")
    p.add_argument("--normalizers", default="squared", help="Pub3's distance: squared (default) or as-written")
    p.add_argument("--seed", type=whole, default=0, help="picks the seed voxel of each normal bin (default 0)")
    p.add_argument("--no-color", action="store_true", help="ignore the file's colours")
    p.add_argument("--out", help="labels as .npy or a labelled .ply (default: CLOUD-supervoxels.ply beside it)")
    p.add_argument("--max-memory", help="refuse a cloud estimated above this (e.g. 8G)")
    p.set_defaults(func="clouds:cmd_supervoxels")


def _add_listing_commands(sub) -> None:
    """list, presets, params, methods, info, data: what cpo has and where."""
    sub.add_parser("list", help="list the catalog of named instances").set_defaults(func="listings:cmd_list")
    sub.add_parser("presets", help="list the named parameter presets").set_defaults(func="listings:cmd_presets")
    p = sub.add_parser("params", help="the instance parameters of a profile (-s KEY=VALUE), or the model fields (-p)")
    p.add_argument("profile", choices=(*PROFILES, "model"), help="a profile, or model: the fields -p sets")
    p.set_defaults(func="listings:cmd_params")
    p = sub.add_parser("methods", help="list the methods with their families, models and options")
    p.add_argument("--family", choices=["exact", "heuristic", "meta", "continuous"])
    p.add_argument("--markdown", action="store_true", help="the README's table")
    p.set_defaults(func="listings:cmd_methods")

    p = sub.add_parser(
        "info", help="summarize a built instance (name or folder), or list the parts of a mesh file or folder"
    )
    p.add_argument("target")
    p.add_argument("--profile", choices=PROFILES)
    p.add_argument(
        "-s", "--set", action="append", metavar="KEY=VALUE", help="a mesh's parameters: up, unit, mount_parts, ..."
    )
    p.add_argument("--max-memory", help="refuse reading a mesh estimated above this (e.g. 8G)")
    p.set_defaults(func="source:cmd_info")

    p = sub.add_parser("data", help="where the public data (thesis grids and meshes, OR-Library) is, or download it")
    p.add_argument("action", choices=["where", "fetch"])
    p.add_argument(
        "files", nargs="*", help="data files (voxels/bulldoser_256.vtk, orlib-scp/scp41.txt) or collections (orlib-scp)"
    )
    p.set_defaults(func="source:cmd_data")


def _add_dask_options(p, what: str) -> None:
    p.add_argument(
        "--dask",
        nargs="?",
        const="local",
        metavar="ADDRESS",
        help=f"{what}: a scheduler ADDRESS, or without one a LocalCluster (one 1-thread worker per core)",
    )
    p.add_argument("--workers", type=whole, help="LocalCluster workers for --dask without an address")
