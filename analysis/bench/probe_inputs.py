"""The hardening issue's (#26) bad inputs, run one by one as a user would run them: each
case is a `cpo` command in a fresh process (its own results and instance folders), and
the table says what happened -- a one-line error (exit 2, no traceback), a result (exit 0),
or something else (a traceback, a crash, a time-out) -- with the wall time, the process's
peak memory and the last line it printed.

    python analysis/bench/probe_inputs.py [--out results/probe-inputs] [--only ID,ID]

Writes ``cases.jsonl`` (one line per case) and ``cases.md`` (the table) under --out, and
exits 1 when any case ends in neither a clean error nor a correct result.
"""

from __future__ import annotations

import argparse
import gzip
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

TIMEOUT_S = 240.0


def _cpo(*args: str) -> list[str]:
    return [sys.executable, "-m", "cpo", *args]


SCENES = {
    "scene-mesh-123": {"mesh": 123},
    "scene-spacing-nan": {"aoi.0.spacing_m": float("nan")},
    "scene-seed-neg": {"seed": -4},
    "scene-spacing-1e-5": {"aoi.0.spacing_m": 1e-5},
    "scene-eval-spacing-nan": {"evaluation_spacing_m": float("nan")},
    "scene-n-true": {"n_cameras": True},
    "scene-quality-1e9": {"quality": "at-least:1000000000"},
    "scene-mounts-1e7": {"mounts.0.count": 10_000_000},
}


def _scene(tmp: Path, cid: str, **changes) -> Path:
    """Scene file ``cid``.json over a small room mesh (the fuzz tests' template), with ``changes``."""
    doc = {
        "name": "probe",
        "mesh": "room.ply",
        "mounts": [{"kind": "patch", "sampling": "random", "count": 50, "origin": [0.5, 0.5, 2.9], "u": [15, 0, 0]}],
        "orientations": {"kind": "random", "count": 2, "pitch_range_deg": [10.0, 80.0]},
        "aoi": [{"lo": [0, 0, 0], "hi": [16, 10, 2], "spacing_m": 0.5}],
        "camera": {"hfov_deg": 90.0, "vfov_deg": 60.0, "far_m": 12.0},
        "n_cameras": 5,
        "quality": "at-least:1",
        "seed": 3,
    }
    for key, value in changes.items():
        where, _, last = key.rpartition(".")
        d = doc
        for part in where.split(".") if where else []:
            d = d[int(part)] if isinstance(d, list) else d[part]
        d[last] = value
    path = tmp / f"{cid}.json"
    path.write_text(json.dumps(doc, allow_nan=True))
    return path


def _result(tmp: Path, base: dict, name: str, change) -> Path:
    d = json.loads(json.dumps(base))
    change(d)
    p = tmp / name
    p.write_text(json.dumps(d))
    return p


