"""CBC on the direct path: the CBC binary PuLP bundles, run by cpo itself on the model's
MPS file (HiGHS writes it), so that the call's deadline stops it: CBC's own -sec is not
looked at inside its root LP (the dozer: 25 s at -sec 1), so the process is killed
WATCHDOG_GRACE_S after the deadline and the warm start is reported."""

from __future__ import annotations

import contextlib
import re
import subprocess
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from cpo.models.highs_model import write_model
from cpo.models.matrix import MatrixModel

from .backend import Backend, Limits, backend
from .options import Context, ExactOptions, RawSolution
from .result import Status

WATCHDOG_GRACE_S = 0.25  # CBC's overrun past the call's deadline before it is stopped


_RESULT = re.compile(r"^Result - (.*)$", re.M)
_FINAL_OBJ = re.compile(r"^Objective value:\s+([-+0-9.eE]+)", re.M)
_FINAL_LB = re.compile(r"^Lower bound:\s+([-+0-9.eE]+)", re.M)


def final_bound(log: str, objective: float | None, maximize: bool, gap: float) -> tuple[str, float | None]:
    """(CBC's final result line, its final bound in the model's sense) from a CBC log.

    Only CBC's closing summary is read (never the intermediate "best possible" lines):
    "Lower bound" when it stopped early; when it proved optimality its bound lies within
    its stopping gap, so objective * (1 + gap) (maximization) bounds the optimum. CBC
    minimizes the negated objective of a maximization, which the summary's sign shows."""
    res = _RESULT.findall(log)
    result = res[-1].strip() if res else ""
    if objective is None or not result:
        return result, None
    tail = log[log.rfind("Result - ") :]
    obj_m, lb_m = _FINAL_OBJ.findall(tail), _FINAL_LB.findall(tail)
    sign = 1.0
    if obj_m and maximize and abs(float(obj_m[-1]) + objective) < abs(float(obj_m[-1]) - objective):
        sign = -1.0  # the summary is in CBC's minimization of -objective
    if result.startswith("Optimal"):
        slack = gap * max(abs(objective), 1e-9)
        return result, objective + slack if maximize else objective - slack
    if lb_m:
        return result, sign * float(lb_m[-1])
    return result, None


_LOG_LINE = re.compile(r"best solution ([-+0-9.eE]+), best possible ([-+0-9.eE]+)")


@contextlib.contextmanager
def _tail_progress(log: str, ctx: Context, maximize: bool):
    """While CBC runs (a subprocess), read its log and report incumbent and bound."""
    if not ctx.progress.show:
        yield
        return
    stop = threading.Event()
    sign = -1.0 if maximize else 1.0  # CBC minimizes the negated objective of a maximization

    def tail():
        while not stop.wait(1.0):
            try:
                found = _LOG_LINE.findall(Path(log).read_text(errors="replace"))
            except OSError:
                continue
            if found:
                inc, bnd = (sign * float(v) for v in found[-1])
                ctx.progress.update(incumbent=inc, bound=bnd)

    t = threading.Thread(target=tail, daemon=True)
    t.start()
    try:
        yield
    finally:
        stop.set()
        t.join(timeout=2)


def native_options(lim: Limits, opts: ExactOptions) -> dict:
    """CBC's command options for one run: the time limit (the time left less the reserve, at
    least 1 s; wall-clock), gap, threads, the seeds, then the user's raw params (CBC option
    names) as they are."""
    seed = lim.seed % 2**31
    out = {"sec": lim.time_s, "timeMode": "elapsed", "ratio": lim.gap, "threads": lim.threads}
    out |= {"randomSeed": seed, "randomCbcSeed": max(1, seed)}
    return {k: v for k, v in out.items() if v is not None} | dict(opts.params or {})


def _write_start(path: Path, names: list[str], start: np.ndarray) -> None:
    """A CBC solution file (its -mips format) holding the start vector."""
    lines = ["Stopped on time - objective value 0\n"]
    lines += [f"{i:>7} {n} {float(v):>15} {0:>23}\n" for i, (n, v) in enumerate(zip(names, start, strict=True))]
    path.write_text("".join(lines))


