"""Continuous camera orientation with a certificate: the ``refine`` method.

The model (:mod:`cpo.generators.continuous`): the instance's mounts, n cameras at distinct
mounts, each with a free yaw and pitch in its mount's box. ``refine`` brackets the
continuous optimum between a lower bound (a solution found) and an upper bound (proved):

* Lower bound. The discrete optimum over the instance's own poses (the default grid), then
  a pose pool: each chosen camera is re-aimed at what the others miss by exact coordinate
  ascent (for a fixed pitch the coverage of one camera is constant between the yaw angles
  where a point crosses a face of its view, so sweeping those event angles finds the best
  yaw exactly; likewise pitch for a fixed yaw), every mount's best orientation for the
  points the others miss is added, and the MIP over the pool re-selects the mounts.
* Upper bound. The mounts' orientation boxes are tiled with cells; each cell's inflated
  view holds everything any orientation in it sees, so max coverage over the cells bounds
  the continuous optimum. The LP relaxation over the cells (column generation) prices
  every cell; a cell whose price cannot beat the lower bound holds no better solution and
  is dropped for good; the cells the LP uses are split in four, which tightens their
  inflation. When few cells remain, the MIP over them gives the bound.

The Result is ``optimal`` when the bounds meet within the requested gap; otherwise it
carries both (``bound``, ``extra.lower_bound_history``, ``extra.upper_bound_history``).
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from cpo.core.errors import InputError
from cpo.core.instance import Instance
from cpo.core.memory import human, memory_budget
from cpo.core.progress import SolveProgress
from cpo.generators.continuous import Cells, cell_matrix, cells_by_mount, continuous_model
from cpo.generators.rules import share_rule
from cpo.generators.tables import poses_table
from cpo.models.problem import Model, ModelKind
from cpo.models.reductions import Reduced
from cpo.models.specs import MaxCoverage

from .details import RefineDetails
from .lp_fixing import lp_prices
from .options import Context
from .registry import MethodBase, get, method
from .result import Result, Status
from .settle import settle


@dataclass(frozen=True)
class RefineOptions:
    """cell: initial cell size (degrees, yaw and pitch); min_cell: cells are not split
    below this; pool_rounds: rounds of the pose pool; scan_step: step of the mounts'
    best-orientation scan (degrees); centres: the most promising cells whose centres join
    the lower-bound MIP each round; inner: the exact method of every MIP."""

    cell: float = 15.0
    min_cell: float = 0.25
    pool_rounds: int = 3
    scan_step: float = 5.0
    centres: int = 20000
    inner: str = "highs"

    def __post_init__(self):
        if not (0 < self.min_cell <= self.cell):
            raise InputError(f"refine: need 0 < min_cell <= cell, got {self.min_cell}, {self.cell}")


# -- exact one-dimensional sweeps ---------------------------------------------------------------


def _arcs(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Angles x where a cos x + b sin x + c changes sign: (K, 2) (NaN where it does not)."""
    r = np.hypot(a, b)
    g = np.arctan2(b, a)
    with np.errstate(invalid="ignore", divide="ignore"):
        h = np.arccos(np.clip(-c / np.where(r > 0, r, np.nan), -2, 2))
    h = np.where(np.abs(-c / np.where(r > 0, r, np.nan)) <= 1, h, np.nan)
    return np.stack([g - h, g + h], axis=1)