def _cli_cases(tmp: Path, res: dict, out: list[str]) -> list[tuple[str, str, list[str] | None, str]]:
    """The command-line values of the probe (res: the mutated Result files; out: the output flags)."""
    return [
        (cid, "cli", _cpo(*args), "")
        for cid, args in {
            "cli-budget-nan": ["solve", "dozer", "--budget", "nan", *out],
            "cli-length-inf": ["instance", "--mesh", "MESH", "--length", "inf"],
            "cli-spacing-inf": ["solve", "car-S", "--spacing", "inf", *out],
            "cli-yaw-step-1e-9": ["solve", "car-S", "--yaw-step", "1e-9", *out],
            "cli-annealing-1e18": ["solve", "dozer", "--method", "annealing@iterations=1e18", *out],
            "cli-pub1-seed-neg": ["instance", "pub1-bulldozer", "--seed", "-1"],
            "cli-json-dir": ["solve", "dozer", "--method", "greedy", "--json", str(tmp), *out],
            "cli-out-proc": ["solve", "dozer", "--method", "greedy", "--out", "/proc/x", "--quiet"],
            "design-port-neg": ["design", "dozer", "--port", "-1", "--no-browser"],
            "design-port-70000": ["design", "dozer", "--port", "70000", "--no-browser"],
            "tables-garbage": ["tables", str(tmp / "r-binary.json")],
            "cli-steps-1e6": ["solve", "car-S", "--profile", "thesis", "--steps", "1000000", *out],
            "cli-yaw-step-1e-6": ["solve", "car-S", "-s", "orientations.yaw_step_deg=1e-6", *out],
            "cli-solver-threads-1e6": ["solve", "car-S", "--solver-threads", "1000000", "--time-limit", "30", *out],
            "cli-params-threads-1e5": ["solve", "car-S", "-o", "params.threads=100000", "--time-limit", "20", *out],
            "cli-pareto-300": ["solve", "car-S", "--model", "pareto", "--n-max", "300", "--time-limit", "10", *out],
            "cli-mr-m-nan": ["solve", "dozer", "--method", "multires:highs", "--mr-m", "nan", *out],
            "cli-local-search-time-neg": ["solve", "dozer", "--method", "local-search@time=-1", *out],
            "cli-highs-unknown-option": ["solve", "dozer", "-o", "params.no_such_option=1", *out],
            "cli-highs-negative-option": ["solve", "dozer", "-o", "params.mip_rel_gap=-1", *out],
            "cli-highs-nan-option": ["solve", "dozer", "-o", "params.time_limit=nan", *out],
            "cli-log-file-nodir": ["solve", "dozer", "--log-file", "/nonexistent/dir/log", *out],
            "cli-cov-min-1e12": ["solve", "car-S", "--profile", "thesis", "--cov-min", "1000000000000", *out],
            "cli-start-negative": ["solve", "dozer", "--method", "local-search", "--start", str(res["pose_neg"]), *out],
            "cli-start-out-of-range": [
                "solve",
                "dozer",
                "--method",
                "local-search",
                "--start",
                str(res["pose_big"]),
                *out,
            ],
            "show-pose-999999": ["show", str(res["pose_big"])],
            "show-no-digest": ["show", str(res["no_digest"])],
            "cli-n-1188-greedy": ["solve", "dozer", "--method", "greedy", "--n", "1188", *out],
            "cli-gap-before-load": ["solve", "bulldozer-128", "--gap", "-1", *out],
            "mesh-directory": ["instance", "--mesh", str(tmp)],
            "mesh-fifo": ["instance", "--mesh", "FIFO"],
            "mesh-dev-zero": ["instance", "--mesh", "/dev/zero"],
            "mesh-scaled-1e30": ["instance", "--mesh", "HUGE", "--profile", "thesis"],
            "voxel-length-nan": ["instance", "--voxels", "VOX", "-s", "length=nan"],
            "points-spacing-zero": ["solve", "car-S", "-s", "points.spacing_m=0", *out],
            "sparse-obj-2g": ["instance", "--mesh", "SPARSE.obj"],
            "sparse-stl-2g": ["instance", "--mesh", "SPARSE.stl"],
            "sparse-ply-2g": ["instance", "--mesh", "SPARSE.ply"],
            "quality-clipped-1e9": [
                "solve",
                "dozer",
                "--model",
                "k-coverage",
                "-p",
                "quality=clipped:1000000000",
                *out,
            ],
            "quality-random-1e9": [
                "solve",
                "dozer",
                "--model",
                "k-coverage",
                "-p",
                "quality=random:1:1000000000",
                *out,
            ],
            "binvox-600-physical": ["instance", "--voxels", "BIG.binvox", "-s", "length=8", "--max-memory", "3G"],
            "grid-seeds-abc": ["bench", "GRID"],
            "results-read-only": ["solve", "dozer", "--method", "greedy", "--out", "RO", "--no-picture", "--quiet"],
        }.items()
    ]


