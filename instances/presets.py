"""Named parameter presets: a profile and a set of overrides under one name.

``thesis-gmatrix-95`` reproduces the settings behind the visibility matrix the thesis
published for its 32-voxel bulldozer (a 60 x 40 x 30 pyramid and cov_min 63 instead of the
size's (54, 36, 27) and int(0.7 J / 5) = 46): 2,344 poses and an n = 5 optimum of 303 (the
default settings give 314).

``pub1-radius-48`` is a sensitivity variant of the Pub1 models, never a default: the control
points' sphere of radius 48 voxels (12 m at Pub2's 0.25 m per voxel) instead of the public
code's 43 ("12 m (~43 voxels for bulldozer)", a bulldozer constant). It brings the greedy
means of the mining truck and the scraper to Pub1's Table 2, and their BIP optima below
Table 1's: the two tables were not run in one setting (README, "Pub1's rows").
"""

from __future__ import annotations

from dataclasses import dataclass, field

from cpo.core.errors import InputError


@dataclass(frozen=True)
class Preset:
    name: str
    profile: str
    overrides: dict = field(default_factory=dict)
    description: str = ""


PRESETS: dict[str, Preset] = {
    p.name: p
    for p in (
        Preset(
            "thesis-gmatrix-95",
            "thesis",
            {"frustum": "60,40,30", "cov_min": 63},
            "the settings of the thesis's published 32^3 bulldozer visibility matrix (frustum 60,40,30, cov_min 63)",
        ),
        Preset(
            "pub1-radius-48",
            "thesis",
            {"sphere_radius": 48.0},
            "Pub1 models, a sensitivity variant: control points within 48 voxels (12 m at 0.25 m per voxel), "
            "not the public code's 43; matches Table 2's greedy of the mining truck and scraper, not Table 1",
        ),
    )
}


def preset_overrides(name: str) -> tuple[str, dict]:
    """(profile, overrides) of a named preset."""
    try:
        p = PRESETS[name]
    except KeyError:
        raise InputError(f"unknown preset {name!r}; expected one of {', '.join(PRESETS)}") from None
    return p.profile, dict(p.overrides)
