"""The thesis's public data: where to find a local copy, and how to download and verify it.

A data file is named by its path in the thesis-data layout (``voxels/JCP_32.vtk``). It is
looked up in each folder of :func:`cpo.paths.data_search_path` (``CPO_DATA_DIR``, the
cache, ``../shared/thesis-data`` beside a checkout); otherwise it is downloaded from its
public origin into the cache, with a progress bar, and verified against the checksum of
the published file (sha256, or the git blob id for the files too large for the shared
copy). Nothing here is data: only names, sizes and checksums.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import tempfile
import urllib.error
import urllib.request
from dataclasses import dataclass
from pathlib import Path

from cpo.atomic import publish_mode
from cpo.errors import DataUnavailableError
from cpo.paths import cache_dir, data_search_path
from cpo.progress import progress

_MR = "AnirudhPuligandla/multi-resolution-optimal-camera-placement"
_OCP = "AnirudhPuligandla/optimal-camera-placement"


@dataclass(frozen=True)
class DataFile:
    """name: path in the data layout; size: bytes (None if unknown); checksum:
    "sha256:<hex>" or "gitblob:<sha1 of 'blob <size>\\0' + bytes>"; origin repo and path."""

    name: str
    size: int | None
    checksum: str
    repo: str
    path: str

    @property
    def url(self) -> str:
        base = os.environ.get("CPO_DATA_URL")
        if base:
            return base.rstrip("/") + "/" + self.name
        return f"https://raw.githubusercontent.com/{self.repo}/HEAD/{self.path}"


_FILES = [
    (
        "voxels/JCP_128.vtk",
        2097397,
        "sha256:d119dc3deae724c111b457c83064dcdc5e8627d811cc684ae638d61410ed2f55",
        _MR,
        "data/JCP_128.vtk",
    ),
    (
        "voxels/JCP_32.vtk",
        33008,
        "sha256:8b9bca95fb8b30f74cb7d9e4bc0d8426ceef04f724553c923b9396dd2e61ebf0",
        _MR,
        "data/JCP_32.vtk",
    ),
    (
        "voxels/JCP_64.vtk",
        262385,
        "sha256:a3f3da0fa6bcabc95598996b8036e37d50b0dd34f3f635fd7269765358cb3443",
        _MR,
        "data/JCP_64.vtk",
    ),
    (
        "voxels/Mining_Truck_128.vtk",
        2097397,
        "sha256:54fa98bca16096d8cef283429aee7bb6c239f2cdfff7ffe5c78cc36c9aa20aed",
        _MR,
        "data/Mining_Truck_128.vtk",
    ),
    (
        "voxels/Mining_Truck_32.vtk",
        33008,
        "sha256:7ef7cc3f58b5292e3ed2b1a4bcc699243d263422e0588c0b5c8b127575a2614d",
        _MR,
        "data/Mining_Truck_32.vtk",
    ),
    (
        "voxels/Mining_Truck_64.vtk",
        262385,
        "sha256:2f3dff12739a1f5a20543de0d6996c3cee15fd47ab0b3a746ca91cdd5665fe33",
        _MR,
        "data/Mining_Truck_64.vtk",
    ),
    (
        "voxels/Scraper_128.vtk",
        2097397,
        "sha256:3aaa438bc1b23aedad190f0c1ae2e5d4383de2059da1d8fc970373d9af643302",
        _MR,
        "data/Scraper_128.vtk",
    ),
    (
        "voxels/Scraper_32.vtk",
        33008,
        "sha256:bdbd4f66f2b3b7956cb3da5527a8d112e2e4be8ffc6098253eac699adb6d6b9d",
        _MR,
        "data/Scraper_32.vtk",
    ),
    (
        "voxels/Scraper_64.vtk",
        262385,
        "sha256:c3c7868d4155db0815e665af7d44317065e82fdbf18473e3d397a9e90cca5937",
        _MR,
        "data/Scraper_64.vtk",
    ),
    (
        "voxels/bulldoser_128.vtk",
        2097397,
        "sha256:fdcf1f8c9d660ced76a437b108a272ebd82d826fcfe09c57c187517e82b5b074",
        _MR,
        "data/bulldoser_128.vtk",
    ),
    (
        "voxels/bulldoser_32.vtk",
        33008,
        "sha256:caac383f52085ba41620ecb9b265df1bfe09390209065bec60d8bf6535b88f27",
        _MR,
        "data/bulldoser_32.vtk",
    ),
    (
        "voxels/bulldoser_64.vtk",
        262385,
        "sha256:44a3d2f4337e025a037d624ac30ccf2d4069a536f6dfe98d73fb2016a513dc5a",
        _MR,
        "data/bulldoser_64.vtk",
    ),
    (
        "voxels/BMW_32.binvox",
        2032,
        "sha256:c63ddf5b5e2bf724f0e348e672d6efc38ec908ecb57423669e39601c6b6edbd7",
        _OCP,
        "resources/BMW_32.binvox",
    ),
    (
        "voxels/Digger_OBJ.binvox",
        1173,
        "sha256:b4f0757728d3b7ff98b2e467a04be60a296f12222d587b5d8e8fae2dde97800a",
        _OCP,
        "resources/Digger_OBJ.binvox",
    ),
    (
        "voxels/Lift_truck.binvox",
        1208,
        "sha256:21aae3c237eb3a8f63858940a3965ec62347a9d2a98ab98c64eef71e0e902c98",
        _OCP,
        "resources/Lift_truck.binvox",
    ),
    (
        "voxels/Mining_Truck.binvox",
        2999,
        "sha256:29309d7a086e67d666426bed4dc4d8a4f2ecb014ed72b972a1fc3c5049356900",
        _OCP,
        "resources/Mining_Truck.binvox",
    ),
    (
        "voxels/Wheel_Tractor_Scraper.binvox",
        1299,
        "sha256:df406fc6e7427457ed466cf1c5a0e340b6fba65106b50111836c734c445e1345",
        _OCP,
        "resources/Wheel_Tractor_Scraper.binvox",
    ),
    (
        "voxels/bulldoser_32.binvox",
        1396,
        "sha256:292da9f85f8f16b014ab070d9fbe0636cfe1682be45d600ee3c2187da9aa3713",
        _OCP,
        "resources/bulldoser_32.binvox",
    ),
    (
        "voxels/bulldoser_64.binvox",
        6688,
        "sha256:c9018f88885d98e3d9096e62f31df2d0eb9966128caa1bca48d1b63c28b22697",
        _OCP,
        "resources/bulldoser_64.binvox",
    ),
    (
        "voxels/crane.binvox",
        1002,
        "sha256:93a4a12a74e249823686a3bde8f5edd1230bb77dd398f2045a5ca29cdbbdf68b",
        _OCP,
        "resources/crane.binvox",
    ),
    (
        "meshes/bulldoser.obj",
        1271167,
        "sha256:b4c474edd9016cb6fea19f2b8f21e75c623e513997152e35895a72a683f65b1b",
        _MR,
        "data/bulldoser.obj",
    ),
    (
        "voxels/bulldoser_256.vtk",
        None,
        "gitblob:7107aa444600237c39e07c6f18e0bcb7041ddaa4",
        _MR,
        "data/bulldoser_256.vtk",
    ),
    ("voxels/JCP_256.vtk", None, "gitblob:647f07f350c02f02f209ae3bcfacfad87557c171", _MR, "data/JCP_256.vtk"),
    (
        "voxels/Mining_Truck_256.vtk",
        None,
        "gitblob:9dd8ba217bebd5addd0496bff11ecca83e6f3811",
        _MR,
        "data/Mining_Truck_256.vtk",
    ),
    ("voxels/Scraper_256.vtk", None, "gitblob:6fdad3b3d5296d6fbf4199772a239b7d2f45a541", _MR, "data/Scraper_256.vtk"),
    ("meshes/JCP.obj", None, "gitblob:e7f2867d332a68acf011249b1dcb4c2851439874", _MR, "data/JCP.obj"),
    ("meshes/Mining_Truck.obj", None, "gitblob:cf4baeedad2b5a81f30e3822384bd9fdea3c54df", _MR, "data/Mining_Truck.obj"),
    (
        "meshes/Wheel_Tractor_Scraper.obj",
        None,
        "gitblob:e2792daca037009a6e6e2052608de02992c28df7",
        _MR,
        "data/Wheel_Tractor_Scraper.obj",
    ),
]
FILES: dict[str, DataFile] = {f[0]: DataFile(*f) for f in _FILES}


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
    return checksum_of(Path(path), "sha256").split(":", 1)[1]


_verified: dict[tuple[str, int, int], bool] = {}


def verify(path: Path, entry: DataFile) -> bool:
    """Whether ``path`` holds exactly the published file (memoized per path, size, mtime)."""
    st = path.stat()
    key = (str(path), st.st_size, st.st_mtime_ns)
    if key not in _verified:
        if entry.size is not None and st.st_size != entry.size:
            _verified[key] = False
        else:
            _verified[key] = checksum_of(path, entry.checksum.split(":", 1)[0]) == entry.checksum
    return _verified[key]


class DataStore:
    """Finds (and if needed downloads) data files.

    search: folders to look in (default: :func:`cpo.paths.data_search_path`);
    cache: folder downloads go to (default: <cache>/data); download: allow downloading.
    """

    def __init__(
        self,
        search: list[Path] | None = None,
        cache: Path | None = None,
        download: bool = True,
        timeout_s: float = 60.0,
    ):
        self.cache = Path(cache) if cache is not None else cache_dir() / "data"
        self.search = list(search) if search is not None else data_search_path()
        if self.cache not in self.search:
            self.search.append(self.cache)
        self.download_allowed = download
        self.timeout_s = timeout_s

    def entry(self, name: str) -> DataFile:
        try:
            return FILES[name]
        except KeyError:
            raise DataUnavailableError(f"unknown data file {name!r}; known: {', '.join(sorted(FILES))}") from None

    def find(self, name: str) -> Path | None:
        """A verified local copy of ``name``, or None."""
        entry = self.entry(name)
        for folder in self.search:
            p = Path(folder) / name
            if p.is_file():
                if verify(p, entry):
                    return p
                if folder != self.cache:
                    raise DataUnavailableError(
                        f"{p} is not the published file {name} (its {entry.checksum.split(':')[0]} differs); "
                        f"replace it with {entry.url} or remove it"
                    )
        return None

    def path(self, name: str) -> Path:
        """A local, verified copy of data file ``name``, downloading it if needed."""
        found = self.find(name)
        if found is not None:
            return found
        if not self.download_allowed:
            raise DataUnavailableError(self._offline_message(name, "downloads are disabled"))
        return self._download(name)

    def _offline_message(self, name: str, reason: str) -> str:
        entry = self.entry(name)
        where = "\n  ".join(str(Path(f) / name) for f in self.search)
        return (
            f"data file {name} is not available ({reason}).\nDownload it from\n  {entry.url}\n"
            f"and put it at one of\n  {where}\nor set CPO_DATA_DIR to a folder holding {name}."
        )

    def _download(self, name: str) -> Path:
        entry = self.entry(name)
        target = self.cache / name
        target.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".part", dir=target.parent)
        try:
            with os.fdopen(fd, "wb") as out:
                try:
                    req = urllib.request.Request(entry.url, headers={"User-Agent": "cpo"})
                    with urllib.request.urlopen(req, timeout=self.timeout_s) as resp:
                        total = resp.length or entry.size
                        with progress(f"download {name}", total) as bar:
                            for block in iter(lambda: resp.read(1 << 16), b""):
                                out.write(block)
                                bar.advance(len(block))
                except (urllib.error.URLError, OSError, TimeoutError) as e:
                    raise DataUnavailableError(self._offline_message(name, f"download failed: {e}")) from None
            if checksum_of(Path(tmp), entry.checksum.split(":", 1)[0]) != entry.checksum:
                raise DataUnavailableError(
                    f"the download of {name} from {entry.url} does not match the published checksum "
                    f"{entry.checksum}; nothing was kept"
                )
            publish_mode(tmp)
            os.replace(tmp, target)
        finally:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(tmp)
        return target


def data_path(name: str) -> Path:
    """Shortcut: a verified local copy of data file ``name`` from the default store."""
    return DataStore().path(name)