def _third_pass(tmp: Path, res: dict, out: list[str]) -> list[tuple[str, str, list[str] | None, str]]:
    """The hardening issue #41's rows (an adversarial re-test's 20 findings and its smaller
    points), each as the user ran it."""
    grid = ["bench"]
    rows = {
        "grid-name-escape": [*grid, "G-ESCAPE"],
        "grid-method-twice": [*grid, "G-TWICE"],
        "grid-bad-option": [*grid, "G-OPTION"],
        "grid-max-runs-neg": [*grid, "G-OK", "--max-runs", "-1"],
        "grid-out-dev-full": [*grid, "G-OK", "--out", "/dev/full", "--max-runs", "1"],
        "grid-resume-garbage": [*grid, "G-OK", "--out", "JUNK.jsonl"],
        "results-link-outside": ["solve", "dozer", "--method", "greedy", "--no-picture", "--quiet"],
        "mount-surface-dev-zero": ["instance", "--mesh", "MESH", "-s", "mount_surface=/dev/zero"],
        "annealing-5e7-limit-5": [
            "solve",
            "dozer",
            "--method",
            "annealing",
            "-o",
            "iterations=50000000",
            "--time-limit",
            "5",
            "--threads",
            "1",
            *out,
        ],
        "cbc-root-lp-limit-4": ["solve", "dozer", "--method", "cbc", "-o", "fixing=off", "--time-limit", "4", *out],
        "limit-0.5-dozer": ["solve", "dozer", "--time-limit", "0.5", *out],
        "local-search-fixed-huge": ["solve", "dozer", "--method", "local-search", "-o", "fixed=99999999", *out],
        "ils-seed-neg": ["solve", "dozer", "--method", "ils", "--seed", "-1", *out],
        "lh-rpso-seed-neg": ["solve", "dozer", "--method", "lh-rpso", "--seed", "-1", *out],
        "rwls-seed-neg": ["solve", "dozer", "--method", "rwls", "--seed", "-5", *out],
        "length-1e308": ["instance", "--mesh", "MESH", "-s", "length=1e308"],
        "mesh-proc-self-mem": ["instance", "--mesh", "/proc/self/mem"],
        "thesis-results-dev-zero": ["tables", "EMPTY.jsonl"],
        "name-300": ["instance", "car-S", "--name", "x" * 300],
        "show-zero-cameras": ["show", str(res["zero"])],
        "show-duplicate-cameras": ["show", str(res["dup"])],
        "show-objective-nan": ["show", str(res["nan"])],
        "show-objective-1e400": ["show", str(res["huge"])],
        "n-arabic-indic": ["solve", "dozer", "-p", "n=\u0665", *out],
        "n-underscore": ["solve", "dozer", "-p", "n=1_0", *out],
        "cost-column-no-budget": ["solve", "dozer", "-p", "cost_column=../../etc", *out],
        "length-empty": ["instance", "--mesh", "MESH", "-s", "length="],
        "binvox-translate-nan": ["instance", "--voxels", "NAN.binvox", "-s", "length=4"],
        "binvox-scale-nan": ["instance", "--voxels", "NANSCALE.binvox", "-s", "length=4"],
        "progress-banana": ["solve", "dozer", "--method", "greedy", *out[:-1]],  # without --quiet: read
        "data-dir-a-file": ["instance", "bulldozer-32", "--force"],
        "multires-max-levels-0": ["solve", "dozer", "--method", "multires:greedy", "-o", "max_levels=0", *out],
        "log-file-dev-full": ["solve", "dozer", "-o", "log_file=/dev/full", *out],
        "show-out-txt": ["show", str(res["zero"]), "--out", str(tmp / "x.txt")],
        "export-lp-as-mps": ["export", "dozer", "--out", str(tmp / "m.lp"), "--format", "mps"],
    }
    return [(cid, "third-pass", _cpo(*args), "") for cid, args in rows.items()]


ENV_OF = {  # the environment a case adds (the rest is the probe's own)
    "thesis-results-dev-zero": {"CPO_THESIS_RESULTS": "/dev/zero"},
    "progress-banana": {"CPO_PROGRESS": "banana"},
    "data-dir-a-file": {"CPO_DATA_DIR": "/etc/passwd"},
}


def _result_files(tmp: Path, result: Path) -> dict[str, Path]:
    """The damaged and mutated copies of a Result file the cases read, by name."""
    base = json.loads(result.read_text())
    res = {}
    (tmp / "result-dir").mkdir(exist_ok=True)
    res["dir"] = tmp / "result-dir"
    for name, body in {"array": "[1, 2]", "string": '"x"', "null": "null", "nested": "[" * 100_000}.items():
        (tmp / f"r-{name}.json").write_text(body)
        res[name] = tmp / f"r-{name}.json"
    (tmp / "r-binary.json").write_bytes(os.urandom(4096))
    res["binary"] = tmp / "r-binary.json"

    def cam(key, value):
        return lambda d: d["cameras"][0].__setitem__(key, value)

    res["pose_abc"] = _result(tmp, base, "r-abc.json", cam("pose_id", "abc"))
    res["pose_big"] = _result(tmp, base, "r-big.json", cam("pose_id", 999999))
    res["pose_float"] = _result(tmp, base, "r-float.json", cam("pose_id", 1.5))
    res["pose_neg"] = _result(tmp, base, "r-neg.json", cam("pose_id", -1))
    res["pos_str"] = _result(tmp, base, "r-pos.json", cam("position", ["a", "b", "c"]))
    res["no_digest"] = _result(tmp, base, "r-nodigest.json", lambda d: d["provenance"].pop("params_digest", None))
    res["zero"] = _result(tmp, base, "r-zero.json", lambda d: d.update(cameras=[]))
    text = result.read_text()
    for key, body in {
        "dup": '{"cameras": [], ' + text.lstrip()[1:],
        "nan": text.replace('"objective": ', '"objective": NaN, "was": ', 1),
        "huge": text.replace('"objective": ', '"objective": 1e400, "was": ', 1),
    }.items():
        (tmp / f"r-{key}.json").write_text(body)
        res[key] = tmp / f"r-{key}.json"
    return res


