"""Pictures of results (matplotlib): a top view and a 3-D view of a design, two designs side
by side, and the coverage / camera-count front.

Top view: the vehicle's surface (a scene: what stands inside its area of interest) seen
from above, the control points coloured by the number of cameras that see them (0 grey, 1
green, 2 or more blue; evaluated from the cameras' own geometry with the instance's rule),
each camera's position, its field of view on the ground (the view's boundary rays cut by
the ground or the camera's range), and the coverage, instance, profile and method in the
title. 3-D view: the surface, the points and the cameras with their viewing directions.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

from cpo.core.atomic import atomic_write_bytes
from cpo.core.quality import quality_label
from cpo.generators.rules import rule_of

from .scene import camera_frame

GREY, GREEN, BLUE = "#a8a8a8", "#1a9e3a", "#1f5fd1"
CAMERA = "#d62728"
MAX_FACES = 20_000


def _axes_of(instance) -> tuple[int, int, int]:
    """(horizontal a, horizontal b, up) coordinate indices of the instance's frame."""
    up = (instance.meta.get("frame") or {}).get("up_axis", "z")
    return (0, 2, 1) if up == "y" else (0, 1, 2)


def _boundary_rays(instance, cam, samples: int = 10) -> tuple[np.ndarray, np.ndarray, float]:
    """(origin (3,), unit directions (K, 3) around the edge of the camera's view, range)."""

    p, d, r, u = camera_frame(instance, cam)
    rule = rule_of(instance)
    if rule.kind == "physical-raycast":
        model = rule.camera
        if model.model == "fisheye":
            half = math.radians(min(model.hfov_deg / 2, 89.0))
            a = np.linspace(0, 2 * math.pi, 4 * samples, endpoint=False)
            dn = d / np.linalg.norm(d)
            dirs = math.cos(half) * dn + math.sin(half) * (np.cos(a)[:, None] * r + np.sin(a)[:, None] * u)
            return p, dirs, model.far_m
        lft, rgt, dwn, upp = model.tangent_bounds()
        far = model.far_m
        dn = d / np.linalg.norm(d)
    else:  # the thesis's pyramid: its far rectangle at z_f |d|, half sizes h_far, v_far
        z_f, h_far, v_far = rule.frustum
        dn = d / np.linalg.norm(d)
        depth = z_f * np.linalg.norm(d)
        lft = rgt = h_far / depth
        dwn = upp = v_far / depth
        far = depth * math.sqrt(1 + lft**2 + upp**2)
    t = np.linspace(0, 1, samples, endpoint=False)
    edges = [
        (-lft + (lft + rgt) * t, np.full(samples, upp)),
        (np.full(samples, rgt), upp - (upp + dwn) * t),
        (rgt - (lft + rgt) * t, np.full(samples, -dwn)),
        (np.full(samples, -lft), -dwn + (upp + dwn) * t),
    ]
    a = np.concatenate([e[0] for e in edges])
    b = np.concatenate([e[1] for e in edges])
    dirs = dn[None, :] + a[:, None] * r[None, :] + b[:, None] * u[None, :]
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    return p, dirs, far


def ground_footprint(instance, cam) -> np.ndarray:
    """(K, 2) polygon of the camera's view on the ground (in the top view's axes)."""
    ia, ib, iu = _axes_of(instance)
    p, dirs, far = _boundary_rays(instance, cam)
    ground = float(np.min(instance.column("points", "xyz"[iu]))) if instance.n_points else 0.0
    h = p[iu] - ground
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(dirs[:, iu] < -1e-9, h / -dirs[:, iu], np.inf)
    t = np.minimum(t, far)
    hit = p[None, :] + t[:, None] * dirs
    return np.stack([hit[:, ia], hit[:, ib]], axis=1)


def _views(instance, cameras) -> np.ndarray:
    if not cameras:
        return np.zeros(instance.n_points, np.int64)
    return rule_of(instance).evaluate(cameras).views


def _point_colours(views: np.ndarray) -> list[str]:
    return [GREY if v == 0 else GREEN if v == 1 else BLUE for v in views]