def _events(model, m: int, idx: np.ndarray, fixed: float, over: str) -> np.ndarray:
    """The yaw offsets (over="yaw", pitch fixed) or pitches (over="pitch", yaw fixed), in
    degrees, where one of the points ``idx`` crosses a face of mount m's view."""
    rel = model.points[idx] - model.positions[m]
    cam = model.camera
    if cam.model != "pinhole":
        return np.zeros(0)
    tl, tr, td, tu = cam.tangent_bounds()
    if over == "yaw":
        th = math.radians(fixed)
        ct, st = math.cos(th), math.sin(th)
        rho = np.hypot(rel[:, 0], rel[:, 1])
        alpha = np.arctan2(rel[:, 1], rel[:, 0])
        rz = rel[:, 2]
        # with beta = phi - alpha: w = ct rho cos b - st rz, u = rho sin b, v = st rho cos b + ct rz
        faces = [
            (tr * ct * rho, -rho, -tr * st * rz),  # tr w - u
            (tl * ct * rho, rho, -tl * st * rz),  # tl w + u
            (tu * ct * rho - st * rho, np.zeros_like(rho), -tu * st * rz - ct * rz),  # tu w - v
            (td * ct * rho + st * rho, np.zeros_like(rho), -td * st * rz + ct * rz),  # td w + v
            (ct * rho, np.zeros_like(rho), -st * rz),  # w
        ]
        ev = np.concatenate([_arcs(a, b, c) for a, b, c in faces], axis=1) + alpha[:, None]
        ev = np.degrees(ev - model.headings[m])
    else:
        phi = model.headings[m] + math.radians(fixed)
        f = rel[:, 0] * math.cos(phi) + rel[:, 1] * math.sin(phi)
        u = rel[:, 0] * math.sin(phi) - rel[:, 1] * math.cos(phi)
        rz = rel[:, 2]
        # w = ct f - st rz, v = st f + ct rz, with x = theta: a cos x + b sin x + c
        faces = [
            (tr * f, -tr * rz, -u),  # tr w - u
            (tl * f, -tl * rz, u),  # tl w + u
            (tu * f - rz, -tu * rz - f, np.zeros_like(f)),  # tu w - v
            (td * f + rz, -td * rz + f, np.zeros_like(f)),  # td w + v
            (f, -rz, np.zeros_like(f)),  # w
        ]
        ev = np.degrees(np.concatenate([_arcs(a, b, c) for a, b, c in faces], axis=1))
    ev = ev[np.isfinite(ev)]
    if over == "yaw":
        ev = (ev + 180.0) % 360.0 - 180.0
    return ev


def _best_1d(model, m: int, yaw: float, pitch: float, need: np.ndarray, over: str) -> tuple[float, float, float]:
    """The best (yaw, pitch, weight of ``need`` points seen) moving one coordinate of a
    camera at mount m, exactly: the coverage is constant between consecutive event angles,
    so the midpoints between them (and the box's ends) are all the candidates there are."""
    idx = model.los.indices[model.los.indptr[m] : model.los.indptr[m + 1]]
    w = model.weights[idx] * need[idx]
    lo, hi = (-model.yaw_range, model.yaw_range) if over == "yaw" else (model.pitch_min, model.pitch_max)
    live = idx[w > 0]
    ev = np.sort(np.clip(_events(model, m, live, pitch if over == "yaw" else yaw, over), lo, hi))
    grid = np.unique(np.concatenate([[lo, hi], ev]))
    cand = np.concatenate([grid, (grid[1:] + grid[:-1]) / 2, [yaw if over == "yaw" else pitch]])
    ys = cand if over == "yaw" else np.full(len(cand), yaw)
    ps = np.full(len(cand), pitch) if over == "yaw" else cand
    ok = model.valid(np.full(len(cand), m), ys, ps)
    if not ok.any():
        return yaw, pitch, -1.0
    seen = model.seen(m, ys[ok], ps[ok])
    gains = seen.astype(np.float64) @ w
    k = _first_admissible(model, m, ys[ok], ps[ok], gains)
    if k is None:
        return yaw, pitch, -1.0
    return float(ys[ok][k]), float(ps[ok][k]), float(gains[k])


def _first_admissible(model, m: int, ys: np.ndarray, ps: np.ndarray, gains: np.ndarray, batch: int = 16):
    """The index of the highest gain among orientations (ys, ps) at mount m that pass the
    grid's filters (:meth:`ContinuousModel.admissible`), or None; checked best first, in
    batches, so the ray-cast filter runs only on the few best."""
    order = np.argsort(-gains, kind="stable")
    for a in range(0, len(order), batch):
        ids = order[a : a + batch]
        ok = model.admissible(np.full(len(ids), m), ys[ids], ps[ids])
        if ok.any():
            return int(ids[int(np.argmax(ok))])
    return None


