"""The generator profiles behind one interface: ``Profile.build(source, params, *, client)``
turns a located source (a voxel grid, a mesh file, a built-in shape, a scene) and the
profile's parameters into an Instance. :func:`cpo.instances.build.build_instance` resolves
the request, locates the source, looks in the cache, and calls the profile.

| profile  | sources                                  | generator                                    |
|----------|------------------------------------------|----------------------------------------------|
| thesis   | voxels (thesis or Pub1), simulated, mesh | :mod:`cpo.generators.thesis`, pub1, simulated |
| physical | voxels (with a length), shapes, mesh     | :mod:`cpo.generators.physical`                |
| pub4     | as physical                              | :mod:`cpo.generators.pub4`                    |
| scene    | a scene description, office, crane       | :mod:`cpo.generators.scene`                   |
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar, NamedTuple

import numpy as np
from typing_extensions import override

from cpo.core.errors import InputError
from cpo.core.instance import Instance
from cpo.core.memory import check_memory, memory_budget
from cpo.generators import mesh_io
from cpo.generators.mesh_parts import load_bytes
from cpo.generators.physical import physical_from_mesh
from cpo.generators.pub1 import pub1_from_grid
from cpo.generators.pub4 import Pub4Params, pub4_instance
from cpo.generators.scene import scene_instance, scene_mesh
from cpo.generators.simulated import simulated_thesis_instance
from cpo.generators.synthetic import vehicle_mesh
from cpo.generators.thesis import thesis_from_grid
from cpo.generators.up_axis import rotation
from cpo.generators.vehicle_size import check_vehicle_extents, physical_estimate, size_notes
from cpo.generators.voxel_io import grid_to_y_up, read_voxels

FRONTS = ("", "+x", "-x", "+y", "-y", "+z", "-z")
UNITS = {"m": 1.0, "dm": 0.1, "cm": 0.01, "mm": 0.001, "in": 0.0254, "ft": 0.3048}


MAX_LENGTH_M = 1000.0  # the longest vehicle a build accepts (the largest mining machines are 100-200 m)


@dataclass(frozen=True)
class SourceParams:
    """How a source file becomes a vehicle: up_axis of the file ("auto": decided from the
    model's ground contact, extents and the format's convention, see
    :mod:`cpo.generators.up_axis`; a voxel grid's "auto" is the thesis data's y);
    unit: the file's length unit (m, dm, cm, mm, in, ft) for the physical profile; length_m:
    vehicle length in metres (None: the catalog's nominal length; meshes without it keep
    their own units, scaled by ``unit``); remove_ground: auto / yes / no; cube_size: voxel
    cube a mesh is voxelized into for the thesis profile; centre: centre a mesh's footprint
    on the origin (off: keep its x-y placement); max_faces: decimate a mesh with more
    triangles to about this many (each part to its share) right after reading it; front:
    which way the vehicle faces in the instance's frame, the axes of cpo's pictures ("+x",
    "-y", ...; a horizontal axis: x or y with z up, x or z on the thesis's y-up grids; ""
    where it is not known: cpo's parametric vehicles face +x), drawn as the pictures'
    "vehicle front" arrow."""

    up_axis: str = "auto"
    unit: str = "m"
    length_m: float | None = None
    remove_ground: str = "auto"
    cube_size: int = 64
    centre: bool = True
    max_faces: int | None = None
    front: str = ""

    def __post_init__(self):
        if self.front not in FRONTS:
            known = ", ".join(FRONTS[1:])
            raise InputError(f"front: expected one of {known} (or empty: not known), got {self.front!r}")
        if self.unit not in UNITS:
            raise InputError(f"unit must be one of {', '.join(UNITS)}, got {self.unit!r}")
        if self.max_faces is not None and self.max_faces < 4:
            raise InputError(f"max_faces must be >= 4, got {self.max_faces}")
        if self.length_m is not None and not 0.01 <= self.length_m <= MAX_LENGTH_M:
            raise InputError(
                f"length: expected a vehicle length in metres from 0.01 to {MAX_LENGTH_M:g}, got {self.length_m:g}"
            )
        if not 8 <= self.cube_size <= 1024:
            raise InputError(f"cube_size: expected a voxel cube of 8 to 1024, got {self.cube_size}")


@dataclass(frozen=True)
class Source:
    """A located source: kind (voxels, mesh, simulated, synthetic, scene), the catalog's
    text for it (a file or a shape name), the file on disk (None for built-in shapes), the
    size of a simulated vehicle, the source parameters (up axis, length, unit, ...) and the
    profile's variant (thesis, pub1, physical, ...)."""

    kind: str
    text: str
    path: Path | None
    size: Any
    params: Any
    variant: str


class Built(NamedTuple):
    instance: Instance
    load_s: float  # seconds spent reading the source
    mesh_report: dict | None  # what normalizing a mesh file found (None otherwise)


class Profile:
    """The interface of a profile: its name and :meth:`build`."""

    name: ClassVar[str]

    def build(self, source: Source, params, *, client=None) -> Built:
        raise NotImplementedError


class ThesisProfile(Profile):
    """Exactly as the thesis ran it: voxel grids (the thesis's, or Pub1's sampling), the
    simulated vehicles, or a mesh voxelized to a cube."""

    name = "thesis"

    @override
    def build(self, source: Source, params, *, client=None) -> Built:
        t = time.perf_counter()
        if source.kind == "voxels":
            occ, load_s = _grid(source)
            make = pub1_from_grid if source.variant == "pub1" else thesis_from_grid
            return Built(make(occ, params), load_s, None)
        if source.kind == "simulated":
            return Built(simulated_thesis_instance(source.text, str(source.size), params), 0.0, None)
        mesh, report = _vehicle(source, self.name)
        load_s = time.perf_counter() - t
        return Built(thesis_from_grid(mesh_io.voxelize_to_cube(mesh, source.params.cube_size), params), load_s, report)


class PhysicalProfile(Profile):
    """Metric, real cameras, ray-cast occlusion: a vehicle mesh (a voxel grid with its
    length becomes one), after the memory estimate; the pub4 parameters build the thesis's
    continuous model instead."""

    name = "physical"

    @override
    def build(self, source: Source, params, *, client=None) -> Built:
        t = time.perf_counter()
        if source.kind == "voxels":
            occ, load_s = _grid(source)  # read first: a damaged file says so before a missing length
            if source.params.length_m is None:
                raise InputError(
                    "the physical profile needs the vehicle's length for a voxel grid: give -s length=L "
                    "(source.length_m)"
                )
            mesh, _ = mesh_io.grid_to_vehicle_mesh(occ, source.params.length_m)
            return Built(_physical(mesh, params, client), load_s, None)
        mesh, report = _vehicle(source, self.name)
        load_s = time.perf_counter() - t
        return Built(_physical(mesh, params, client), load_s, report)


class Pub4Profile(PhysicalProfile):
    """The thesis's continuous-orientation model (Pub4) on a physical vehicle."""

    name = "pub4"


class SceneProfile(Profile):
    """Cameras in an environment (Bogaerts et al. 2019): the scene's mesh and its spec."""

    name = "scene"

    @override
    def build(self, source: Source, params, *, client=None) -> Built:
        t = time.perf_counter()
        mesh = _scene_frame(scene_mesh(params), params, source.params)
        load_s = time.perf_counter() - t
        return Built(scene_instance(params, mesh), load_s, None)


def _scene_frame(mesh, spec, sp: SourceParams):
    """A scene's mesh in the scene's frame (metres, z up, as its regions are given): a user
    mesh turned by ``-s up=`` and scaled by ``-s unit=`` (no centring: the scene's
    coordinates stay where they are); a built-in scene refuses both."""
    up = "z" if sp.up_axis == "auto" else sp.up_axis
    if up == "z" and sp.unit == "m":
        return mesh
    if spec.builtin is not None:
        raise InputError(
            f"the built-in scene {spec.builtin!r} is in metres with z up: -s unit= and -s up= apply to a "
            "scene's own mesh"
        )
    import trimesh

    v = (np.asarray(mesh.vertices, np.float64) @ rotation(up).T) * UNITS[sp.unit]
    return trimesh.Trimesh(v, np.asarray(mesh.faces), process=False, validate=False)


PROFILE_BUILDERS: dict[str, Profile] = {
    p.name: p for p in (ThesisProfile(), PhysicalProfile(), Pub4Profile(), SceneProfile())
}


def _grid(source: Source):
    """The source's voxel grid turned y-up, and the seconds reading it took (a timing, not a budget)."""
    t = time.perf_counter()
    up = "y" if source.params.up_axis == "auto" else source.params.up_axis
    occ = grid_to_y_up(read_voxels(source.path).occupancy, up)
    return occ, time.perf_counter() - t


def _vehicle(source: Source, profile: str):
    """The vehicle mesh of a built-in shape or of a mesh file (normalized; the physical
    profiles refuse implausible metric extents) and the mesh report (None for shapes)."""
    if source.kind in ("simulated", "synthetic"):
        return vehicle_mesh(source.text), None
    return read_vehicle(source.path, source.params, profile in ("physical", "pub4"))


def read_vehicle(path: Path, sp: SourceParams, physical: bool, size_refused: bool = True):
    """A vehicle mesh file read (after the memory estimate of reading it) and normalized
    as ``sp`` says; the physical profiles scale by the unit and refuse implausible metric
    extents (with ``size_refused`` False, as ``cpo info`` lists a model's parts: the
    refusal becomes the report's first note). Returns (mesh, the mesh report as a dict)."""
    need, detail = load_bytes(path)
    check_memory(
        need,
        f"reading {path.name}",
        detail,
        memory_budget(),
        "simplify the model in a mesh tool first, or raise --max-memory (-s max_faces=N decimates after reading)",
    )
    raw = mesh_io.load_mesh(path, sp.max_faces)
    mesh, rep = mesh_io.normalize_mesh(
        raw,
        up_axis=sp.up_axis,
        length_m=sp.length_m if physical else None,
        remove_ground=sp.remove_ground,
        centre=sp.centre,
        scale=UNITS[sp.unit] if physical else 1.0,
    )
    out = rep.as_dict()
    if physical:
        try:
            check_vehicle_extents(mesh.extents, sp.length_m is not None, sp.unit != "m", str(path), rep.up_reason)
        except InputError as e:
            if size_refused:
                raise
            out["notes"].insert(0, f"a build is refused until the size is given: {e}")
        if sp.length_m is None and not any(n.startswith("a build is refused") for n in out["notes"]):
            out["notes"] += size_notes(mesh.extents)
    return mesh, out


def _physical(mesh, params, client=None):
    """The physical-profile (or pub4-profile) instance of a vehicle mesh, after the memory
    estimate."""
    if isinstance(params, Pub4Params):
        return pub4_instance(mesh, params)
    need, detail = physical_estimate(mesh.extents, float(mesh.area), params)
    ext = " x ".join(f"{e:.3g}" for e in mesh.extents)
    check_memory(
        need,
        "building this instance",
        detail,
        memory_budget(),
        "use a coarser -s spacing=, fewer orientations, a coarser -s point_spacing=, or --max-memory; "
        f"the vehicle measures {ext} m (x by y by z, z up): if that is not its size, check the file's "
        "unit (-s unit=) and up axis (-s up=)",
    )
    return physical_from_mesh(mesh, params, client=client)
