"""The continuous-orientation MINLP (Pyomo): choose n mounts and each chosen camera's yaw and
pitch to maximize the weight of the points seen.

    max  sum_j w_j c_j
    s.t. c_j <= sum_{m: j in sight of m} z_mj                 every point j
         z_mj <= x_m                                         every line-of-sight pair
         u_mj - t_r w_mj <= (1 + t_r)(1 - z_mj)              the four faces of the pinhole view, for the
        -u_mj - t_l w_mj <= (1 + t_l)(1 - z_mj)              unit direction d_mj from mount m to point j:
         v_mj - t_u w_mj <= (1 + t_u)(1 - z_mj)              u = d . right, v = d . up, w = d . view
        -v_mj - t_d w_mj <= (1 + t_d)(1 - z_mj)              (they imply w >= 0)
         view_m . normal_m >= cos(max_view_to_normal) - 2 (1 - x_m)
         sum_m x_m = n,  x, z binary,  0 <= c <= 1
         psi_m in [-yaw_range, yaw_range], theta_m in [pitch_min, pitch_max]   (radians)

with view = (cos t cos f, cos t sin f, -sin t), right = (sin f, -cos f, 0), up = (cos f sin t,
sin f sin t, cos t), f = heading_m + psi_m, t = theta_m (roll level). Valid cuts: the capacity
of a mount, sum_j w_j z_mj <= U_m x_m with U_m its best single-camera weight under the
inflated cells of :mod:`cpo.generators.continuous` (an upper bound on any orientation's),
and conflicts z_mj + z_mk <= 1 for points further apart, seen from m, than the view's
diagonal. ``margin`` shrinks every tangent (the model then is a restriction, whose bound is
no bound on the continuous optimum); with margin 0 its bound is one.
"""

from __future__ import annotations

import math

import numpy as np

from cpo.core.errors import InputError
from cpo.generators.continuous import Cells, cell_matrix

MAX_PAIRS = 5_000
MAX_CONFLICTS = 50_000


def pairs_of(model, mounts=None, points=None):
    """The (mount, point) line-of-sight pairs of a sub-model: arrays (m, j)."""
    los = model.los.tocoo()
    keep = np.ones(los.nnz, bool)
    if mounts is not None:
        keep &= np.isin(los.row, mounts)
    if points is not None:
        keep &= np.isin(los.col, points)
    return los.row[keep].astype(np.int64), los.col[keep].astype(np.int64)


def capacities(model, mounts, points, cell: float = 5.0) -> dict[int, float]:
    """U_m: an upper bound on the weight (of ``points``) any orientation at mount m sees."""

    cells = Cells.grid(model, cell, cell, mounts)
    A, ok = cell_matrix(model, cells, inflated=True)
    w = np.zeros(len(model.points))
    w[points] = model.weights[points]
    value = (A.T.astype(np.float64) @ w) * ok
    out: dict[int, float] = {}
    for m in mounts:
        sel = cells.mount == m
        out[int(m)] = float(value[sel].max()) if sel.any() else 0.0
    return out