def ascend(model, cams: list[tuple[int, float, float]], rounds: int = 6) -> list[tuple[int, float, float]]:
    """Exact coordinate ascent: each camera in turn takes the best yaw, then the best pitch,
    for the points the other cameras miss, until nothing improves."""
    cams = list(cams)
    for _ in range(rounds):
        improved = False
        for k in range(len(cams)):
            others = np.zeros(len(model.points), bool)
            for i, (m, y, p) in enumerate(cams):
                if i != k:
                    idx = model.los.indices[model.los.indptr[m] : model.los.indptr[m + 1]]
                    others[idx[model.seen(m, y, p)[0]]] = True
            need = (~others).astype(np.float64)
            m, y, p = cams[k]
            idx = model.los.indices[model.los.indptr[m] : model.los.indptr[m + 1]]
            cur = float((model.weights[idx] * need[idx])[model.seen(m, y, p)[0]].sum())
            for over in ("yaw", "pitch"):
                y2, p2, g = _best_1d(model, m, y, p, need, over)
                if g > cur + 1e-9:
                    y, p, cur, improved = y2, p2, g, True
            cams[k] = (m, y, p)
        if not improved:
            break
    return cams


# -- the pose pool (lower bound) and the cells (upper bound) -------------------------------------


def _orientation_matrix(model, m: np.ndarray, y: np.ndarray, p: np.ndarray) -> sp.csc_matrix:
    """(J, K) CSC bool: the points orientation k = (mount m[k], yaw y[k], pitch p[k]) sees."""
    rows, cols = [], []
    order = np.argsort(m, kind="stable")
    bounds = np.searchsorted(m[order], np.arange(model.n_mounts + 1))
    for mount in np.flatnonzero(np.diff(bounds)):
        ids = order[bounds[mount] : bounds[mount + 1]]
        idx = model.los.indices[model.los.indptr[mount] : model.los.indptr[mount + 1]]
        if len(idx) == 0:
            continue
        k, l_ = np.nonzero(model.seen(int(mount), y[ids], p[ids]))
        rows.append(idx[l_])
        cols.append(ids[k])
    r = np.concatenate(rows) if rows else np.zeros(0, np.int64)
    c = np.concatenate(cols) if cols else np.zeros(0, np.int64)
    return sp.csc_matrix((np.ones(len(r), bool), (r, c)), shape=(len(model.points), len(m)))


def _pool_instance(instance, model, orients: list[tuple[int, float, float]]):
    """An instance whose poses are the given (mount, yaw, pitch) orientations, with their
    exact visibility (the settled Result re-checks it with the instance's rule)."""

    m = np.array([o[0] for o in orients], dtype=np.int64)
    y = np.array([o[1] for o in orients], dtype=np.float64)
    p = np.array([o[2] for o in orients], dtype=np.float64)
    view, right, up = model.frames(m, y, p)
    A = _orientation_matrix(model, m, y, p)
    cols_ = {
        "candidate_id": np.arange(len(m)),
        "position_id": m,
        "orientation": np.full(len(m), -1),
        "pos": model.positions[m],
        "view": view,
        "up": up,
        "right": right,
        "normal": model.normals[m],
    }
    poses = poses_table(cols_, A, {"yaw_offset_deg": y, "pitch_deg": p})
    meta = {k: v for k, v in dict(instance.meta).items() if k != "cache_key"}
    meta["name"] = f"{instance.name}/pool"
    sub = Instance(poses, instance.points, A, instance.positions, meta, instance.vehicle, instance.occluders)
    share_rule(sub, instance)
    return sub


def _solve_pool(instance, model, orients, n, start, inner: str, ctx) -> list[tuple[int, float, float]]:

    orients = list(dict.fromkeys(orients))
    m_, y_, p_ = (np.array([o[i] for o in orients]) for i in range(3))
    orients = [o for o, ok in zip(orients, model.admissible(m_, y_, p_), strict=True) if ok]  # the grid's filters
    pool = _pool_instance(instance, model, orients)
    start_ids = tuple(orients.index(s) for s in start if s in orients)
    m = get(inner)
    r = m.run(
        pool,
        MaxCoverage(n=n),
        m.make_options({"start": start_ids} if start_ids else {}),
        dataclasses.replace(ctx, progress=_silent()),
    )
    return [orients[c.pose_id] for c in r.cameras]


def _silent():

    return SolveProgress.silent()


