"""Checksums of files: the sha256 that provenance and the data store record, and the git
blob id of the files too large for a shared copy (what GitHub serves them under)."""

from __future__ import annotations

import hashlib
import os
from pathlib import Path


def checksum_of(path: Path, kind: str) -> str:
    """The checksum of a file in the given kind ("sha256" or "gitblob")."""
    if kind == "sha256":
        h = hashlib.sha256()
    elif kind == "gitblob":
        h = hashlib.sha1()
        h.update(b"blob %d\0" % path.stat().st_size)
    else:
        raise ValueError(kind)
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return f"{kind}:{h.hexdigest()}"


def sha256_of(path: str | os.PathLike) -> str:
    """The sha256 of a file, as hex."""
    return checksum_of(Path(path), "sha256").split(":", 1)[1]
