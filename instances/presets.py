"""Named parameter presets: a profile and a set of overrides under one name.

``thesis-gmatrix-95`` reproduces the settings behind the visibility matrix the thesis
published for its 32-voxel bulldozer (a 60 x 40 x 30 pyramid and cov_min 63 instead of the
size's (54, 36, 27) and int(0.7 J / 5) = 46): 2,344 poses and an n = 5 optimum of 303 (the
default settings give 314).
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
    )
}


def preset_overrides(name: str) -> tuple[str, dict]:
    """(profile, overrides) of a named preset."""
    try:
        p = PRESETS[name]
    except KeyError:
        raise InputError(f"unknown preset {name!r}; expected one of {', '.join(PRESETS)}") from None
    return p.profile, dict(p.overrides)