def _mount_best(model, need: np.ndarray, step: float, mounts, deadline=None) -> list[tuple[int, float, float]]:
    """Each mount's best orientation on a grid of ``step`` for the ``need``-weighted points
    (the mounts reached before ``deadline`` passes)."""

    cells = Cells.grid(model, step, step, mounts)
    yc, pc = cells.centre
    out = []
    for m, ids, idx in cells_by_mount(model, cells):
        if deadline is not None and deadline.expired():
            break
        ok = model.valid(np.full(len(ids), m), yc[ids], pc[ids])
        if not ok.any():
            continue
        g = model.seen(int(m), yc[ids][ok], pc[ids][ok]).astype(float) @ (model.weights[idx] * need[idx])
        k = _first_admissible(model, int(m), yc[ids][ok], pc[ids][ok], np.where(g > 0, g, -1.0))
        if k is not None and g[k] > 0:
            out.append((int(m), float(yc[ids][ok][k]), float(pc[ids][ok][k])))
    return out


def _coverage_mask(model, cams) -> np.ndarray:
    seen = np.zeros(len(model.points), bool)
    for m, y, p in cams:
        idx = model.los.indices[model.los.indptr[m] : model.los.indptr[m + 1]]
        seen[idx[model.seen(m, y, p)[0]]] = True
    return seen


def lower_bound(
    instance, model, n: int, start, opts: RefineOptions, ctx, history: list, cut: list
) -> list[tuple[int, float, float]]:
    """The pose pool of the module docstring from a start of n cameras (mount, yaw, pitch):
    at most ``opts.pool_rounds`` rounds (work); the deadline is only the outer cap (a round
    it stops is named in ``cut``)."""
    if ctx.deadline.expired():  # the grid design took the whole limit: it is the design
        cut.append("ascent")
        best = list(start)
    else:
        best = ascend(model, start)
    best_v = model.coverage(best)
    history.append({"t_s": round(ctx.deadline.elapsed(), 2), "lower": best_v, "step": "ascent"})
    pool = list(start) + list(best)
    for _ in range(opts.pool_rounds):
        if ctx.deadline.expired():
            cut.append("pool rounds")
            break
        need = (~_coverage_mask(model, best)).astype(float)
        # every mount's best view of what is missed
        pool += _mount_best(model, need, opts.scan_step, None, ctx.deadline)
        chosen = _solve_pool(instance, model, pool, n, best, opts.inner, ctx)
        cand = ascend(model, chosen)
        v = model.coverage(cand)
        pool += cand
        if v <= best_v + 1e-9:
            break
        best, best_v = cand, v
        history.append({"t_s": round(ctx.deadline.elapsed(), 2), "lower": best_v, "step": "pool"})
    return best


def _centre_candidates(instance, model, cells, n, best, inner, ctx):
    """The best n cameras over the cells' exact centre orientations and the current best
    cameras (a MIP, re-selecting the mounts), polished by exact ascent."""
    yc, pc = cells.centre
    orients = list(dict.fromkeys(best + list(zip(cells.mount.tolist(), yc.tolist(), pc.tolist(), strict=True))))
    chosen = _solve_pool(instance, model, orients, n, best, inner, ctx)
    return ascend(model, chosen)


def cell_matrix_bytes(model, cells, nnz: float | None = None) -> float:
    """About how many bytes the inflated cell matrix of ``cells`` takes while it is built
    (row and column indices, their concatenation and the CSC copy: about 40 per nonzero),
    from a bound on its nonzeros (``nnz``; None: every cell may see every point in its
    mount's line of sight)."""
    if nnz is None:
        nnz = float(np.diff(model.los.indptr)[cells.mount].sum())
    return 40.0 * nnz


def _mount_bounds(mounts: np.ndarray, potential: np.ndarray, lower: float, integral: bool) -> list:
    """Where the uncertainty is: the mounts some cell of which may still beat ``lower``, each
    with the most a design using it can reach (its cells' highest LP potential: the LP bound
    with one of its cells forced in), highest first; every other mount is ruled out."""
    order = np.argsort(-potential, kind="stable")
    m_sorted = mounts[order]
    _, first = np.unique(m_sorted, return_index=True)
    best = order[np.sort(first)]  # each mount's best cell, highest potential first
    beat = lower + 1 - 1e-6 if integral else lower + 1e-9
    out = []
    for c in best[potential[best] >= beat]:
        b = math.floor(potential[c] + 1e-6) if integral else float(potential[c])
        out.append({"mount": int(mounts[c]), "bound": b, "cells": int((mounts == mounts[c]).sum())})
    return out


