"""The multiresolution meta-solver (the thesis's MR) around any inner method, under two rule
sets.

While the working set of candidate positions has more than ``l`` members: cluster it into
K clusters (the thesis-cpo variant of :mod:`cpo.generators.supervoxels`), optimize n cameras
over one representative camera set per cluster, and keep the member positions of the
clusters the solution uses as the next working set. Then optimize once over the raw
positions left. The best level wins.

``rules="cpo"`` (the default) represents a cluster by its member position closest to the
cluster's centre (position and normal), with that position's own candidate poses: every
camera is a pose of the instance, so every result is realizable and its coverage is the
instance's. It sweeps K over 0.6-1.4 x the thesis's K and the clustering weight over
m = 2 (the paper) and 1 (the code), lets each level keep the best cameras so far
(``carry``), and stops an exact inner method at a 1 % gap per level.

``rules="thesis"`` is the thesis's method as it ran: the thesis's K and l, m = 1, no carry,
a 6 % gap per level, and cluster-centre cameras built as the thesis built them (the mean
position, between voxel centres, and the mean, un-normalized normal, whose length widens
the pyramid). Those cameras are not poses of the instance and not realizable as such; the
Result carries their geometry, and their coverage is recomputed from it with the
instance's rule. (The original indexed member voxels against the full set from the second
level on, a bug only its K-sweep routine had fixed; both rule sets use the intended rule.)
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass

import numpy as np

from cpo.core.camera import Camera
from cpo.core.errors import InputError
from cpo.core.instance import Instance
from cpo.core.progress import SolveProgress
from cpo.core.timing import StepTimer
from cpo.generators.orientations import orientation_set
from cpo.generators.rules import rule_of
from cpo.generators.supervoxels import supervoxels
from cpo.generators.thesis import PyramidModel, assemble_instance, build_pyramid_instance
from cpo.models.problem import Model, ModelKind

from .bounds import heuristic_bounds
from .details import MultiresDetails
from .options import Context
from .registry import Method, MethodBase, get, method
from .result import Result, Status
from .settle import settle

RULES = ("cpo", "thesis")
THESIS_K = {"bulldozer": 95, "jcb": 95, "mining-truck": 110, "tractor-scraper": 110}


@dataclass(frozen=True)
class MultiresOptions:
    """inner: the method of every level (any exact or heuristic method); rules: "cpo" or
    "thesis" (see the module docstring; the thesis preset also sets the defaults below);
    k: clusters per level, several for a sweep (default cpo: 0.6-1.4 x the thesis's K;
    thesis: the thesis's K); l: stop clustering at this many positions (default 200, 50 for
    simulated vehicles); m: clustering spatial weights to sweep (default cpo: 2 and 1;
    thesis: 1); carry: each level may keep the best cameras so far (default cpo: yes;
    thesis: no); gap: relative gap of an exact inner method on each level (default cpo:
    0.01; thesis: 0.06); neighbours: each chosen cluster also passes on its nearest
    clusters; max_levels: most cluster levels."""

    inner: str = "highs"
    rules: str = "cpo"
    k: tuple[int, ...] | None = None
    l: int | None = None
    m: tuple[float, ...] | None = None
    carry: bool | None = None
    gap: float | None = None
    neighbours: int = 0
    max_levels: int = 20

    def __post_init__(self):
        if self.rules not in RULES:
            raise InputError(f"multires rules must be one of {', '.join(RULES)}, got {self.rules!r}")
        if self.k is not None and (not self.k or min(self.k) < 1):
            raise InputError(f"multires k: expected positive cluster counts, got {self.k}")
        if self.l is not None and self.l < 1:
            raise InputError(f"multires l must be >= 1, got {self.l}")
        if self.gap is not None and not 0 <= self.gap < 1:
            raise InputError(f"multires gap must be in [0, 1), got {self.gap}")
        if isinstance(self.max_levels, bool) or not isinstance(self.max_levels, int) or not 1 <= self.max_levels <= 100:
            raise InputError(
                f"multires max_levels: expected a whole number of levels from 1 to 100, got {self.max_levels!r}"
            )

    def resolved(self, instance) -> MultiresOptions:
        """These options with every default filled in for ``instance``."""
        k0, l0 = default_k_l(instance)
        thesis = self.rules == "thesis"
        return dataclasses.replace(
            self,
            k=self.k or ((k0,) if thesis else tuple(k_sweep(instance))),
            l=self.l or l0,
            m=self.m or ((1.0,) if thesis else (2.0, 1.0)),
            carry=(not thesis) if self.carry is None else self.carry,
            gap=(0.06 if thesis else 0.01) if self.gap is None else self.gap,
        )


def default_k_l(instance) -> tuple[int, int]:
    """The thesis's K and l: l = 200 (real) / 50 (simulated); K = 95 (bulldozer, JCB), 110
    (mining truck, tractor scraper), 30 (car, van, truck) and 50 (bus); 95 otherwise."""
    meta = instance.meta
    if meta.get("variant") == "simulated":
        shape = meta.get("params", {}).get("shape", "car")
        return (50 if shape == "bus" else 30), 50
    entry = str(meta.get("catalog_entry") or meta.get("name") or "")
    for v, k in THESIS_K.items():
        if entry.startswith(v):
            return k, 200
    return 95, 200


def k_sweep(instance, factors=(0.6, 0.8, 1.0, 1.2, 1.4)) -> list[int]:
    """The K values of a sweep around the thesis's K for this instance."""
    k0, _ = default_k_l(instance)
    return sorted({max(5, round(k0 * f)) for f in factors})


