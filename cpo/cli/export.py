"""``cpo export``: the model of ``--model`` and ``-p`` on an instance, as MPS, LP or .nl."""

from __future__ import annotations

from cpo import api

from .solve import model_from
from .source import open_source


def cmd_export(args) -> int:

    model = model_from(args, bool(args.orlib))
    inst, _, _, _ = open_source(args)
    done = api.export(inst, args.out_file, model, args.fmt, args.path, reduced=args.reduced)
    print(f"wrote {done.summary()}; {model.kind}, {'maximize' if model.maximize else 'minimize'}")
    print(f"      {done.names_file} (variable names -> pose ids)")
    if done.note:
        print(f"note: {done.note}")
    return 0