def bracket(
    instance, model, n: int, best, opts: RefineOptions, ctx, history: list, integral: bool, cut: list, mount_bounds=None
):
    """The upper bound of the module docstring, improving the lower bound on the way:
    every round also solves the MIP over the centres of the most promising cells. Returns
    (best cameras, their weight, the bound, cells left). Rounds end when the gap closes or
    the cells reach ``opts.min_cell`` (work); the deadline only caps them (``cut``).
    ``mount_bounds`` (a list) receives the last round's :func:`_mount_bounds`."""
    mount_bounds = [] if mount_bounds is None else mount_bounds

    lower = model.coverage(best)
    cells = Cells.grid(model, opts.cell, opts.cell)
    bound = math.inf
    spec = MaxCoverage(n=n)
    next_nnz = None
    centre_s = 0.0  # how long the last round's search over the cells' centres took
    while True:
        t_round = time.perf_counter()
        need = cell_matrix_bytes(model, cells, next_nnz)
        if need > memory_budget():  # stop refining, keep the bound proved so far
            _stopped(history, ctx, f"the next round's {len(cells)} cells would need about {human(need)} of memory,")
            return best, lower, bound, len(cells)
        A, ok = cell_matrix(model, cells, inflated=True, deadline=ctx.deadline)
        if A is None:
            cut.append("cell refinement")
            return best, lower, bound, len(cells)
        keep = ok & (np.diff(A.indptr) > 0)
        cells, A = cells.take(np.flatnonzero(keep)), A[:, keep]
        if len(cells) == 0:
            return best, lower, lower, 0
        prices = lp_prices(_cells_problem(model, cells, A), spec, None, ctx.deadline)
        if prices.value is None:
            if ctx.deadline.expired():
                cut.append("cell refinement")
            return best, lower, bound, len(cells)
        bound = min(bound, math.floor(prices.value + 1e-6) if integral else prices.value)
        ctx.progress.update(incumbent=lower, bound=bound, note=f"refine: {len(cells)} cells")
        t_bound = time.perf_counter() - t_round
        # the centres' search (a pool MIP and an ascent that do not stop half-way) starts only
        # when the time left holds what the last one took; the deadline is the user's cap
        left = ctx.deadline.remaining()
        late = ctx.deadline.expired() or (left is not None and left < 1.5 * centre_s)
        if bound - lower <= ctx.gap * max(lower, 1e-9) or late:
            if bound - lower > ctx.gap * max(lower, 1e-9):
                cut.append("cell refinement")
            history.append({"t_s": round(ctx.deadline.elapsed(), 2), "upper": bound, "cells": len(cells)})
            return best, lower, bound, len(cells)
        mount_bounds[:] = _mount_bounds(cells.mount, prices.potential, lower, integral)
        order = np.argsort(-prices.potential, kind="stable")[: opts.centres]
        t_c = time.perf_counter()
        cand = _centre_candidates(instance, model, cells.take(order), n, best, opts.inner, ctx)
        centre_s = time.perf_counter() - t_c
        value = model.coverage(cand)
        if value > lower + 1e-9:
            best, lower = cand, value
        threshold = lower + 1 - 1e-6 if integral else lower + 1e-9
        alive = prices.potential >= threshold
        history.append(_round_line(ctx, bound, lower, cells, alive, t_bound, centre_s))
        if bound - lower <= ctx.gap * max(lower, 1e-9):
            return best, lower, bound, int(alive.sum())
        live = np.flatnonzero(alive)
        cells, seen, potential = cells.take(live), np.diff(A.indptr)[live], prices.potential[live]
        small = np.maximum(*cells.size) <= opts.min_cell + 1e-9
        if small.all():
            return best, lower, bound, len(cells)
        split, next_nnz = _cells_to_split(seen, potential, small, memory_budget() / 40.0)
        if not split.any():  # not even the most promising cell can be split within the memory budget
            _stopped(history, ctx, f"splitting the {len(cells)} cells left would need")
            return best, lower, bound, len(cells)
        cells = Cells.concat([cells.take(np.flatnonzero(~split)), cells.take(np.flatnonzero(split)).split()])


def _round_line(ctx, bound: float, lower: float, cells, alive: np.ndarray, t_bound: float, centre_s: float) -> dict:
    """One refinement round in the history: its bounds, cells (alive ones) and times."""
    return {
        "t_s": round(ctx.deadline.elapsed(), 2),
        "upper": bound,
        "lower": lower,
        "cells": len(cells),
        "alive": int(alive.sum()),
        "max_cell": float(max(cells.size[0].max(), cells.size[1].max())),
        "bound_s": round(t_bound, 2),
        "centres_s": round(centre_s, 2),
    }