def cases(tmp: Path, result: Path) -> list[tuple[str, str, list[str] | None, str]]:
    """(id, group, argv, what the issue saw) for every named case."""
    res = _result_files(tmp, result)
    out = ["--out", str(tmp / "results"), "--no-picture", "--no-scene", "--quiet"]
    solve = ["solve", "dozer", "--method", "greedy", *out]

    rows: list[tuple[str, str, list[str] | None, str]] = []
    for key in ("dir", "array", "string", "null", "binary", "nested", "pose_abc", "pos_str", "pose_big", "pose_float"):
        rows.append((f"result-{key}-show", "traceback", _cpo("show", str(res[key])), "traceback"))
        rows.append(
            (
                f"result-{key}-start",
                "traceback",
                _cpo(*solve[:3], "local-search", "--start", str(res[key]), *out),
                "traceback",
            )
        )
    rows.append(("result-compare", "traceback", _cpo("compare", str(res["array"]), str(result)), "traceback"))
    rows.append(
        (
            "design-result-dir",
            "traceback",
            _cpo("design", "dozer", "--result", str(res["dir"]), "--port", "0", "--no-browser"),
            "traceback",
        )
    )
    # scene files
    for cid in SCENES:
        rows.append((cid, "scene", _cpo("solve", "--scene", str(tmp / f"{cid}.json"), "--method", "greedy", *out), ""))
    deep = tmp / "scene-deep.json"
    deep.write_text("[" * 100_000)
    rows.append(("scene-deep-json", "scene", _cpo("instance", "--scene", str(deep)), "RecursionError"))
    # OR-Library / rail / GECCO headers
    (tmp / "rail-huge.txt").write_text("1000 1000000000000\n1 1 1\n")
    (tmp / "int64.txt").write_text("3 99999999999999999999999\n1 2 1\n")
    (tmp / "gecco.txt").write_text("500000000 500000000\n1 2\n")
    with gzip.open(tmp / "bomb.txt.gz", "wb") as f:
        for _ in range(3000):
            f.write(b"1 " * 500_000)
    for cid, name, fmt in (
        ("orlib-rail-1e12", "rail-huge.txt", "rail"),
        ("orlib-beyond-int64", "int64.txt", "orlib"),
        ("orlib-gecco-5e8", "gecco.txt", "gecco"),
        ("orlib-gzip-bomb", "bomb.txt.gz", "orlib"),
    ):
        rows.append(
            (
                cid,
                "orlib",
                _cpo("solve", "--orlib", str(tmp / name), "-s", f"format={fmt}", *out),
                "",
            )
        )
    rows += _cli_cases(tmp, res, out)
    rows += _third_pass(tmp, res, out)
    return rows


