"""The benchmark harness: run a declared grid of instances x methods x seeds x time limits,
one JSON line per run, resuming after an interruption.

A grid is a TOML or JSON file:

    name = "pub2-simulated"            # results go to results/bench/<name>.jsonl
    instances = ["car-S", "car-M"]
    profile = "thesis"                 # optional: the profile every instance is built with
    methods = ["highs", "greedy", "rwls", "lh-rpso", "multires:highs", "multires:greedy"]
    seeds = [0, 1, 2]                  # the methods' seeds: stochastic methods run once per seed, others once
    sample_seeds = [0, 1, 2]           # an instance that samples (Pub1) once per sampling seed: NAME@seed=k
    time_limits = [600]
    n = 5
    [params.rwls]                      # optional per-method parameters
    iterations = 250
    [params.multires]
    ks = [57, 76, 95]                  # K values of the sweep (default: around the thesis's K)

Methods are method specs of the registry (``cpo methods``): ``highs``, ``greedy``,
``multires:highs``, ``multires:greedy@rules=thesis``, ...; ``biobjective:<exact method>``
runs Pub1's lexicographic method; ``@gap=0.05`` (and ``@p=0.95`` for the bi-objective) sets
the call's gap, so ``highs@gap=0.05`` and ``highs`` are two methods of one grid.
``[params.<method spec>]`` tables give method options. An instance entry may carry
overrides and a preset: ``pub1-mining-truck@preset=pub1-radius-48,seed=3``. Method seeds
beside a Pub1 instance without ``sample_seeds`` are refused when the grid is read (they
would be copies of one sample).
Each line holds instance, profile, parameter digest, method, parameters, seed, status,
objective, bound, gap, time, coverage %, cameras, package versions, git revision and a run
key; a rerun skips the keys already in the file (a line cut by an interruption is ignored
and rerun).
"""

from __future__ import annotations

import hashlib
import itertools
import json
import os
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path

from cpo.core import schema
from cpo.core.errors import InputError, OutputError
from cpo.core.paths import checked_name, results_dir, sanitize
from cpo.core.progress import progress
from cpo.core.provenance import git_revision, package_versions
from cpo.core.variants import SAMPLED_VARIANTS
from cpo.instances.build import build_instance
from cpo.instances.catalog import samples
from cpo.models.specs import Biobjective, MaxCoverage
from cpo.solvers import registry
from cpo.solvers.plan import deadline_of, execute, plan
from cpo.solvers.result import untimed


def is_stochastic(method: str) -> bool:
    """Whether a method spec's result depends on the seed (multires: its inner method's)."""

    return registry.is_stochastic(split_common(method)[0])


@dataclass(frozen=True)
class Grid:
    name: str
    instances: tuple[str, ...]
    methods: tuple[str, ...]
    seeds: tuple[int, ...] = (0,)
    time_limits: tuple[float | None, ...] = (None,)
    n: int = 5
    profile: str | None = None
    params: dict = field(default_factory=dict)

    def runs(self):
        """Every (instance, method, seed, time limit) of the grid; deterministic methods get seed 0 only."""
        for inst, method, tl in itertools.product(self.instances, self.methods, self.time_limits):
            seeds = self.seeds if is_stochastic(method) else self.seeds[:1]
            for seed in seeds:
                yield inst, method, seed, tl


def _time_limit(v):
    """Seconds > 0, or none / 0 for no limit."""
    if v is None or v == "none" or (isinstance(v, int) and not isinstance(v, bool) and v == 0):
        return None
    return schema.number(0.0, above=True)(v)


GRID_FIELDS = {
    "name": schema.text(max_len=200),
    "instances": schema.names(),
    "methods": schema.names(),
    "seeds": schema.list_of(schema.whole(0), max_len=10_000),
    "sample_seeds": schema.list_of(schema.whole(0), max_len=10_000),
    "time_limits": schema.list_of(schema.any_of(_time_limit, schema.one_of("none")), max_len=1_000),
    "n": schema.whole(1),
    "profile": schema.optional(schema.text()),
    "params": schema.table(schema.table()),
}