def read_solution(path: Path, names: list[str]) -> tuple[str, np.ndarray | None]:
    """(CBC's status line, the values of the variables ``names``) from its -solution file
    (the status, then rows and columns: index, name, value, reduced cost; "**" marks an
    infeasible one)."""
    try:
        text = path.read_text(errors="replace")
    except OSError:
        return "", None
    lines = text.splitlines()
    if not lines:
        return "", None
    where = {n: i for i, n in enumerate(names)}
    x = np.zeros(len(names))
    for line in lines[1:]:
        parts = line.split()
        if parts and parts[0] == "**":
            parts = parts[1:]
        if len(parts) >= 3 and parts[1] in where:
            x[where[parts[1]]] = float(parts[2])
    return lines[0], x


def _run(args: list[str], log: str, ctx: Context) -> bool:
    """Run CBC (stdout and stderr to ``log``) until it ends, or until the call's deadline
    has passed by WATCHDOG_GRACE_S or the call is stopped: then it is killed. Whether it
    was killed."""
    left = ctx.deadline.remaining()
    end = None if left is None else time.perf_counter() + left + WATCHDOG_GRACE_S
    with open(log, "w") as out:
        proc = subprocess.Popen(args, stdout=out, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
        try:
            while True:
                try:
                    proc.wait(timeout=0.05)
                    return False
                except subprocess.TimeoutExpired:
                    if ctx.deadline.stopped() or (end is not None and time.perf_counter() >= end):
                        proc.kill()
                        proc.wait()
                        return True
        except BaseException:  # an interrupt: no CBC is left running
            proc.kill()
            proc.wait()
            raise


def solve(b: Backend, model: MatrixModel, ctx: Context, opts: ExactOptions, start: np.ndarray | None) -> RawSolution:
    import pulp  # only for the CBC binary it bundles

    names = model.var_names()
    maximize = model.sense == "max"
    with tempfile.TemporaryDirectory(prefix="cpo-cbc-") as tmp:
        mps, mst, sol = Path(tmp) / "model.mps", Path(tmp) / "start.mst", Path(tmp) / "model.sol"
        write_model(model, str(mps))  # OBJSENSE is ignored by CBC: -max says it
        args = [pulp.PULP_CBC_CMD().path, str(mps)] + (["-max"] if maximize else [])
        if start is not None:
            _write_start(mst, names, start)
            args += ["-mips", str(mst)]
        for k, v in b.options(ctx, opts).items():
            args += [f"-{k}", str(v)]
        args += ["-solve", "-printingOptions", "all", "-solution", str(sol)]
        log = opts.log_file or str(Path(tmp) / "cbc.log")
        with _tail_progress(log, ctx, maximize):
            killed = _run(args, log, ctx)
        if killed:
            return RawSolution(
                Status.TIME_LIMIT,
                None,
                None,
                None,
                f"CBC was stopped {WATCHDOG_GRACE_S:g} s after the call's time limit (its root LP does not "
                "look at its own limit)",
            )
        text = Path(log).read_text(errors="replace") if Path(log).is_file() else ""
        head, x_all = read_solution(sol, names)
    words = head.split()
    word = words[0] if words else ""
    # "Optimal - objective value V", "Stopped on time - objective value V" (an integer
    # solution), "Stopped on time (no integer solution - continuous used)" (none)
    has_sol = x_all is not None and (word == "Optimal" or (word == "Stopped" and words[4:5] == ["objective"]))
    x = x_all[: model.n_x] if has_sol else None
    obj = model.objective(x_all) if has_sol else None
    result, bound = final_bound(text, obj, maximize, float(ctx.gap))
    stopped = result.startswith("Stopped") or "time limit" in result.lower()
    if word in ("Infeasible", "Integer") or result.startswith("Problem proven infeasible"):
        st = Status.INFEASIBLE
    elif has_sol and word == "Optimal" and not stopped:
        st = Status.OPTIMAL
    elif has_sol:
        st = Status.TIME_LIMIT if stopped else Status.FEASIBLE
    else:
        st = Status.TIME_LIMIT if stopped else Status.ERROR
    return RawSolution(st, x, obj, bound, result or word or "CBC wrote no solution")


@backend
class CbcBackend(Backend):
    """CBC 2.10 bundled with PuLP, on the sparse matrix model."""

    solver, packages = "cbc", ("pulp",)
    summary = "CBC 2.10, the binary PuLP bundles (run by cpo on an MPS file, or Pyomo's cbc plugin)"
    time_floor = 1.0  # CBC takes whole seconds

    def native_options(self, lim: Limits, opts: ExactOptions) -> dict:
        return native_options(lim, opts)

    def solve(self, model, ctx: Context, opts: ExactOptions, start) -> RawSolution:
        return solve(self, model, ctx, opts, start)
