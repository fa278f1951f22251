"""Benchmark helper (not a test): do two runs of the same grids (or Results) give the same
answers? For a refactor that must not change behaviour.

    python analysis/bench/compare_runs.py BEFORE.jsonl AFTER.jsonl [more pairs ...]
    python analysis/bench/compare_runs.py before.json after.json    # two Result files

Lines are matched by (instance, method, seed, parameters); each pair is compared on status,
objective, bound, selected poses and the instance's parameter digest. Prints one table row
per file pair and every difference; exits 1 when any answer differs.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

FIELDS = ("status", "objective", "bound", "selected", "params_digest")


def _rows(path: Path) -> dict:
    text = path.read_text()
    if path.suffix == ".json":  # one Result
        d = json.loads(text)
        d["params_digest"] = (d.get("provenance") or {}).get("params_digest")
        return {("result", d["instance"], d["method"], d.get("seed")): d}
    out = {}
    for line in text.splitlines():
        if line.strip():
            r = json.loads(line)
            out[(r["instance"], r["method"], r.get("seed"), json.dumps(r.get("parameters"), sort_keys=True))] = r
    return out


def compare(before: Path, after: Path) -> tuple[int, list[str]]:
    a, b = _rows(before), _rows(after)
    diffs = [f"{k}: only in {before.name if k in a else after.name}" for k in sorted(a.keys() ^ b.keys(), key=str)]
    for k in sorted(a.keys() & b.keys(), key=str):
        for f in FIELDS:
            if a[k].get(f) != b[k].get(f):
                diffs.append(f"{k[:3]}: {f} {a[k].get(f)!r} -> {b[k].get(f)!r}")
    return len(a.keys() & b.keys()), diffs


def main(argv: list[str]) -> int:
    if len(argv) < 2 or len(argv) % 2:
        print(__doc__)
        return 2
    bad = 0
    print("| before | after | matched | differences |\n|---|---|---|---|")
    lines = []
    for before, after in zip(argv[::2], argv[1::2], strict=True):
        n, diffs = compare(Path(before), Path(after))
        print(f"| {before} | {after} | {n} | {len(diffs)} |")
        lines += diffs
        bad += len(diffs)
    for d in lines:
        print(d)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