def load_grid(path: str | os.PathLike) -> Grid:
    """A benchmark grid file (TOML or JSON; ``version = 1``), every key checked (``GRID_FIELDS``):
    name, instances and methods (non-empty lists of names), seeds (the methods' seeds, whole
    numbers >= 0), sample_seeds (the sampling seeds of the instances that sample, such as
    Pub1's: each becomes NAME@seed=k, k in that list), time_limits (seconds > 0, or none/0
    for no limit), n (>= 1), profile, params (a table per method)."""
    path = Path(path)
    raw = schema.read_document(path, "grid file")
    schema.check_version(raw, "grid file", str(path))
    for key in ("instances", "methods"):
        if key not in raw:
            raise InputError(f"{path}: {key}: expected a non-empty list of names, got nothing")
    g = schema.check(raw, GRID_FIELDS, str(path))
    seeds = tuple(g.get("seeds", (0,)))
    instances = sampled_instances(g["instances"], tuple(g.get("sample_seeds", ())), str(path))
    _check_method_seeds(instances, g["methods"], seeds, "sample_seeds" in g, str(path))
    name = checked_name(g["name"], f"{path}: name") if "name" in g else sanitize(path.stem)
    twice = sorted({m for m in g["methods"] if g["methods"].count(m) > 1})
    if twice:
        raise InputError(f"{path}: methods: {', '.join(twice)} listed twice (each method spec runs once per cell)")
    for m in g["methods"]:  # a bad method or option is refused now, not cell by cell at run time
        try:
            grid_plan(m, g.get("n", 5), seeds[0], dict(g.get("params", {})))
        except InputError as e:
            raise InputError(f"{path}: methods: {m}: {e}") from None
    return Grid(
        name=name,
        instances=instances,
        methods=g["methods"],
        seeds=seeds,
        time_limits=tuple(None if t == "none" else t for t in g.get("time_limits", (None,))),
        n=g.get("n", 5),
        profile=g.get("profile"),
        params=dict(g.get("params", {})),
    )


def _samples(name: str) -> bool:
    """Whether a grid's instance entry is a catalog instance whose build draws at random."""
    return samples(parse_instance_spec(name)[0])


def sampled_instances(names, sample_seeds: tuple[int, ...], where: str) -> tuple[str, ...]:
    """The grid's instances with each sampling instance repeated once per sampling seed
    (``NAME@seed=k``, after its other overrides; seed-major, so that an interrupted grid has
    every instance at about as many seeds). Without sample_seeds: as given."""
    names = tuple(names)
    if not sample_seeds:
        return names
    if len(set(sample_seeds)) != len(sample_seeds):
        raise InputError(f"{where}: sample_seeds: expected distinct seeds, got {list(sample_seeds)}")
    if not any(_samples(n) for n in names):
        raise InputError(
            f"{where}: sample_seeds: none of the instances samples at random (only "
            f"{', '.join(SAMPLED_VARIANTS)} instances such as pub1-bulldozer do); remove sample_seeds"
        )
    out = []
    for k in sample_seeds:
        for n in names:
            if not _samples(n):
                if k == sample_seeds[0]:
                    out.append(n)
                continue
            if "seed" in parse_instance_spec(n)[1]:
                raise InputError(f"{where}: {n!r} names its own seed=, and sample_seeds gives others; keep one")
            out.append(f"{n}{',' if '@' in n else '@'}seed={k}")
    return tuple(out)


def _check_method_seeds(instances, methods, seeds: tuple[int, ...], sampled: bool, where: str) -> None:
    """A grid's method seeds beside a sampling instance: refused unless the grid gives its
    sampling seeds too and the deterministic methods keep seed 0 (five method seeds of a
    deterministic method on one sample are five copies of it, easily taken for five samples)."""
    if seeds == (0,) or not any(_samples(n) for n in instances):
        return
    deterministic = [m for m in methods if not is_stochastic(m)]
    if not sampled or (deterministic and seeds[0] != 0):
        raise InputError(
            f"{where}: seeds = {list(seeds)} are the methods' random seeds, but the Pub1 instances' randomness "
            "is their sampling: give the sampling seeds as sample_seeds = [...] (each instance NAME@seed=k)"
            + (f"; {', '.join(deterministic)} do not depend on a method seed" if deterministic else "")
            + ("; with sample_seeds, seeds must start at 0 for them" if sampled else "")
        )