@dataclass
class _Level:
    """One optimized level: its tag, candidate cameras (instance poses or cluster-centre
    cameras), the inner Result and the chosen cameras mapped to the instance."""

    tag: str
    cameras: tuple[Camera, ...]
    objective: float | None
    row: dict


class _Run:
    """One multiresolution run (one K and m) on an instance."""

    def __init__(self, instance, spec: Model, inner: Method, opts: MultiresOptions, k: int, m: float, ctx):
        self.instance, self.spec, self.inner, self.opts, self.k, self.m, self.ctx = (
            instance,
            spec,
            inner,
            opts,
            k,
            m,
            ctx,
        )
        # an exact inner method fixes by LP only above 100,000 nonzeros, as the levels' rules were tuned
        fields = {f.name for f in dataclasses.fields(inner.options)}
        self._inner_values = {"fixing": "large"} if "fixing" in fields else {}
        pos = instance.positions
        for c in ("x", "y", "z", "nx", "ny", "nz"):
            if c not in pos.column_names:
                raise InputError(f"multires needs candidate positions with normals; {instance.name!r} has none")
        self.xyz = np.stack([pos.column(c).to_numpy() for c in ("x", "y", "z")], axis=1).astype(np.float64)
        self.nrm = np.stack([pos.column(c).to_numpy() for c in ("nx", "ny", "nz")], axis=1).astype(np.float64)
        self.pose_pos = instance.position_of_pose
        self.best: _Level | None = None
        self.trace: list[dict] = []
        self.cut = False  # whether the whole call's deadline stopped a level

    # -- candidates of a level ----------------------------------------------------------
    def _poses_at(self, positions: np.ndarray) -> np.ndarray:
        return np.flatnonzero(np.isin(self.pose_pos, positions))

    def _representatives(self, working: np.ndarray, clus) -> np.ndarray:
        """Per cluster, the member position closest to its centre in the clustering distance."""
        S = max((len(working) // max(clus.n_clusters, 1)) ** (1.0 / 3.0), 1e-9)
        d = ((self.m / S) ** 2) * np.sum((self.xyz[working] - clus.centres[clus.labels]) ** 2, axis=1)
        d += np.sum((self.nrm[working] - clus.normals[clus.labels]) ** 2, axis=1)
        order = np.lexsort((d, clus.labels))
        first = np.unique(clus.labels[order], return_index=True)[1]
        return working[order[first]]

    def _centre_cameras(self, clus, tag: str):
        """The thesis's cluster-centre candidate poses as a level instance, and their cameras."""

        rule = rule_of(self.instance)
        model = PyramidModel(
            clus.centres,
            clus.normals,
            orientation_set(rule.orientations),
            rule.occluders,
            rule.points,
            rule.frustum,
            rule.self_limit if rule.self_limit is not None else 1 << 62,
            rule.cov_min,
            rule.tol,
        )
        vis, cols = build_pyramid_instance(model, description=f"visibility ({tag})")
        sub = assemble_instance("mr-level", {}, {}, model, vis, cols, {}, StepTimer())
        sub = sub.with_meta(name=f"{self.instance.name}/{tag}", rule=model.rule_meta())
        cams = tuple(
            dataclasses.replace(c, pose_id=None, position_id=None, source=f"mr {tag} cluster centre {c.position_id}")
            for c in sub.cameras(range(sub.n_poses))
        )
        return sub, cams, sub.position_of_pose

    # -- one level ----------------------------------------------------------------------
    def level(self, tag: str, pose_ids=None, centres=None) -> tuple[_Level | None, np.ndarray]:
        """Optimize over the instance poses ``pose_ids`` or over the cluster-centre cameras
        of ``centres``, plus the best cameras so far when carrying; returns the level and
        the cluster / position index of each chosen own candidate."""
        t = time.perf_counter()
        if centres is not None:
            sub, own_cams, own_group = self._centre_cameras(centres, tag)
        else:
            ids = np.asarray(pose_ids, dtype=np.int64)
            sub, _ = self.instance.restrict(ids)
            own_cams = self.instance.cameras(ids)
            own_group = self.pose_pos[ids]
        own = sub.n_poses
        cams = list(own_cams)
        if self.opts.carry and self.best is not None:
            carried = [c for c in self.best.cameras if c not in set(own_cams)]
            if carried:
                sub = _with_cameras(sub, carried)
                cams += carried
        t_build = time.perf_counter() - t
        row = {
            "level": tag,
            "candidates": int(sub.n_poses),
            "own_candidates": int(own),
            "time_build_s": round(t_build, 4),
        }
        if sub.n_poses == 0 or self.ctx.deadline.expired():
            row["status"] = "no candidate pose" if sub.n_poses == 0 else "time limit"
            self.cut = self.cut or sub.n_poses > 0
            self.trace.append(row)
            return None, np.zeros(0, np.int64)
        n_groups = len(np.unique(sub.position_of_pose))
        spec = dataclasses.replace(self.spec, exact_n=min(n_groups, sub.n_poses) >= self.spec.n)

        ctx = dataclasses.replace(
            self.ctx, gap=self.opts.gap, deadline=self.ctx.deadline.sub(None), progress=SolveProgress.silent()
        )
        r = self.inner.run(sub, spec, self.inner.make_options(self._inner_values), ctx)
        self.cut = self.cut or r.status == Status.TIME_LIMIT or bool(r.extra.get("time_limit_cut"))
        chosen = [cams[c.pose_id] for c in r.cameras]
        lvl = _Level(tag, tuple(chosen), r.objective, row)
        row.update(
            time_solve_s=round(r.time_s, 4),
            objective=r.objective,
            status=r.status.value,
            coverage_pct=round(r.coverage_pct, 4),
        )
        self.trace.append(row)
        if r.has_solution and (self.best is None or (r.objective or 0) > (self.best.objective or 0)):
            self.best = lvl
            self.ctx.progress.update(incumbent=r.objective, note=f"multires K={self.k} m={self.m} {tag}")
        own_chosen = [c.pose_id for c in r.cameras if c.pose_id < own]
        return lvl, np.unique(np.asarray(own_group)[own_chosen]) if own_chosen else np.zeros(0, np.int64)

    def run(self) -> None:

        thesis = self.opts.rules == "thesis"
        has_pose = np.zeros(len(self.xyz), bool)
        has_pose[np.unique(self.pose_pos)] = True
        working = np.arange(len(self.xyz)) if thesis else np.flatnonzero(has_pose)
        for depth in range(1, self.opts.max_levels + 1):
            if len(working) <= self.opts.l:
                break
            if self.ctx.deadline.expired():
                self.cut = True
                break
            tag = f"level-{depth}"
            t = time.perf_counter()
            clus = supervoxels(self.xyz[working], normals=self.nrm[working], k=self.k, variant="thesis-cpo", m=self.m)
            t_clus = time.perf_counter() - t
            if thesis:
                lvl, groups = self.level(tag, centres=clus)
            else:
                reps = self._representatives(working, clus)
                lvl, chosen_pos = self.level(tag, pose_ids=self._poses_at(reps))
                rep_cluster = {
                    int(p): c for c, p in zip(clus.labels[np.searchsorted(working, reps)], reps, strict=True)
                }
                groups = np.array([rep_cluster[int(p)] for p in chosen_pos], dtype=np.int64)
            self.trace[-1].update(
                working_set=len(working), clusters=int(clus.n_clusters), time_clustering_s=round(t_clus, 4)
            )
            if lvl is None or len(groups) == 0:
                break
            if self.opts.neighbours > 0 and clus.n_clusters > 1:
                from scipy.spatial import cKDTree

                _, near = cKDTree(clus.centres).query(
                    clus.centres[groups], k=min(self.opts.neighbours + 1, clus.n_clusters)
                )
                groups = np.unique(np.concatenate([groups, np.asarray(near).ravel()]))
            nxt = working[np.isin(clus.labels, groups)]
            if len(nxt) >= len(working) or len(nxt) == 0:
                break
            working = nxt
        if self.ctx.deadline.expired() and self.best is not None:
            self.cut = True
        else:
            self.level("raw", pose_ids=self._poses_at(working[has_pose[working]]))
            self.trace[-1]["working_set"] = len(working)


def _with_cameras(sub, cameras):
    """``sub`` plus one pose per camera (each at a position of its own), seeing what the
    camera sees under the instance's rule."""
    import pyarrow as pa
    import scipy.sparse as sp

    ev = rule_of(sub).evaluate(cameras)
    base = int(sub.position_of_pose.max()) + 1 if sub.n_poses else 0
    rows = {c: [] for c in sub.poses.column_names}
    for i, cam in enumerate(cameras):
        vals = {
            "pose_id": sub.n_poses + i,
            "position_id": base + i,
            "orientation": -1,
            "x": cam.position[0],
            "y": cam.position[1],
            "z": cam.position[2],
            "dx": cam.view[0],
            "dy": cam.view[1],
            "dz": cam.view[2],
            "ux": (cam.up or (np.nan,) * 3)[0],
            "uy": (cam.up or (np.nan,) * 3)[1],
            "uz": (cam.up or (np.nan,) * 3)[2],
            "n_points": int(ev.seen[:, i].nnz),
        }
        if cam.right is not None:
            vals |= {"rx": cam.right[0], "ry": cam.right[1], "rz": cam.right[2]}
        for key in ("yaw_deg", "pitch_deg", "yaw_offset_deg"):  # a physical camera's angles go with it
            if getattr(cam, key) is not None:
                vals[key] = getattr(cam, key)
        for c in rows:
            rows[c].append(vals.get(c, None))
    extra = pa.table({c: pa.array(v, type=sub.poses.schema.field(c).type) for c, v in rows.items()})
    poses = pa.concat_tables([sub.poses, extra])
    vis = sp.hstack([sub.visibility, ev.seen], format="csc")
    return Instance(poses, sub.points, vis, sub.positions, sub.meta, sub.vehicle, sub.occluders)


def _checked(instance, spec: Model, opts: MultiresOptions) -> tuple[MultiresOptions, Method]:
    """The options resolved for ``instance`` and the inner method, or a clear refusal."""
    opts = opts.resolved(instance)
    inner = get(opts.inner)
    if inner.family not in ("exact", "heuristic") or ModelKind.MAX_COVERAGE not in inner.models:
        raise InputError(
            f"multires: the inner method must be an exact or heuristic max-coverage method, got {inner.name}"
        )
    if opts.rules == "thesis" and instance.meta.get("rule", {}).get("kind") != "thesis-pyramid":
        raise InputError(
            "multires rules=thesis builds the thesis's cluster-centre pyramids: it needs a thesis-profile "
            f"instance; {instance.name!r} is {instance.meta.get('profile')}"
        )
    if min(opts.k) < spec.n:
        raise InputError(f"K = {min(opts.k)} clusters cannot hold n = {spec.n} cameras")
    return opts, inner


def _sweep(instance, spec: Model, inner: Method, opts: MultiresOptions, ctx: Context):
    """Every (K, m) run in turn under the deadline: (the best run or None, the sweep's
    records, the phases the time limit cut)."""
    runs = [(k, m) for k in opts.k for m in opts.m]
    best, sweep, cut = None, [], []
    for k, m in runs:
        if best is not None and ctx.deadline.expired():
            cut.append(f"sweep: {len(runs) - len(sweep)} of {len(runs)} (K, m) runs not made")
            break
        t = time.perf_counter()
        r = _Run(instance, spec, inner, opts, k, m, ctx)
        r.run()
        if r.cut:
            cut.append(f"levels of K={k}, m={m}")
        sweep.append(
            {
                "K": k,
                "m": m,
                "objective": r.best.objective if r.best else None,
                "best_level": r.best.tag if r.best else None,
                "time_s": round(time.perf_counter() - t, 4),
            }
        )
        if r.best is not None and (best is None or (r.best.objective or 0) > (best.best.objective or 0)):
            best = r
    return best, sweep, cut


def run_multires(instance, spec: Model, opts: MultiresOptions, ctx: Context) -> Result:
    """The multiresolution method: the (K, m) of the sweep run in turn under the whole call's
    deadline (an outer cap: when it stops the sweep, the Result says so); the best
    run's best level wins. extra["levels"] holds its per-level trace, extra["sweep"] every
    run's coverage and time."""

    opts, inner = _checked(instance, spec, opts)
    best, sweep, cut = _sweep(instance, spec, inner, opts, ctx)
    rule_spec = dataclasses.replace(spec, one_per_position=inner.one_per_position)
    if best is None or best.best is None:
        if not (cut or ctx.deadline.expired()):
            raise InputError("no level of the multiresolution method produced a camera placement")
        return settle(  # the time limit stopped every level before it had a placement
            instance,
            rule_spec,
            method="multires",
            cameras=(),
            status=Status.TIME_LIMIT,
            solved=False,
            started=ctx.deadline.start,
            seed=ctx.seed,
            params={"n": spec.n, "inner": inner.name, "time_limit": ctx.deadline.user_limit},
            extra={"sweep": sweep},
            cut=cut or ["levels"],
        )
    bounds = heuristic_bounds(instance, rule_spec, ctx.deadline)
    if bounds.pop("time_limit_cut", False):
        cut.append("bound")
    params = {
        "n": spec.n,
        "inner": inner.name,
        "rules": opts.rules,
        "K": list(opts.k),
        "l": opts.l,
        "m": list(opts.m),
        "carry": opts.carry,
        "gap": opts.gap,
        "neighbours": opts.neighbours,
        "time_limit": ctx.deadline.user_limit,
        "one_per_position": inner.one_per_position,
    }
    extra = {
        "levels": best.trace,
        "best_level": best.best.tag,
        "best_K": best.k,
        "best_m": best.m,
        "sweep": sweep,
        "realizable": all(c.pose_id is not None for c in best.best.cameras),
    }
    return settle(
        instance,
        rule_spec,
        method="multires",
        cameras=best.best.cameras,
        status=Status.FEASIBLE,
        bounds=bounds,
        claimed_objective=best.best.objective,
        gap=ctx.gap,
        started=ctx.deadline.start,
        seed=ctx.seed,
        params=params,
        extra=extra,
        cut=cut,
    )


@method
class Multires(MethodBase):
    """the thesis's multiresolution method around an inner method (rules: cpo or thesis)"""

    name, family, models, options = "multires", "meta", (ModelKind.MAX_COVERAGE,), MultiresOptions
    details = MultiresDetails

    def run(self, instance, spec, options, ctx):
        return run_multires(instance, spec, options, ctx)
