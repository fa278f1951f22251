"""The catalog of named instances.

* thesis vehicles ``bulldozer``, ``jcb``, ``mining-truck``, ``tractor-scraper`` at 32, 64,
  128 and 256 voxels (``bulldozer-128``; the authors' public grids, downloaded when needed);
* the Pub1 binvox models ``pub1-bulldozer``, ``pub1-excavator``, ``pub1-lift-truck``,
  ``pub1-mining-truck``, ``pub1-tractor-scraper``;
* ``bulldozer-mesh``: the authors' public bulldozer mesh;
* synthetic vehicles from cpo's own code, nothing to download: ``car``, ``van``, ``truck``,
  ``bus`` in sizes S / M / L / H (``car-M``; the thesis profile builds the thesis's exact
  simulated vehicles, the physical profile a metric mesh meshed at the size's resolution)
  and ``dozer``, a crawler dozer, the embedded default;
* scenes built by cpo from primitives (the ``scene`` profile, :mod:`cpo.generators.scenes`):
  ``bogaerts-office`` (10,000 viewpoints), ``bogaerts-office-40k`` and ``bogaerts-crane``, the
  two experiments of Bogaerts et al. 2019, and ``bogaerts-room``, a small office.

Every vehicle entry has a default profile (``thesis`` for the thesis data, ``physical``
for the rest) and can be built with either; scenes have only the ``scene`` profile.
"""

from __future__ import annotations

import difflib
from dataclasses import dataclass, field

from cpo.core.errors import InputError
from cpo.core.variants import SAMPLED_VARIANTS

PROFILES = ("thesis", "physical", "pub4", "scene")
DEFAULT_INSTANCE = "dozer"


@dataclass(frozen=True)
class CatalogEntry:
    """kind: "voxels" (a data file), "mesh" (a data file), "simulated" (thesis
    simulated vehicle: shape + size), "synthetic" (parametric mesh: shape) or "scene" (a
    built-in scene, or a user's scene file: source).
    source: data file name or shape; size: grid size or S/M/L/H; variant: thesis
    variant for voxel files ("pub2" or "pub1"); length_m: nominal vehicle length for
    the physical profile; up_axis: of a mesh or voxel file; physical: overrides of the
    physical profile's defaults for this entry."""

    name: str
    kind: str
    source: str
    default_profile: str
    description: str
    size: str | int | None = None
    variant: str = "pub2"
    length_m: float | None = None
    up_axis: str = "y"
    physical: dict = field(default_factory=dict)


_THESIS_VEHICLES = {
    # name: (file stem, nominal length in metres for the physical profile, description)
    "bulldozer": ("bulldoser", 6.5, "crawler bulldozer"),
    "jcb": ("JCP", 5.7, "JCB backhoe loader"),
    "mining-truck": ("Mining_Truck", 12.0, "mining haul truck"),
    "tractor-scraper": ("Scraper", 14.0, "wheel tractor scraper"),
}
_PUB1 = {
    "pub1-bulldozer": ("bulldoser_32.binvox", 6.5, "bulldozer"),
    "pub1-excavator": ("Digger_OBJ.binvox", 9.5, "excavator"),
    "pub1-lift-truck": ("Lift_truck.binvox", 4.0, "lift truck"),
    "pub1-mining-truck": ("Mining_Truck.binvox", 12.0, "mining truck"),
    "pub1-tractor-scraper": ("Wheel_Tractor_Scraper.binvox", 14.0, "wheel tractor scraper"),
}
# physical profile of the simulated sizes: mount spacing = the thesis's voxel size (4.7 m / L),
# points every two voxels on the thesis's 12 m bowl
_SIM_SPACING = {"S": 4.7 / 9, "M": 4.7 / 11, "L": 4.7 / 17, "H": 4.7 / 23}


def _entries() -> dict[str, CatalogEntry]:
    out: dict[str, CatalogEntry] = {}
    for name, (stem, length, desc) in _THESIS_VEHICLES.items():
        for size in (32, 64, 128, 256):
            n = f"{name}-{size}"
            out[n] = CatalogEntry(
                n,
                "voxels",
                f"voxels/{stem}_{size}.vtk",
                "thesis",
                f"{desc}, thesis voxel grid {size}^3 (Pub2)",
                size=size,
                length_m=length,
            )
    for name, (file, length, desc) in _PUB1.items():
        out[name] = CatalogEntry(
            name,
            "voxels",
            f"voxels/{file}",
            "thesis",
            f"{desc}, Pub1 binvox model 32^3",
            size=32,
            variant="pub1",
            length_m=length,
        )
    out["bulldozer-mesh"] = CatalogEntry(
        "bulldozer-mesh",
        "mesh",
        "meshes/bulldoser.obj",
        "physical",
        "the authors' bulldozer mesh (y up, not watertight)",
        length_m=6.5,
    )
    for shape in ("car", "van", "truck", "bus"):
        for size, spacing in _SIM_SPACING.items():
            n = f"{shape}-{size}"
            out[n] = CatalogEntry(
                n,
                "simulated",
                shape,
                "physical",
                f"synthetic {shape}, size {size} (thesis simulated vehicle in the thesis profile)",
                size=size,
                physical={
                    "mounts.spacing_m": round(spacing, 4),
                    "points.layout": "bowl",
                    "points.spacing_m": round(2 * spacing, 4),
                    "points.ground_radius_m": 9.0,
                    "points.top_radius_m": 12.0,
                },
            )
    out["dozer"] = CatalogEntry(
        "dozer",
        "synthetic",
        "dozer",
        "physical",
        "synthetic crawler dozer with tracks, blade, cab and ripper (embedded default)",
        size=64,
    )
    for name, desc in (
        ("bogaerts-office", "partitioned 40 x 40 m office, 10,000 ceiling viewpoints, seen twice (Bogaerts 2019)"),
        ("bogaerts-office-40k", "the same office with 40,000 ceiling viewpoints (Bogaerts 2019's second run)"),
        ("bogaerts-room", "furnished 16 x 10 m room, 40,000 ceiling viewpoints seeing up to 5 m, seen twice"),
        ("bogaerts-crane", "container yard under a gantry crane, 2 beams x 20 mounts x 15 views (Bogaerts 2019)"),
    ):
        out[name] = CatalogEntry(name, "scene", name.split("-", 1)[1], "scene", desc, up_axis="z")
    return out


CATALOG: dict[str, CatalogEntry] = _entries()


def samples(name: str) -> bool:
    """Whether the catalog instance ``name`` draws its positions and points at random (a
    Pub1 model: its seed is the instance parameter ``seed``); False for any other name."""
    e = CATALOG.get(name)
    return e is not None and e.variant in SAMPLED_VARIANTS


def suggestions(name: str, most: int = 6) -> list[str]:
    """Catalog names close to a mistyped ``name`` (``carS``: car-S first), then those sharing
    its first word."""
    close = difflib.get_close_matches(name, CATALOG, n=4, cutoff=0.6)
    close += [n for n in CATALOG if name.split("-")[0] in n and n not in close]
    return close[:most]


def entry(name: str) -> CatalogEntry:
    try:
        return CATALOG[name]
    except KeyError:
        close = suggestions(name)
        hint = f" (did you mean {', '.join(close)}?)" if close else ""
        raise InputError(f"unknown instance {name!r}{hint}; `cpo list` shows the catalog") from None


def folder_name(name: str, profile: str) -> str:
    """The instance folder of a catalog entry built with ``profile``."""
    e = entry(name)
    return name if profile == e.default_profile else f"{name}-{profile}"