def parse_instance_spec(text: str) -> tuple[str, dict]:
    """'pub1-bulldozer@seed=3,cov_min=40' -> ('pub1-bulldozer', {'seed': '3', 'cov_min': '40'}):
    a catalog instance with parameter overrides (built in a folder of its own; ``preset=NAME``
    among them names a preset)."""
    base, sep, rest = text.partition("@")
    if not sep:
        return base, {}
    overrides = {}
    for item in rest.split(","):
        k, eq, v = item.partition("=")
        if not eq:
            raise InputError(f"instance {text!r}: expected NAME@key=value,...")
        overrides[k.strip()] = v.strip()
    return base, overrides


def run_key(grid: Grid, inst: str, method: str, seed: int, tl: float | None) -> str:
    payload = json.dumps(
        [inst, grid.profile, method, seed, tl, grid.n, grid.params.get(method, {})],
        sort_keys=True,
        default=str,
    )
    return hashlib.sha1(payload.encode()).hexdigest()[:16]


def done_keys(path: Path) -> set[str]:
    """The run keys of the runs a results file already holds (a line cut by an
    interruption holds none: that run is run again); a file that is not one is refused."""
    return {str(r["run_key"]) for r in read_results(path) if "run_key" in r}


def grid_plan(method: str, n: int, seed: int, params: dict, threads: int | None = None):
    """The validated plan (:func:`cpo.solvers.plan.plan`) of one method spec of a grid, with
    the grid's params of that spec; threads: the solver's threads (None: its default)."""
    if threads is not None:
        params = {**params, method: {"threads": int(threads), **params.get(method, {})}}
    options = dict(params.get(method, {}))
    spec, common = split_common(method)
    options.update(common)
    if spec.partition(":")[0] == "biobjective":
        return plan(Biobjective(p=float(options.pop("p", 0.95))), spec, seed=seed, **options)
    gap = float(options.pop("gap", 1e-4))
    return plan(MaxCoverage(n=n), spec, seed=seed, gap=gap, **options)


def run_method(
    instance, method: str, n: int, seed: int, time_limit: float | None, params: dict, threads: int | None = None
):
    """One run of a method spec on an instance: a verified Result (:func:`cpo.solvers.plan.execute`).
    threads: the solver's threads (None: its default)."""
    return execute(grid_plan(method, n, seed, params, threads), instance, deadline_of(time_limit))


COMMON = {"gap": float, "p": float}  # keywords of every call (not method options) a grid's spec may carry


def split_common(method: str) -> tuple[str, dict]:
    """'highs@gap=0.05' -> ('highs', {'gap': 0.05}): a grid's method spec may carry the
    call's relative gap (and the bi-objective's p) beside the method's own options, so that
    one grid holds the same method at two gaps as two labelled methods."""
    head, at, rest = method.partition("@")
    if not at:
        return method, {}
    keep, common = [], {}
    for item in rest.split(","):
        k, eq, v = item.partition("=")
        if eq and k.strip() in COMMON:
            try:
                common[k.strip()] = COMMON[k.strip()](v)
            except ValueError:
                raise InputError(f"method spec {method!r}: {k.strip()} must be a number, got {v!r}") from None
        else:
            keep.append(item)
    return head + ("@" + ",".join(keep) if keep else ""), common