def _fixtures(tmp: Path) -> None:
    """The files some cases name (meshes, voxels, a grid, a read-only folder)."""
    import numpy as np
    import trimesh

    trimesh.creation.box(extents=(16, 10, 3)).apply_translation((8, 5, 1.5)).export(tmp / "room.ply")
    for cid, changes in SCENES.items():
        _scene(tmp, cid, **changes)
    mesh = trimesh.creation.box(extents=(4, 2, 1.5))
    mesh.export(tmp / "box.obj")
    huge = mesh.copy()
    huge.apply_scale(1e30)
    huge.export(tmp / "huge.obj")
    os.mkfifo(tmp / "fifo.obj")
    for suffix in ("obj", "stl", "ply"):
        with open(tmp / f"sparse.{suffix}", "wb") as f:
            f.truncate(2 * 2**30)
    (tmp / "grid.toml").write_text('instances = ["dozer"]\nmethods = ["greedy"]\nseeds = "abc"\n')
    one = 'instances = ["dozer"]\nmethods = ["greedy"]\n'
    (tmp / "g-escape.toml").write_text('name = "../../elsewhere/ESCAPED-grid"\n' + one)
    (tmp / "g-twice.toml").write_text('instances = ["dozer"]\nmethods = ["greedy", "greedy"]\n')
    (tmp / "g-option.toml").write_text('instances = ["dozer"]\nmethods = ["ils@time=6"]\n')
    (tmp / "g-ok.toml").write_text('name = "probe-ok"\n' + one)
    (tmp / "junk.jsonl").write_bytes(os.urandom(3000) + b"\xff")
    (tmp / "empty.jsonl").write_text("")
    (tmp / "results").mkdir(exist_ok=True)
    (tmp / "elsewhere").mkdir(exist_ok=True)
    (tmp / "results" / "dozer").symlink_to(tmp / "elsewhere")  # a results folder that leads out
    small = np.zeros((8, 8, 8), bool)
    small[2:6, 2:6, 2:6] = True
    for name, header in (
        ("nan.binvox", "translate nan 0 0\nscale 1"),
        ("nanscale.binvox", "translate 0 0 0\nscale nan"),
    ):
        with open(tmp / name, "wb") as f:
            f.write(f"#binvox 1\ndim 8 8 8\n{header}\ndata\n".encode())
            flat = small.transpose(0, 2, 1).ravel()
            f.write(_rle(flat))
    ro = tmp / "read-only"
    ro.mkdir()
    os.chmod(ro, 0o500)
    vox = np.zeros((600, 600, 600), bool)
    vox[200:400, 250:350, 100:500] = True
    with open(tmp / "big.binvox", "wb") as f:
        f.write(b"#binvox 1\ndim 600 600 600\ntranslate 0 0 0\nscale 6\ndata\n")
        f.write(_rle(vox.transpose(0, 2, 1).ravel()))


def _rle(flat) -> bytes:
    """binvox's run-length bytes of a flat bool array (value, count <= 255 pairs)."""
    import numpy as np

    change = np.flatnonzero(np.diff(flat.astype(np.int8))) + 1
    starts = np.concatenate([[0], change])
    lengths = np.diff(np.concatenate([starts, [flat.size]]))
    out = bytearray()
    for s, n in zip(starts, lengths, strict=True):
        while n > 0:
            out += bytes([int(flat[s]), min(int(n), 255)])
            n -= 255
    return bytes(out)


def fixture_names(tmp: Path) -> dict[str, str]:
    """The names the cases use for the fixture files."""
    return {
        "MESH": str(tmp / "box.obj"),
        "FIFO": str(tmp / "fifo.obj"),
        "HUGE": str(tmp / "huge.obj"),
        "VOX": str(tmp / "big.binvox"),
        "SPARSE.obj": str(tmp / "sparse.obj"),
        "SPARSE.stl": str(tmp / "sparse.stl"),
        "SPARSE.ply": str(tmp / "sparse.ply"),
        "BIG.binvox": str(tmp / "big.binvox"),
        "GRID": str(tmp / "grid.toml"),
        "RO": str(tmp / "read-only"),
        "G-ESCAPE": str(tmp / "g-escape.toml"),
        "G-TWICE": str(tmp / "g-twice.toml"),
        "G-OPTION": str(tmp / "g-option.toml"),
        "G-OK": str(tmp / "g-ok.toml"),
        "JUNK.jsonl": str(tmp / "junk.jsonl"),
        "EMPTY.jsonl": str(tmp / "empty.jsonl"),
        "NAN.binvox": str(tmp / "nan.binvox"),
        "NANSCALE.binvox": str(tmp / "nanscale.binvox"),
    }


def _run(argv: list[str], env: dict) -> dict:
    """Run ``argv`` (at most TIMEOUT_S, then its process group is killed): exit code, wall
    time, the process's own peak memory (wait4), whether it printed a traceback, its last line."""
    t = time.perf_counter()
    with tempfile.TemporaryFile() as out:
        p = subprocess.Popen(argv, stdout=out, stderr=subprocess.STDOUT, env=env, start_new_session=True)
        end = time.monotonic() + TIMEOUT_S
        while time.monotonic() < end and os.waitid(os.P_PID, p.pid, os.WEXITED | os.WNOHANG | os.WNOWAIT) is None:
            time.sleep(0.05)
        timed_out = time.monotonic() >= end
        if timed_out:
            os.killpg(p.pid, 9)
        _, status, usage = os.wait4(p.pid, 0)
        p.returncode = os.waitstatus_to_exitcode(status)
        out.seek(0)
        text = out.read().decode("utf-8", "replace")
    lines = [x for x in text.strip().splitlines() if x.strip()]
    return {
        "exit": "timeout" if timed_out else p.returncode,
        "wall_s": round(time.perf_counter() - t, 2),
        "peak_mb": round(usage.ru_maxrss / 1024),
        "traceback": "Traceback (most recent call last)" in text,
        "last": lines[-1][:300] if lines else "",
    }