def _faces(instance):
    if instance.vehicle is None:
        return None, None
    v, f = instance.vehicle
    if instance.meta.get("profile") == "scene" and instance.n_points:
        # an environment: only what stands inside the area of interest (no ceiling, walls or
        # beams in front of it), so the top view is a floor plan and the 3-D view looks in
        pts = np.stack([instance.column("points", c) for c in "xyz"], axis=1)
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        cen = v[f].mean(axis=1)
        f = f[np.all((cen >= lo - 1e-9) & (cen <= hi + 1e-9), axis=1) | (np.abs(cen[:, 2]) < 1e-9)]
    if len(f) > MAX_FACES:
        f = f[:: math.ceil(len(f) / MAX_FACES)]
    return v, f


def _plan_columns(xy: np.ndarray, views: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The distinct (x, y) columns (C, 2) of 3-D samples xy (J, 2) and, for each, the view
    count class most of its samples have (0, 1 or 2 for "2 or more"; ties to the higher)."""
    cols, inv = np.unique(np.round(xy, 6), axis=0, return_inverse=True)
    cls = np.minimum(np.asarray(views), 2)
    tally = np.zeros((len(cols), 3), np.int64)
    np.add.at(tally, (inv.ravel(), cls), 1)
    return cols, 2 - np.argmax(tally[:, ::-1], axis=1)


def _cell_sizes(cols: np.ndarray) -> np.ndarray:
    """(C,) the side of each column's square in a floor plan: its distance to the nearest
    other column (a grid's spacing; dense random samples get small squares), at most 5 % of
    the plan."""
    from scipy.spatial import cKDTree

    if len(cols) < 2:
        return np.ones(len(cols))
    d = cKDTree(cols).query(cols, k=2)[0][:, 1]
    return np.clip(d, 1e-9, 0.05 * float(np.ptp(cols, axis=0).max()) or 1.0)


def _label_groups(cameras, ia: int, ib: int, near: float) -> list[tuple[tuple[float, float], list[int]]]:
    """Cameras closer than ``near`` in the top view share one label ("2,5"), so that
    co-located cameras' numbers do not overlap: (label position, camera indices)."""
    groups: list[tuple[tuple[float, float], list[int]]] = []
    for k, cam in enumerate(cameras):
        p = (float(cam.position[ia]), float(cam.position[ib]))
        for at, members in groups:
            if math.hypot(p[0] - at[0], p[1] - at[1]) < near:
                members.append(k)
                break
        else:
            groups.append((p, [k]))
    return groups


def _front(instance) -> str | None:
    """The vehicle's forward direction in the instance frame ("+x"), where it is known: the
    one its source was given (``-s front=-y``), else cpo's parametric vehicles' (the catalog's
    cars, vans, trucks, buses and the dozer face +x, :mod:`cpo.generators.synthetic`, and keep
    it in the physical profile); a thesis grid or a user's mesh without it does not say."""
    meta = instance.meta
    given = (meta.get("source_params") or {}).get("front")
    if given:
        return str(given)
    if (meta.get("source") or {}).get("kind") in ("simulated", "synthetic") and meta.get("profile") == "physical":
        return "+x"
    return None


def _unit(instance) -> str:
    """The frame's length unit for axis labels ("m"; on thesis grids "voxels", with the
    voxel's size where the instance records it: "voxels of 0.0625 m")."""
    frame = instance.meta.get("frame") or {}
    units = frame.get("units") or "units"
    if not units.startswith("voxel"):
        return units
    size = frame.get("metres_per_unit")
    return f"voxels of {float(size):.3g} m" if size else "voxels"


def _point_handles() -> list:
    """Legend entries of the points' colours."""
    from matplotlib.lines import Line2D

    return [
        Line2D([], [], ls="", marker="o", color=c, label=lab)
        for c, lab in ((GREY, "not seen"), (GREEN, "seen once"), (BLUE, "seen 2+ times"))
    ]


def draw_top(ax, instance, cameras, views, title: str = "") -> None:
    from matplotlib.collections import PolyCollection
    from matplotlib.patches import Polygon

    ia, ib, iu = _axes_of(instance)
    v, f = _faces(instance)
    pts = np.stack([instance.column("points", c) for c in "xyz"], axis=1)
    scene = instance.meta.get("profile") == "scene"
    if v is not None and scene and len(pts):  # over the cells: walls and furniture, not the floor under them
        f = f[v[f][:, :, iu].max(axis=1) > pts[:, iu].min()]
    if v is not None:
        on_top = scene  # walls and furniture over the floor plan's cells
        ax.add_collection(
            PolyCollection(
                v[f][:, :, [ia, ib]],
                facecolor="#555555",
                edgecolor="none",
                alpha=0.5 if on_top else 0.35,
                zorder=2 if on_top else 1,
            )
        )
    if scene:  # a floor plan: each column of samples by what most of it is (not seen, once, 2+)
        cols, col_views = _plan_columns(pts[:, [ia, ib]], views)
        cell = _cell_sizes(cols)
        plan = float(np.ptp(cols, axis=0).max()) + float(cell.max())
        side = 0.8 * cell / plan * ax.get_window_extent().width * 72.0 / ax.figure.dpi  # each cell, in points
        ax.scatter(cols[:, 0], cols[:, 1], c=_point_colours(col_views), s=side**2, marker="s", linewidths=0, zorder=1)
    else:
        size = 250.0 / math.sqrt(max(len(pts), 1)) + 4.0
        ax.scatter(pts[:, ia], pts[:, ib], c=_point_colours(views), s=size, linewidths=0)
    span = float(np.ptp(pts[:, [ia, ib]], axis=0).max()) if len(pts) else 1.0
    for cam in cameras:
        if scene:  # its heading (a range-long footprint would cross the walls it cannot see through)
            d = np.array(cam.view, float)[[ia, ib]]
            ax.arrow(cam.position[ia], cam.position[ib], *(0.05 * span * d), color=CAMERA, width=0.004 * span, zorder=3)
        else:
            poly = ground_footprint(instance, cam)
            ax.add_patch(Polygon(poly, closed=True, facecolor=CAMERA, edgecolor=CAMERA, alpha=0.12, lw=0.8))
        ax.plot(cam.position[ia], cam.position[ib], marker="^", color=CAMERA, ms=7, mec="black", mew=0.5, zorder=4)
    if v is not None and not scene:
        _front_arrow(ax, instance, ia, ib)
    for at, numbers in _label_groups(cameras, ia, ib, 0.04 * span):
        ax.annotate(
            ",".join(str(k + 1) for k in sorted(numbers)),
            at,
            xytext=(4, 4),
            textcoords="offset points",
            fontsize=8,
            color="black",
            zorder=5,
            bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": "none", "alpha": 0.7},
        )
    _top_frame(ax, instance, cameras, pts, (ia, ib), scene, title)


def _front_arrow(ax, instance, ia: int, ib: int) -> None:
    """In a corner, clear of the data: an arrow along the axis the vehicle faces (when that
    axis is one of the picture's)."""
    front = _front(instance)
    if front is None or "xyz".index(front[1]) not in (ia, ib):
        return
    d = np.zeros(2)
    d[[ia, ib].index("xyz".index(front[1]))] = 1.0 if front[0] == "+" else -1.0
    start = np.array([0.09, 0.93]) - 0.05 * d
    ax.annotate(
        "", xy=start + 0.1 * d, xytext=start, xycoords="axes fraction",
        arrowprops={"arrowstyle": "->", "color": "black", "lw": 1.4}, zorder=5,
    )  # fmt: skip
    ax.text(
        *(start + 0.05 * d + [0, 0.035]), "vehicle front", transform=ax.transAxes, fontsize=8, ha="center", zorder=5
    )


def _top_frame(ax, instance, cameras, pts: np.ndarray, axes: tuple[int, int], scene: bool, title: str) -> None:
    """The top view's extent (the points and cameras, or a floor plan's walls), labels,
    title and legend."""
    from matplotlib.lines import Line2D

    ia, ib = axes
    ax.set_aspect("equal")
    ax.autoscale_view()
    if not scene and len(pts):  # the points' extent (footprints reaching further are cropped)
        xy = np.concatenate([pts[:, [ia, ib]], [[c.position[ia], c.position[ib]] for c in cameras] or np.zeros((0, 2))])
        lo, hi = xy.min(axis=0), xy.max(axis=0)
        pad = 0.06 * float((hi - lo).max())
        ax.set_xlim(lo[0] - pad, hi[0] + pad)
        ax.set_ylim(lo[1] - pad, hi[1] + pad)
    if scene and instance.vehicle is not None:
        # a floor plan ends at the environment's walls: a footprint past them is not seen
        env = np.asarray(instance.vehicle[0])
        ax.set_xlim(env[:, ia].min(), env[:, ia].max())
        ax.set_ylim(env[:, ib].min(), env[:, ib].max())
    names, unit = "xyz", _unit(instance)
    ax.set_xlabel(f"{names[ia]} ({unit})")
    ax.set_ylabel(f"{names[ib]} ({unit})")
    ax.set_title(title, fontsize=9)
    handles = _point_handles()
    handles.append(Line2D([], [], ls="", marker="^", color=CAMERA, mec="black", label="camera"))
    if instance.meta.get("profile") == "scene":  # cameras reach the plan's corners: the legend goes below
        ax.legend(handles=handles, fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=4)
    else:
        ax.legend(handles=handles, fontsize=7, loc="lower right", framealpha=0.8)


def draw_3d(ax, instance, cameras, views) -> None:
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    ia, ib, iu = _axes_of(instance)
    order = [ia, ib, iu]
    ax.computed_zorder = False  # drawn in call order: the cameras stay in front of the points
    v, f = _faces(instance)
    if v is not None:
        ax.add_collection3d(Poly3DCollection(v[f][:, :, order], facecolor="#8a8a8a", edgecolor="none", alpha=0.5))
    pts = np.stack([instance.column("points", c) for c in "xyz"], axis=1)[:, order]
    ax.scatter(pts[:, 0], pts[:, 1], pts[:, 2], c=_point_colours(views), s=3, depthshade=False)
    span = np.ptp(pts, axis=0).max() if len(pts) else 1.0
    for cam in cameras:
        p = np.array(cam.position)[order]
        d = np.array(cam.view)[order]
        d = d / np.linalg.norm(d) * 0.15 * span
        ax.scatter(*p, color=CAMERA, s=25)
        ax.quiver(*p, *d, color=CAMERA, linewidth=1.5)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    c = (lo + hi) / 2
    h = (hi - lo).max() / 2
    ax.set_xlim(c[0] - h, c[0] + h)
    ax.set_ylim(c[1] - h, c[1] + h)
    # up to the highest camera or point, not a cube around everything: a 2 m car stays flat
    z_hi = max([hi[2], *(float(np.array(cam.position)[iu]) for cam in cameras)]) + 0.05 * span
    ax.set_zlim(lo[2], z_hi)
    ax.view_init(elev=28, azim=-60)
    ax.set_box_aspect((1, 1, max(0.15, min(1.0, (z_hi - lo[2]) / (2 * h)))))
    unit = _unit(instance).split(" of ")[0]  # the top view names the voxel's size
    ax.set_xlabel(f"x ({unit})", fontsize=8)
    ax.set_ylabel(f"{'xyz'[ib]} ({unit})", fontsize=8)
    ax.set_zlabel(f"{'xyz'[iu]} ({unit})", fontsize=8, labelpad=-1)
    from matplotlib.ticker import MaxNLocator

    ax.zaxis.set_major_locator(MaxNLocator(3))
    ax.set_title("3-D view: points by cameras seeing them, cameras and their view directions", fontsize=9)
    from matplotlib.lines import Line2D

    ax.legend(
        handles=[*_point_handles(), Line2D([], [], color=CAMERA, marker="o", lw=1.5, label="camera, view direction")],
        fontsize=7,
        loc="upper left",
        framealpha=0.8,
    )


def _title(instance, result) -> str:
    prov = result.provenance or {}
    seen = f"{result.coverage_pct:.2f} % covered"
    values = result.params.get("view_values") if result.model == "k-coverage" else None
    total = float(instance.weights.sum()) if instance.n_points else 0.0
    if values and values[-1] and total > 0 and result.objective is not None:
        share = 100 * result.objective / (values[-1] * total)
        label = quality_label(values)
        seen = (f"{label}: {share:.2f} %" if label else f"quality {share:.2f} % of its most") + f" ({seen})"
    return (
        f"{instance.name} ({prov.get('profile', instance.meta.get('profile'))}) · {result.method} · "
        f"{len(result.cameras)} cameras · {seen} · {result.status.value}"
    )


def result_picture(instance, result, path: str | os.PathLike) -> Path:
    """Write the top view and the 3-D view of a Result's cameras to ``path`` (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cams = list(result.cameras)
    views = _views(instance, cams)
    fig = plt.figure(figsize=(14, 6.5))
    ax = fig.add_subplot(1, 2, 1)
    draw_top(ax, instance, cams, views, _title(instance, result))
    ax3 = fig.add_subplot(1, 2, 2, projection="3d")
    draw_3d(ax3, instance, cams, views)
    fig.tight_layout()
    return _save(fig, path, atomic_write_bytes)


def _save(fig, path, writer) -> Path:
    import io

    import matplotlib.pyplot as plt

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    return writer(path, buf.getvalue())


def compare_picture(instance, a, b, path: str | os.PathLike) -> Path:
    """Two designs side by side (top views), with what only one of them covers marked."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    va, vb = _views(instance, list(a.cameras)), _views(instance, list(b.cameras))
    fig, axes = plt.subplots(1, 2, figsize=(14, 6.5))
    ia, ib, _ = _axes_of(instance)
    pts = np.stack([instance.column("points", c) for c in "xyz"], axis=1)
    for ax, r, mine, other, label in ((axes[0], a, va, vb, "A"), (axes[1], b, vb, va, "B")):
        draw_top(ax, instance, list(r.cameras), mine, f"{label}: " + _title(instance, r))
        kept = list(ax.get_legend().legend_handles)  # the points' colours and the camera
        only = (mine > 0) & (other == 0)
        mark = ax.scatter(
            pts[only, ia],
            pts[only, ib],
            facecolors="none",
            edgecolors="#ff8c00",
            s=40,
            linewidths=1.2,
            label=f"only {label} covers ({int(only.sum())})",
        )
        ax.legend(handles=[*kept, mark], fontsize=7, loc="lower right", framealpha=0.8)
    fig.tight_layout()
    return _save(fig, path, atomic_write_bytes)


def front_picture(front, path: str | os.PathLike) -> Path:
    """The coverage / camera-count front: coverage against n, with the proven bound."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = front.rows()
    n = [r["n"] for r in rows]
    total = front.results[0].covered_weight * 100 / max(front.results[0].coverage_pct, 1e-9) if rows else 1.0
    cov = [r["coverage_pct"] for r in rows]
    bound = [100 * r["bound"] / total if r["bound"] is not None else np.nan for r in rows]
    fig, ax = plt.subplots(figsize=(7, 4.5))
    ax.plot(n, cov, "o-", color=GREEN, label="best coverage found")
    ax.plot(n, bound, "v--", color=BLUE, label="proven bound")
    for x, y, r in zip(n, cov, rows, strict=True):
        ax.annotate(
            "opt" if r["status"] == "optimal" else f"gap {100 * (r['gap'] or 0):.2f} %",
            (x, y),
            xytext=(0, -14),
            textcoords="offset points",
            ha="center",
            fontsize=7,
        )
    from matplotlib.ticker import MaxNLocator

    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.margins(x=0.06, y=0.12)  # room for the labels under the lowest and the last points
    ax.set_xlabel("cameras n")
    ax.set_ylabel("coverage (% of the point weight)")
    ax.set_title(f"{front.results[0].instance}: coverage against the number of cameras", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return _save(fig, path, atomic_write_bytes)