def _stopped(history: list, ctx, why: str) -> None:
    """A round that the memory budget stops: its line in the refinement's history (``why``
    runs on into "more than the allowed ...")."""
    limit = f"more than the allowed {human(memory_budget())} (--max-memory)"
    history.append({"t_s": round(ctx.deadline.elapsed(), 2), "stopped": f"{why} {limit}"})


def _cells_problem(model, cells, A) -> Reduced:
    """The max coverage problem over the cells as poses (A: points x cells, each cell's
    inflated view), one cell per mount group."""
    return Reduced(
        A,
        model.weights.copy(),
        np.ones(len(cells)),
        np.arange(len(cells)),
        cells.mount.copy(),
        np.arange(len(model.points)),
        np.zeros(0, np.int64),
        float(model.weights.sum()),
    )


def _cells_to_split(seen: np.ndarray, potential: np.ndarray, small: np.ndarray, nnz_cap: float):
    """Which cells to split in four next (the bound is loosest where a cell's LP potential is
    highest: those first), so that the next cell matrix stays within ``nnz_cap`` nonzeros; a
    quarter sees at most what its cell sees, so a split cell costs at most 4 x ``seen``. Cells
    left whole keep their (valid, looser) relaxation. Returns (C,) bool and the next matrix's
    bound on its nonzeros."""
    order = np.argsort(-potential, kind="stable")
    order = order[~small[order]]
    base = float(seen.sum())  # every cell whole
    extra = np.cumsum(3.0 * seen[order].astype(np.float64))
    k = int(np.searchsorted(extra, nnz_cap - base, side="right"))
    split = np.zeros(len(seen), bool)
    split[order[:k]] = True
    return split, base + (float(extra[k - 1]) if k else 0.0)


def _bound_note(lower: float, ub: float, history: list, opts: RefineOptions, gap: float) -> str:
    """Which part of an uncertified bracket is loose and how to tighten it ("" when the
    bounds meet within ``gap``)."""
    if math.isfinite(ub) and ub - lower <= gap * max(lower, 1e-9):
        return ""
    stopped = "".join(f"cell refinement stopped: {h['stopped']}; " for h in history if "stopped" in h)
    return stopped + _loose_part(ub, history, opts)


def _loose_part(ub: float, history: list, opts: RefineOptions) -> str:
    rounds = [h for h in history if "max_cell" in h]
    if not math.isfinite(ub) or not rounds:
        return (
            "no round of the cells finished: the bound is the weight some orientation could see; give more "
            f"time, or start from coarser cells (-o cell=, now {opts.cell:g} deg)"
        )
    widest = rounds[-1]["max_cell"]
    if widest > opts.min_cell + 1e-9:
        return (
            f"the bound is loose in the orientation cells: the widest still spans {widest:g} deg and each cell's "
            f"inflated view overstates what it sees; more time splits them (down to -o min_cell={opts.min_cell:g}); "
            f"the lower bound is the pose pool's (more -o pool_rounds=, a finer -o scan_step= find better cameras)"
        )
    return (
        f"the cells are at -o min_cell={opts.min_cell:g} deg: what is left is the LP relaxation of choosing the "
        "mounts; a smaller -o min_cell= or more time for the MIP over the cells tightens it"
    )


def _outside(model, best) -> list[str]:
    """What is wrong with continuous cameras (mount, yaw, pitch): outside the mount's box,
    or failing the grid's pose filters."""
    return [
        f"camera at mount {m}: yaw {y:.3f}, pitch {p:.3f} outside its mount's box"
        if not model.valid(np.array([m]), np.array([y]), np.array([p]))[0]
        else f"camera at mount {m}: yaw {y:.3f}, pitch {p:.3f} fails the grid's filters {model.filters()}"
        for m, y, p in best
        if not model.admissible(np.array([m]), np.array([y]), np.array([p]))[0]
    ]