def _limit(command: str) -> float | None:
    """The --time-limit a case's command gives (None: none)."""
    words = command.split()
    return float(words[words.index("--time-limit") + 1]) if "--time-limit" in words else None


def verdict(row: dict) -> str:
    if row["traceback"] or row["exit"] not in (0, 2, 3):
        return "NOT CLEAN"
    t = _limit(row["command"])
    if t is not None and row["exit"] == 0 and row["wall_s"] > max(1.1 * t, t + 1.0):
        return "OVER LIMIT"
    return {0: "result", 2: "one-line error", 3: "result (infeasible, exit 3)"}[row["exit"]]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default="results/probe-inputs")
    ap.add_argument("--only", default="", help="comma-separated case ids")
    ap.add_argument("--fixtures", help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.fixtures:
        _fixtures(Path(a.fixtures))
        return 0
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix="cpo-probe-"))
    env = dict(
        os.environ, CPO_PROGRESS="0", CPO_INSTANCE_DIR=str(tmp / "instances"), CPO_RESULTS_DIR=str(tmp / "results")
    )
    try:
        subprocess.run(_cpo("instance", "dozer"), env=env, check=True, capture_output=True)
        subprocess.run(_cpo("instance", "car-S"), env=env, check=True, capture_output=True)
        subprocess.run(
            _cpo("solve", "dozer", "--method", "greedy", "--out", str(tmp / "base"), "--no-picture", "--quiet"),
            env=env,
            check=True,
            capture_output=True,
        )
        result = next((tmp / "base").glob("*.json"))
        # the files are made in a process of their own: a child forked from a parent that
        # held them would count the parent's pages in its peak memory
        subprocess.run([sys.executable, __file__, "--fixtures", str(tmp)], check=True)
        names = fixture_names(tmp)
        only = {x for x in a.only.split(",") if x}
        rows = []
        with open(out / "cases.jsonl", "w") as f:
            for cid, group, argv_, _seen in cases(tmp, result):
                if only and cid not in only:
                    continue
                argv_ = [names.get(x, x) for x in argv_]
                row = {
                    "id": cid,
                    "group": group,
                    "command": " ".join(argv_[2:]).replace(str(tmp), "$TMP"),
                    **_run(argv_, env | ENV_OF.get(cid, {})),
                }
                row["verdict"] = verdict(row)
                row["last"] = row["last"].replace(str(tmp), "$TMP")
                rows.append(row)
                f.write(json.dumps(row) + "\n")
                f.flush()
                print(
                    f"{cid:32s} {row['verdict']:16s} exit {row['exit']!s:7s} {row['wall_s']:7.1f} s "
                    f"{row['peak_mb']!s:>6} MB  {row['last'][:110]}",
                    flush=True,
                )
        with open(out / "cases.md", "w") as f:
            f.write(
                "| case | command | what happens now | exit | s | peak MB | last line |\n"
                "|---|---|---|---|---|---|---|\n"
            )
            for r in rows:
                last = r["last"].replace("|", "\\|")
                f.write(
                    f"| {r['id']} | `{r['command'][:90]}` | {r['verdict']} | {r['exit']} | {r['wall_s']} | "
                    f"{r['peak_mb']} | {last[:160]} |\n"
                )
        bad = [r["id"] for r in rows if r["verdict"] in ("NOT CLEAN", "OVER LIMIT")]
        escaped = [str(p) for p in tmp.parent.glob("ESCAPED*")] + [str(p) for p in (tmp / "elsewhere").iterdir()]
        tracebacks = sum(r["traceback"] for r in rows)
        hangs = sum(r["exit"] == "timeout" for r in rows)
        over = sum(r["verdict"] == "OVER LIMIT" for r in rows)
        print(
            f"{len(rows)} cases: {len(rows) - len(bad)} clean, {len(bad)} not clean {bad}; {tracebacks} tracebacks, "
            f"{hangs} hangs, {len(escaped)} escapes {escaped}, {over} limits over max(+10 %, +1 s); "
            f"load average {os.getloadavg()[0]:.2f} at the end"
        )
        return 1 if bad or escaped else 0
    finally:
        os.chmod(tmp / "read-only", 0o700) if (tmp / "read-only").exists() else None
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