def result_row(r) -> dict:
    """The fields of a Result a grid line keeps."""
    return {
        "status": r.status.value,
        "objective": r.objective,
        "bound": r.bound,
        "bound_source": r.bound_source,
        "gap": r.gap,
        "time_s": r.time_s,
        "coverage_pct": r.coverage_pct,
        "n_covered": r.n_covered,
        "n_points": r.n_points,
        "verified": r.verified,
        "selected": list(r.selected),
        "cameras": [c.to_dict() for c in r.cameras],
        "params": r.params,
        "extra": {
            k: v for k, v in r.extra.items() if k in ("levels", "sweep", "best_level", "stage1", "path", "realizable")
        },
    }


def error_row(e: BaseException) -> dict:
    return {
        "status": "error",
        "objective": None,
        "bound": None,
        "gap": None,
        "time_s": None,
        "coverage_pct": None,
        "verified": False,
        "error": f"{type(e).__name__}: {e}",
    }


def grid_line(grid: Grid, inst_name: str, inst, method: str, seed: int, tl, row: dict, started: str) -> dict:

    prov = inst.provenance()
    return {
        "run_key": run_key(grid, inst_name, method, seed, tl),
        "grid": grid.name,
        "instance": inst_name,
        "profile": prov["profile"],
        "variant": prov["variant"],
        "params_digest": prov["params_digest"],
        "source_sha256": prov["source"].get("sha256"),
        "method": method,
        "parameters": {"n": grid.n, "time_limit": tl, **grid.params.get(method, {})},
        "seed": seed,
        **row,
        "instance_counts": dict(inst.meta.get("counts", {})),
        "instance_timings_s": dict(inst.meta.get("timings_s", {})),
        "versions": package_versions(),
        "git_revision": git_revision(),
        "started_utc": started,
    }


def append_line(path: Path, line: dict) -> None:
    try:
        with open(path, "a") as fh:
            fh.write(json.dumps(line, default=str) + "\n")
            fh.flush()
            os.fsync(fh.fileno())
    except OSError as e:
        raise OutputError(
            f"{path}: cannot write the run's line ({e.strerror or e}); the runs before it are kept"
        ) from None


def open_grid_instance(inst_name: str, profile: str | None):
    """The instance of a grid entry ('NAME' or 'NAME@key=value,...')."""

    return build_instance(**build_request(inst_name, profile)).instance


def build_request(inst_name: str, profile: str | None) -> dict:
    """The keywords of :func:`build_instance` for a grid entry: its overrides, the preset
    among them (``NAME@preset=pub1-radius-48,seed=3``) given as the preset."""
    base, overrides = parse_instance_spec(inst_name)
    preset = overrides.pop("preset", None)
    return {"name": base, "profile": profile, "overrides": overrides, "preset": preset}


def prepare_output(grid: Grid, out) -> Path:
    path = Path(out) if out else results_dir() / "bench" / f"{grid.name}.jsonl"
    if path.exists() and not path.is_file():
        raise InputError(f"{path}: not a regular file; expected the grid's results file (.jsonl)")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise InputError(f"{path.parent}: cannot be made a folder ({e.strerror or e})") from None
    if path.is_file() and path.stat().st_size:
        with open(path, "rb+") as fh:  # a line cut by an interruption: close it so the next one starts clean
            fh.seek(-1, os.SEEK_END)
            if fh.read(1) != b"\n":
                fh.write(b"\n")
    return path


def run_cell(grid: Grid, inst_name: str, inst, method: str, seed: int, tl, threads: int | None = None) -> dict:
    """One cell of a grid: its JSON line (a run that raises is recorded as status=error)."""
    started = datetime.now(UTC).isoformat(timespec="seconds")
    try:
        row = result_row(run_method(inst, method, grid.n, seed, tl, grid.params, threads))
    except Exception as e:  # a failing run is recorded, the grid goes on
        row = error_row(e)
    return grid_line(grid, inst_name, inst, method, seed, tl, row, started)


