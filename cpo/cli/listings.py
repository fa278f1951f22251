"""The listing commands: ``cpo list``, ``cpo params``, ``cpo presets``, ``cpo methods``."""

from __future__ import annotations

from cpo import api
from cpo.instances.build import (
    parameter_table,
)
from cpo.models.specs import MODELS, models_with
from cpo.solvers.registry import markdown_table

from .keys import MODEL_KEYS


def cmd_list(_args) -> int:

    for e in api.catalog():
        print(f"{e['name']:24s} {e['profile']:9s} {e['description']}")
    return 0


def cmd_params(args) -> int:
    """The instance parameters of a profile, for ``-s KEY=VALUE``; or (``model``) the model
    fields, for ``-p KEY=VALUE``."""
    if args.profile == "model":
        print(f"model kinds (--model KIND): {', '.join(MODELS)}")
        print("model fields (-p KEY=VALUE; each model takes its own, `--model` picks the model):")
        keys = MODEL_KEYS
        width = max(map(len, keys))
        for key, doc in keys.items():
            kinds = ", ".join(models_with(key)) or "the command line"
            print(f"  {key:{width}s}  {doc}  [{kinds}]")
        return 0
    rows = parameter_table(args.profile)
    print(f"instance parameters of the {args.profile} profile (-s KEY=VALUE; a short name or the dotted key):")
    width = max(len(r[0]) for r in rows)
    for key, short, kind, default in rows:
        print(f"  {key:{width}s}  {short:14s} {kind:18s} {default!r}")
    return 0


def cmd_presets(_args) -> int:

    for p in api.presets():
        over = " ".join(f"{k}={v}" for k, v in p["overrides"].items())
        print(f"{p['name']:20s} {p['profile']:9s} {over}\n{'':31s}{p['description']}")
    return 0


def cmd_methods(args) -> int:

    if args.markdown:
        print(markdown_table())
        return 0
    for m in api.methods(args.family):
        opts = ", ".join(f"{k}={v}" for k, v in m["options"].items()) or "-"
        print(
            f"{m['name']:16s} {m['family']:10s} {'/'.join(m['models'])}\n{'':28s}{m['summary']}\n{'':28s}options: "
            f"{opts}"
        )
    return 0