def build(model, n: int, mounts=None, points=None, margin: float = 0.0, cuts: bool = True, max_pairs: int = MAX_PAIRS):
    """The Pyomo model of the module docstring on a continuous model (restricted to some
    mounts and points, e.g. a toy cut from an instance). Refuses more than ``max_pairs``
    line-of-sight pairs."""
    import pyomo.environ as pyo

    if model.camera.model != "pinhole":
        raise InputError("the MINLP models the pinhole camera only")
    mm, jj = pairs_of(model, mounts, points)
    if len(mm) > max_pairs:
        raise InputError(
            f"the MINLP would have {len(mm)} line-of-sight pairs (binary z), more than {max_pairs}: it is the "
            "reference model for small cases; use the refine method (certified bounds at scale) or a smaller cut"
        )
    M = sorted(set(mm.tolist()))
    if len(M) < n:
        raise InputError(f"only {len(M)} mounts see any point, fewer than n = {n}")
    J = sorted(set(jj.tolist()))
    tl, tr, td, tu = (t - margin for t in model.camera.tangent_bounds())
    rel = model.points[jj] - model.positions[mm]
    d = rel / np.linalg.norm(rel, axis=1, keepdims=True)
    P = list(range(len(mm)))
    m = pyo.ConcreteModel(name="max-coverage-continuous")  # the model of cpo.MaxCoverage(continuous=True)
    m.M = pyo.Set(initialize=M)
    m.J = pyo.Set(initialize=J)
    m.P = pyo.Set(initialize=P)
    m.x = pyo.Var(m.M, domain=pyo.Binary)
    m.z = pyo.Var(m.P, domain=pyo.Binary)
    m.c = pyo.Var(m.J, bounds=(0, 1))
    yr = math.radians(model.yaw_range)
    m.psi = pyo.Var(m.M, bounds=(-yr, yr), initialize=0.0)
    m.theta = pyo.Var(
        m.M,
        bounds=(math.radians(model.pitch_min), math.radians(model.pitch_max)),
        initialize=math.radians((model.pitch_min + model.pitch_max) / 2),
    )
    view, right, up = _frames(pyo, m, {k: float(model.headings[k]) for k in M})
    by_point: dict[int, list[int]] = {}
    for p_, j in enumerate(jj.tolist()):
        by_point.setdefault(j, []).append(p_)
    m.cover = pyo.Constraint(m.J, rule=lambda b, j: b.c[j] <= sum(b.z[p_] for p_ in by_point[j]))
    m.link = pyo.Constraint(m.P, rule=lambda b, p_: b.z[p_] <= b.x[int(mm[p_])])

    def face(sign_u, axis, t):
        def rule(b, p_):
            k = int(mm[p_])
            dv = tuple(float(x) for x in d[p_])
            w = _dot(dv, view(k))
            a = _dot(dv, right(k) if axis == "u" else up(k))
            return sign_u * a - t * w <= (1 + t) * (1 - b.z[p_])

        return rule

    m.face_right = pyo.Constraint(m.P, rule=face(1, "u", tr))
    m.face_left = pyo.Constraint(m.P, rule=face(-1, "u", tl))
    m.face_up = pyo.Constraint(m.P, rule=face(1, "v", tu))
    m.face_down = pyo.Constraint(m.P, rule=face(-1, "v", td))
    cos_max = math.cos(math.radians(model.max_view_to_normal))
    m.into_mount = pyo.Constraint(
        m.M, rule=lambda b, k: _dot(view(k), tuple(float(x) for x in model.normals[k])) >= cos_max - 2 * (1 - b.x[k])
    )
    m.cardinality = pyo.Constraint(expr=sum(m.x[k] for k in m.M) == n)
    if cuts:
        _add_cuts(pyo, m, model, M, J, mm, jj, d, (tl, tr, td, tu))
    m.objective = pyo.Objective(expr=sum(float(model.weights[j]) * m.c[j] for j in m.J), sense=pyo.maximize)
    m._pairs = (mm, jj)
    return m


def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _frames(pyo, m, head: dict):
    """view(k), right(k), up(k): the camera frame of mount k as Pyomo expressions of its
    yaw offset psi and pitch theta (heading ``head[k]``)."""

    def view(k):
        f = head[k] + m.psi[k]
        return (pyo.cos(m.theta[k]) * pyo.cos(f), pyo.cos(m.theta[k]) * pyo.sin(f), -pyo.sin(m.theta[k]))

    def right(k):
        f = head[k] + m.psi[k]
        return (pyo.sin(f), -pyo.cos(f), 0.0)

    def up(k):
        f = head[k] + m.psi[k]
        return (pyo.cos(f) * pyo.sin(m.theta[k]), pyo.sin(f) * pyo.sin(m.theta[k]), pyo.cos(m.theta[k]))

    return view, right, up


def _add_cuts(pyo, m, model, M, J, mm, jj, d, tangents) -> None:
    """The valid inequalities: a mount sees at most its capacity of weight, and two points
    farther apart than the image diagonal are never seen by one camera."""
    tl, tr, td, tu = tangents
    cap = capacities(model, M, J)
    wj = {j: float(model.weights[j]) for j in J}
    by_mount: dict[int, list[int]] = {}
    for p_, k in enumerate(mm.tolist()):
        by_mount.setdefault(k, []).append(p_)
    m.capacity = pyo.Constraint(
        m.M, rule=lambda b, k: sum(wj[int(jj[p_])] * b.z[p_] for p_ in by_mount[k]) <= cap[k] * b.x[k]
    )
    diag = 2.0 * math.atan(math.hypot(max(tl, tr), max(td, tu)))
    conflicts = []
    for ps in by_mount.values():
        dk = d[ps]
        ang = np.arccos(np.clip(dk @ dk.T, -1, 1))
        a, b_ = np.nonzero(np.triu(ang > diag + 1e-9, 1))
        conflicts += [(ps[i], ps[q]) for i, q in zip(a.tolist(), b_.tolist(), strict=True)]
        if len(conflicts) > MAX_CONFLICTS:
            conflicts = []  # too many to help: the capacity cuts stay
            break
    m.C = pyo.Set(initialize=list(range(len(conflicts))))
    m.conflict = pyo.Constraint(m.C, rule=lambda b, i: b.z[conflicts[i][0]] + b.z[conflicts[i][1]] <= 1)


def write_nl(m, path) -> None:
    """Write the model as an AMPL .nl file (with symbolic names beside it)."""
    m.write(str(path), format="nl", io_options={"symbolic_solver_labels": True})


def solution(m) -> list[tuple[int, float, float]]:
    """(mount, yaw offset, pitch) in degrees of the chosen cameras of a solved model."""
    import pyomo.environ as pyo

    out = []
    for k in m.M:
        if (pyo.value(m.x[k], exception=False) or 0) > 0.5:
            out.append((int(k), math.degrees(pyo.value(m.psi[k])), math.degrees(pyo.value(m.theta[k]))))
    return out