def failed_line(grid: Grid, inst_name: str, method: str, seed: int, tl, e: BaseException, what: str) -> dict:
    """The line of a cell that could not run (its instance failed to build, its worker died)."""

    row = error_row(e)
    row["error"] = f"{what}: {row['error']}"
    return {
        "run_key": run_key(grid, inst_name, method, seed, tl),
        "grid": grid.name,
        "instance": inst_name,
        "profile": grid.profile,
        "variant": None,
        "params_digest": None,
        "source_sha256": None,
        "method": method,
        "parameters": {"n": grid.n, "time_limit": tl, **grid.params.get(method, {})},
        "seed": seed,
        **row,
        "versions": package_versions(),
        "git_revision": git_revision(),
        "started_utc": datetime.now(UTC).isoformat(timespec="seconds"),
    }


def pending_runs(grid: Grid, path: Path, max_runs: int | None = None) -> list[tuple]:
    """The grid's cells not yet in the results file, in grid order."""
    done = done_keys(path)
    todo = [r for r in grid.runs() if run_key(grid, *r) not in done]
    return todo if max_runs is None else todo[:max_runs]


def run_grid(
    grid: Grid,
    out: str | os.PathLike | None = None,
    max_runs: int | None = None,
    show_progress: bool | None = None,
    threads: int | None = None,
) -> Path:
    """Run (or resume) a grid serially; returns the results file. threads: solver threads
    per cell (None: the solvers' defaults)."""

    path = prepare_output(grid, out)
    todo = pending_runs(grid, path, max_runs)
    cache: dict[str, object] = {}
    failures = 0
    with progress(f"bench {grid.name}", len(todo), show_progress) as bar:
        for inst_name, method, seed, tl in todo:
            if inst_name not in cache:
                cache.clear()
                try:
                    cache[inst_name] = open_grid_instance(inst_name, grid.profile)
                except Exception as e:  # recorded per cell, as on Dask
                    cache[inst_name] = e
            inst = cache[inst_name]
            if isinstance(inst, Exception):
                line = failed_line(grid, inst_name, method, seed, tl, inst, "building the instance")
            else:
                line = run_cell(grid, inst_name, inst, method, seed, tl, threads)
            append_line(path, line)
            failures += line["status"] == "error"
            bar.advance(1)
            if failures:
                bar.describe(f"bench {grid.name} ({failures} failed)")
    return path


def read_results(*paths: str | os.PathLike) -> list[dict]:
    """Every complete line of the given results files (JSON objects, one per line; a line cut
    short by a killed run is skipped; a file not yet written reads as none). A file that is
    not UTF-8 text, or that has lines but not one result line, is refused naming it."""
    rows = []
    for p in paths:
        p = Path(p)
        if not p.is_file():
            continue
        try:
            lines = p.read_bytes().decode("utf-8").splitlines()
        except UnicodeDecodeError:
            raise InputError(f"{p}: not a benchmark results file (not UTF-8 text; one JSON line per run)") from None
        except OSError as e:
            raise InputError(f"{p}: cannot read the results file ({e.strerror or e})") from None
        found = 0
        for line in lines:
            try:
                row = json.loads(line)
            except (json.JSONDecodeError, RecursionError):
                continue
            if isinstance(row, dict) and {"instance", "method"} <= row.keys():
                rows.append(row)
                found += 1
        if not found and any(line.strip() for line in lines):
            raise InputError(f"{p}: not a benchmark results file (no JSON result line among its {len(lines):,} lines)")
    return rows


def same_results(a: list[dict], b: list[dict]) -> list[str]:
    """What differs between two runs of one grid (lines matched by run key), timings aside
    (every key ending in _s, and the start time): [] when both hold the same cells with the
    same values."""
    ka = {r["run_key"]: untimed(r) for r in a}
    kb = {r["run_key"]: untimed(r) for r in b}
    out = [f"only in the first: {k}" for k in sorted(ka.keys() - kb.keys())]
    out += [f"only in the second: {k}" for k in sorted(kb.keys() - ka.keys())]
    for k in sorted(ka.keys() & kb.keys()):
        ra, rb = ka[k], kb[k]
        for f in sorted(ra.keys() | rb.keys()):
            if ra.get(f) != rb.get(f):
                out.append(f"{ra['instance']} {ra['method']} seed {ra['seed']}: {f} {ra.get(f)!r} != {rb.get(f)!r}")
    return out
