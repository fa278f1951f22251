"""The thesis's published tables (../shared/thesis-results), read for comparison.

The CSV files are looked up beside the checkout (``../shared/thesis-results``) or in
CPO_THESIS_RESULTS; nothing of them is kept in the project."""

from __future__ import annotations

import csv
import os
from pathlib import Path

from cpo.core.errors import DataUnavailableError, InputError
from cpo.core.paths import checkout_root

VEHICLES = {
    "bulldozer": "bulldozer",
    "jcb": "jcb",
    "mining-truck": "mining-truck",
    "tractor-scraper": "tractor-scraper",
}


def results_dir() -> Path:
    env = os.environ.get("CPO_THESIS_RESULTS")
    if env:
        if not Path(env).is_dir():
            raise InputError(
                f"CPO_THESIS_RESULTS={env}: not a folder; expected the folder holding "
                "pub2_table3_real_coverage.csv (../shared/thesis-results)"
            )
        return Path(env)
    root = checkout_root()
    if root is not None and (root.parent / "shared" / "thesis-results").is_dir():
        return root.parent / "shared" / "thesis-results"
    raise DataUnavailableError(
        "the thesis's published tables are not here: set CPO_THESIS_RESULTS to the folder "
        "holding pub2_table3_real_coverage.csv (../shared/thesis-results)"
    )


def read_table(name: str) -> list[dict]:
    path = results_dir() / name
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            return list(csv.DictReader(fh))
    except FileNotFoundError:
        raise DataUnavailableError(f"{path}: the thesis's table {name} is not in that folder") from None
    except (OSError, UnicodeDecodeError, csv.Error) as e:
        raise InputError(f"{path}: cannot read the thesis's table {name} ({e})") from None


def best_published_real(vehicle: str, size: int) -> tuple[float | None, str | None]:
    """(best coverage %, its column) of Pub2 Table 3 for a real vehicle and size."""
    for row in read_table("pub2_table3_real_coverage.csv"):
        if row["vehicle"] == vehicle and int(row["size"]) == size:
            vals = {k: float(v) for k, v in row.items() if k not in ("vehicle", "size") and v not in ("", None)}
            if not vals:
                return None, None
            col = max(vals, key=vals.get)
            return vals[col], col
    return None, None