def _open_note(open_mounts: list, lower: float, n_mounts: int) -> str:
    """Where the uncertainty is, for the user: the mounts a better design would need a camera at."""
    if not open_mounts:
        return ""
    shown = ", ".join(f"mount {b['mount']} <= {b['bound']:g}" for b in open_mounts[:5])
    more = f" and {len(open_mounts) - 5} more" if len(open_mounts) > 5 else ""
    return (
        f"; a better design than {lower:g} needs a camera at one of {len(open_mounts)} of the {n_mounts} "
        f"mounts (the others are ruled out): {shown}{more}"
    )


def run_refine(instance, spec: Model, opts: RefineOptions, ctx: Context) -> Result:

    t = time.perf_counter()
    model = continuous_model(instance)
    t_model = time.perf_counter() - t
    inner = get(opts.inner)
    discrete = inner.run(
        instance,
        MaxCoverage(n=spec.n),
        inner.make_options(),
        dataclasses.replace(ctx, progress=_silent()),
    )
    cut: list = ["discrete optimum"] if discrete.status == Status.TIME_LIMIT else []
    start = []
    for c in discrete.cameras:
        r = instance.pose(c.pose_id)
        start.append((int(r["position_id"]), float(r["yaw_offset_deg"]), float(r["pitch_deg"])))
    history: list = [{"t_s": round(ctx.deadline.elapsed(), 2), "lower": discrete.objective, "step": "discrete optimum"}]
    best = lower_bound(instance, model, spec.n, start, opts, ctx, history, cut)
    integral = bool(np.all(model.weights == np.round(model.weights)))
    mount_bounds: list = []
    best, lower, ub, cells_left = bracket(
        instance, model, spec.n, best, opts, ctx, history, integral, cut, mount_bounds
    )
    if ctx.deadline.expired() and not cut:
        cut.append("refine (the deadline passed inside a MIP of the pool or the cell centres)")
    cams = [model.camera_of(m, y, p) for m, y, p in best]
    problems = _outside(model, best)
    cspec = dataclasses.replace(spec, continuous=True)
    note = _bound_note(lower, ub, history, opts, ctx.gap)
    beat = lower + 1 - 1e-6 if integral else lower + 1e-9
    open_mounts = [b for b in mount_bounds if b["bound"] >= beat] if note else []
    note += _open_note(open_mounts, lower, model.n_mounts)

    def settled(cams, problems):
        return settle(
            instance,
            cspec,
            method="refine",
            cameras=cams,
            status=Status.FEASIBLE if cams else Status.TIME_LIMIT,
            solved=bool(cams),  # none when the limit ran out before the grid design
            bounds={"inflated-FoV relaxation": ub if math.isfinite(ub) else None},
            gap=ctx.gap,
            started=ctx.deadline.start,
            seed=ctx.seed,
            params={"n": spec.n, **dataclasses.asdict(opts), "time_limit": ctx.deadline.user_limit},
            extra={
                "discrete_optimum": discrete.objective,
                "discrete_status": discrete.status.value,
                "discrete_bound": discrete.bound,
                "model_coverage": lower,
                "filters": model.filters(),  # the grid's pose filters, obeyed by every continuous camera
                **({"mount_bounds": open_mounts} if open_mounts else {}),
                "history": history,
                "cells_left": cells_left,
                **({"bound_note": note} if note else {}),
                "time_model_s": round(t_model, 3),
            },
            problems=problems,
            cut=cut or ([] if cams else ["discrete optimum"]),
            termination=None if cams else "time-limit",
        )

    result = settled(cams, problems)
    if (
        discrete.objective is not None
        and discrete.cameras
        and result.objective is not None
        and result.objective < discrete.objective - 1e-9
    ):  # a continuous result is never below the grid design it started from (a valid continuous design too)
        grid = settled(list(discrete.cameras), [])
        return grid.with_(
            extra={
                **grid.extra,
                "continuous_design_objective": result.objective,
                "reported": "the grid design: the continuous search ended below it under the instance's rule",
            }
        )
    return result


@method
class Refine(MethodBase):
    """certified continuous orientation: pose pool with exact ascent (lower), inflated-FoV cells (upper)"""

    name, family, models, options = (
        "refine",
        "continuous",
        (ModelKind.MAX_COVERAGE_CONTINUOUS, ModelKind.MAX_COVERAGE),
        RefineOptions,
    )

    details = RefineDetails

    def run(self, instance, spec, options, ctx):
        return run_refine(instance, spec, options, ctx)
