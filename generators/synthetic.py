"""Parametric vehicle meshes, in metres (z up, forward = +x, footprint centred, ground z = 0).

car, van, truck and bus follow common real proportions; ``dozer`` is a crawler dozer with
tracks, blade, push arms, engine hood, cab with a ROPS roof, exhaust stack and ripper.
Every part is a closed primitive; parts may overlap (voxelization fills their union and
ray casting treats them as one surface).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cpo.core.errors import InputError

SHAPES = ("car", "van", "truck", "bus", "dozer")


@dataclass(frozen=True)
class Part:
    kind: str  # "box" or "cylinder"
    centre: tuple[float, float, float]
    size: tuple[float, float, float]  # box: extents; cylinder: (radius, length, 0)
    axis: str = "z"  # cylinder axis


def _box(x0, x1, y0, y1, z0, z1) -> Part:
    return Part("box", ((x0 + x1) / 2, (y0 + y1) / 2, (z0 + z1) / 2), (x1 - x0, y1 - y0, z1 - z0))


def _wheel(x, y, r, w) -> Part:
    return Part("cylinder", (x, y, r), (r, w, 0.0), axis="y")


def _parts(shape: str) -> list[Part]:
    if shape == "car":  # 4.7 x 1.8 x 1.45 m
        parts = [_box(-2.35, 2.35, -0.9, 0.9, 0.25, 0.85), _box(-1.4, 0.9, -0.8, 0.8, 0.85, 1.45)]
        parts += [_wheel(x, y, 0.32, 0.22) for x in (-1.45, 1.4) for y in (-0.78, 0.78)]
    elif shape == "van":  # 5.0 x 1.95 x 2.0 m
        parts = [
            _box(-2.5, 2.5, -0.975, 0.975, 0.3, 1.05),
            _box(-2.5, 1.6, -0.975, 0.975, 1.05, 2.0),
            _box(1.6, 2.0, -0.95, 0.95, 1.05, 1.6),
        ]
        parts += [_wheel(x, y, 0.34, 0.24) for x in (-1.7, 1.6) for y in (-0.85, 0.85)]
    elif shape == "truck":  # 7.0 x 2.45 x 3.3 m, cab forward
        parts = [
            _box(-3.5, 3.5, -0.5, 0.5, 0.55, 1.0),  # chassis
            _box(1.5, 3.5, -1.2, 1.2, 0.6, 2.9),  # cab
            _box(-3.5, 1.3, -1.225, 1.225, 1.0, 3.3),
        ]  # box body
        parts += [_wheel(x, y, 0.5, 0.35) for x in (-2.5, -1.4, 2.4) for y in (-0.95, 0.95)]
    elif shape == "bus":  # 12 x 2.55 x 3.2 m
        parts = [_box(-6.0, 6.0, -1.275, 1.275, 0.35, 3.2)]
        parts += [_wheel(x, y, 0.5, 0.3) for x in (-3.6, 4.0) for y in (-1.0, 1.0)]
    elif shape == "dozer":  # about 6.6 x 3.6 x 3.4 m
        parts = []
        for y in (-1.25, 1.25):  # tracks with rounded ends
            parts.append(_box(-1.9, 1.9, y - 0.3, y + 0.3, 0.0, 1.0))
            parts.append(Part("cylinder", (-1.9, y, 0.5), (0.5, 0.6, 0.0), axis="y"))
            parts.append(Part("cylinder", (1.9, y, 0.5), (0.5, 0.6, 0.0), axis="y"))
        parts += [
            _box(-1.7, 1.9, -0.95, 0.95, 0.7, 1.9),  # main frame and engine hood
            _box(-1.6, 0.1, -0.9, 0.9, 1.9, 3.15),  # cab
            _box(-1.75, 0.25, -1.0, 1.0, 3.15, 3.35),  # ROPS roof
            _box(2.75, 3.05, -1.8, 1.8, 0.0, 1.35),  # blade
            _box(1.9, 2.75, -1.45, -1.15, 0.35, 0.75),  # push arms
            _box(1.9, 2.75, 1.15, 1.45, 0.35, 0.75),
            _box(-2.9, -1.9, -0.15, 0.15, 0.6, 1.0),  # ripper beam
            _box(-3.05, -2.85, -0.1, 0.1, 0.05, 1.0),  # ripper shank
            Part("cylinder", (1.2, -0.5, 2.3), (0.08, 0.8, 0.0), axis="z"),  # exhaust stack
        ]
    else:
        raise InputError(f"unknown synthetic vehicle {shape!r}; expected one of {', '.join(SHAPES)}")
    return parts


def vehicle_mesh(shape: str):
    """The trimesh mesh of a parametric vehicle (see the module docstring)."""
    import trimesh

    mesh = trimesh.util.concatenate(vehicle_parts(shape))
    mesh.metadata["source_path"] = f"synthetic:{shape}"
    return mesh


def vehicle_parts(shape: str) -> list:
    """The parametric vehicle's parts, one closed trimesh each, centred on x and y with the
    lowest point at z = 0 (:func:`vehicle_mesh` merges them)."""
    import trimesh

    meshes = []
    for p in _parts(shape):
        if p.kind == "box":
            m = trimesh.creation.box(extents=p.size)
        else:
            m = trimesh.creation.cylinder(radius=p.size[0], height=p.size[1], sections=24)
            if p.axis == "y":
                m.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [1, 0, 0]))
            elif p.axis == "x":
                m.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [0, 1, 0]))
        m.apply_translation(p.centre)
        meshes.append(m)
    lo = np.min([m.bounds[0] for m in meshes], axis=0)
    hi = np.max([m.bounds[1] for m in meshes], axis=0)
    for m in meshes:
        m.apply_translation([-(lo[0] + hi[0]) / 2, -(lo[1] + hi[1]) / 2, -lo[2]])
    return meshes
