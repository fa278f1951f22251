"""The flags of 0.2, kept for one release (removed in 0.4), and the one spelling the
commands read: :func:`normalize` folds every flag of 0.2 into ``-s`` instance parameters,
``-p`` model fields and ``-o`` method options, printing the new spelling on stderr."""

from __future__ import annotations

import argparse
import sys

from cpo.core.errors import InputError
from cpo.core.params import parse_assignments

LIST_KEYS = ("zones", "points.zones")  # instance parameters that take one value per -s

# The flags of 0.2, kept for one release: flag -> (where, key, argparse keywords, value of a
# switch). where: "s" an instance parameter, "p" a model field, "o" a method option, or an
# attribute of the parsed arguments ("method", "seed", "threads").
_INSTANCE = {
    "--n-cameras": ("n_cameras", {"type": int}),
    "--cov-min": ("cov_min", {"type": int}),
    "--length": ("length", {"type": float}),
    "--unit": ("unit", {}),
    "--up": ("up", {}),
    "--size": ("size", {"type": int}),
    "--remove-ground": ("remove_ground", {}),
    "--spacing": ("spacing", {"type": float}),
    "--min-height": ("min_height", {"type": float}),
    "--camera": ("camera", {}),
    "--hfov": ("hfov", {"type": float}),
    "--vfov": ("vfov", {"type": float}),
    "--near": ("near", {"type": float}),
    "--far": ("far", {"type": float}),
    "--intrinsics": ("intrinsics", {}),
    "--yaw-range": ("yaw_range", {"type": float}),
    "--yaw-step": ("yaw_step", {"type": float}),
    "--pitch-min": ("pitch_min", {"type": float}),
    "--pitch-max": ("pitch_max", {"type": float}),
    "--pitch-step": ("pitch_step", {"type": float}),
    "--points": ("points", {}),
    "--point-spacing": ("point_spacing", {"type": float}),
    "--ring-inner": ("ring_inner", {"type": float}),
    "--ring-outer": ("ring_outer", {"type": float}),
    "--zone": ("zones", {"action": "append"}),
    "--self-max": ("self_max", {"type": float}),
    "--ray-backend": ("ray_backend", {}),
    "--step": ("step", {"type": float}),
    "--steps": ("steps", {"type": int}),
    "--on-plane": ("on_plane", {}),
    "--no-centre": ("centre", {"nargs": 0}, "false"),
}
LEGACY: dict[str, tuple] = {
    "--seed": ("s", "seed", {"type": int}),  # instance and design only: on solve, --seed is the method's
    **{flag: ("s", *spec) for flag, spec in _INSTANCE.items()},
    "--n": ("p", "n", {"type": int}),
    "--at-most": ("p", "exact_n", {"nargs": 0}, "false"),
    "--allow-shared-positions": ("p", "one_per_position", {"nargs": 0}, "false"),
    "--cost-column": ("p", "cost_column", {}),
    "--budget": ("p", "budget", {"type": float}),
    "--p": ("p", "p", {"type": float}),
    "--view-values": ("p", "view_values", {}),
    "--quality": ("p", "quality", {}),
    "--n-max": ("p", "n_max", {"type": int}),
    "--max-products": ("p", "max_products", {"type": int}),
    "--products": ("p", "products", {}),
    "--no-reduce": ("p", "reduce", {"nargs": 0}, "false"),
    "--unicost": ("p", "unicost", {"nargs": 0}, "true"),
    "--orlib-format": ("s", "format", {}),
    "--solver": ("method", "method", {}),
    "--inner": ("o", "inner", {}),
    "--k": ("o", "k", {"action": "append"}),
    "--l": ("o", "l", {}),
    "--mr-m": ("o", "m", {"action": "append"}),
    "--mr-rules": ("o", "rules", {}),
    "--target": ("o", "target", {}),
    "--path": ("o", "path", {}),
    "--log-file": ("o", "log_file", {}),
    "--verbose": ("o", "verbose", {"nargs": 0}, "true"),
    "--solver-threads": ("threads", "threads", {"type": int}),
    "--solver-seed": ("seed", "seed", {"type": int}),
}
_DEFAULTS = {"method": "highs", "seed": 0, "threads": None}
_MODEL_FLAGS = [f for f, v in LEGACY.items() if v[0] == "p"]
_METHOD_FLAGS = [f for f, v in LEGACY.items() if v[0] in ("o", "method", "threads", "seed")]


class _Legacy(argparse.Action):
    """A flag of 0.2: remembered with its new spelling (applied by :func:`normalize`)."""

    def __call__(self, parser, namespace, values, option_string=None):  # noqa: ARG002 (argparse's signature)
        where, key, _, *switch = LEGACY[self.option_strings[0]]
        value = switch[0] if switch else values
        namespace._legacy = [*getattr(namespace, "_legacy", []), (option_string, where, key, value)]


def _add_legacy(p: argparse.ArgumentParser, flags) -> None:
    for flag in flags:
        _, _, kw, *_ = LEGACY[flag]
        kw = {k: v for k, v in kw.items() if k != "action"}
        p.add_argument(flag, action=_Legacy, help=argparse.SUPPRESS, default=argparse.SUPPRESS, **kw)


def _new_spelling(where: str, key, value) -> str:
    if where in ("s", "p", "o"):
        return f"-{where} {key}={value}"
    return f"--{where} {value}"


def _assign(items, what: str) -> dict:
    try:
        return parse_assignments(items)
    except InputError as e:
        raise InputError(f"{what}: {e}") from None


def normalize(args) -> argparse.Namespace:
    """The parsed arguments in the new spelling: ``instance_params``, ``model_params`` and
    ``options`` dicts (strings, converted by the fields' types where they are applied);
    flags of 0.2 are folded in with a deprecation note on stderr."""
    inst: dict = {}
    for item in getattr(args, "set", None) or []:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise InputError(f"-s: expected KEY=VALUE, got {item!r}")
        if not value.strip():
            raise InputError(f"-s: {key.strip()}: no value after '=' (give one; 'none' resets an optional value)")
        key = key.strip()
        if key in LIST_KEYS:
            inst.setdefault(key, []).append(value.strip())
        else:
            inst[key] = value.strip()
    model = _assign(getattr(args, "param", None), "-p")
    options = _assign(getattr(args, "option", None), "-o")
    given = {"s": inst, "p": model, "o": options}
    for flag, where, key, value in getattr(args, "_legacy", []):
        print(
            f"cpo: {flag} is deprecated (removed in 0.4); write {_new_spelling(where, key, value)}",
            file=sys.stderr,
        )
        if key in LIST_KEYS or (where == "o" and key in ("k", "m")):
            target = given[where].setdefault(key, [])
            if isinstance(target, list):
                target.append(str(value))
        elif where in given:
            given[where].setdefault(key, str(value))
        elif getattr(args, where, None) == _DEFAULTS[where]:  # the new flag, when given, wins
            setattr(args, where, value)
    for key in ("k", "m"):
        if isinstance(options.get(key), list):
            options[key] = ",".join(options[key])
    if getattr(args, "model", None) == "pareto":  # 0.2's front: --model pareto [-p n_max=N]
        n_max = model.pop("n_max", "10")
        print(f"cpo: --model pareto is deprecated (removed in 0.4); write --pareto {n_max}", file=sys.stderr)
        if getattr(args, "pareto", None) is None:
            try:
                args.pareto = int(n_max)
            except ValueError:
                raise InputError(f"-p n_max: expected an integer, got {n_max!r}") from None
        args.model = None
    args.instance_params, args.model_params, args.options = inst, model, options
    return args
