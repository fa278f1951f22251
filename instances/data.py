"""Public data: where to find a local copy, and how to download and verify it.

Two collections: the thesis's voxel grids and meshes, named by their path in the
thesis-data layout (``voxels/JCP_32.vtk``, ``meshes/bulldoser.obj``), and J. E. Beasley's
OR-Library set-cover files (``orlib-scp/scp41.txt``; the public copy in
pinam45/USCP_instances, pinned to one commit). A file is looked up in each folder of
:func:`cpo.core.paths.data_search_path` (``CPO_DATA_DIR``, the cache, ``../shared/thesis-data``
and ``../shared/benchmarks`` beside a checkout); otherwise it is downloaded from its public
origin into the cache, with a progress bar, and verified against the checksum of the
published file (sha256, or the git blob id for the files too large for the shared copy).
Nothing here is data: only names, sizes and checksums.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
import urllib.error
import urllib.request
from dataclasses import dataclass
from pathlib import Path

from cpo.core.atomic import owned_prefix, publish_mode, remove_orphans
from cpo.core.checksum import checksum_of
from cpo.core.errors import DataUnavailableError
from cpo.core.paths import cache_dir, data_search_path
from cpo.core.progress import progress

MAX_DOWNLOAD = 4 * 2**30  # a file of unknown size is refused beyond this
_MR = "AnirudhPuligandla/multi-resolution-optimal-camera-placement"
_OCP = "AnirudhPuligandla/optimal-camera-placement"
_USCP = "pinam45/USCP_instances"
_USCP_COMMIT = "63f47d103df49dca061539e99a05aea363d301ed"  # the OR-Library backup, byte for byte


@dataclass(frozen=True)
class DataFile:
    """name: path in the data layout; size: bytes (None if unknown); checksum:
    "sha256:<hex>" or "gitblob:<sha1 of 'blob <size>\\0' + bytes>"; origin repo and path."""

    name: str
    size: int | None
    checksum: str
    repo: str
    path: str
    ref: str = "HEAD"

    @property
    def url(self) -> str:
        base = os.environ.get("CPO_DATA_URL")
        if base:
            return base.rstrip("/") + "/" + self.name
        return f"https://raw.githubusercontent.com/{self.repo}/{self.ref}/{self.path}"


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
# OR-Library set cover (Beasley; sets 4-6, A-E, NRE-NRH, CLR, CYC): file, bytes, sha256
_ORLIB = [
    ("scp41.txt", 20562, "85788fe18b2af8034fea25619a8ce0e8db1c870935854f73d9be4bb721ae445e"),
    ("scp42.txt", 20428, "08094a5dda03cdc4975e5750978131f45462645ff1f44abd0816c05cf706edd7"),
    ("scp43.txt", 20401, "19e94d9825584b00fb795af2bd3cd17d1e21966ad75c563c8b936da8b83c4105"),
    ("scp44.txt", 20531, "253cc2e40df68757edb97b272d4b844000297b40894532bd85e33e2e045a6c68"),
    ("scp45.txt", 20262, "05ddb202c92a26623036486fadd089f73d5ec0ce8cfc262ca44f17a3b9de8863"),
    ("scp46.txt", 20855, "465c0a82beed8789cf0ae6104c035925d4539b6967956428cd8fbafe65a1c316"),
    ("scp47.txt", 20149, "74bcc2f3544a37c4ef0f18cce72285a665137e9b509fb48e8ab1be581c10a9db"),
    ("scp48.txt", 20554, "5c1137889bc04ea982f21ce9783c16fb88092d628fd9fe739150821cc03f3be8"),
    ("scp49.txt", 20355, "4239aa79093ee7cb00ec2958ad5f6e092b0f099742cbd2822bd8ad9177c18c79"),
    ("scp410.txt", 20123, "d10d8531380a005299a4dce4c08a77c11568cdbd484a0ccf1da3a3e7c65b5187"),
    ("scp51.txt", 44155, "c97d8cb7b00e8528efb9114565c02292fd5efa147ce4bf8e6208df843d1a60f8"),
    ("scp52.txt", 44205, "070585918b02d5eee078b03373b6cc4e6d5b1643da06e4b18a3f06963cd1f1b0"),
    ("scp53.txt", 44312, "15bf4cdf3e88040b11f9991389c5285001fa665f8a22fc1b17f30a9616a8131a"),
    ("scp54.txt", 43921, "ff32fd1cb0eadd2f056a5eb7b08ba60934253ef2546b449159d5c379d7c803ab"),
    ("scp55.txt", 43595, "939e60400a50bd9ca400e90242e5d9085fa7350a74c8827ecc328dfc74f84395"),
    ("scp56.txt", 44197, "1cbb7f77759117fb18c15be5c6b1f79dbf85999ed1f98ba6710b5db82d8e04c9"),
    ("scp57.txt", 44615, "f953675a5252b8108cf438307eefc95edab69ff057bbc4fc601e02b9ff60e51f"),
    ("scp58.txt", 43835, "23868d4492a4dc1d8879d20fff14aecfe0bbe9181515395a4ad175f69502fbaa"),
    ("scp59.txt", 43637, "cc8bf6b4f4f56ac076041e2f28578e25438bb6de19d32c57432f28de2d255d96"),
    ("scp510.txt", 44238, "e7d521e4d2df266cb80d87d9f43604bac0805d2bb634b959b21a2f934cb32e87"),
    ("scp61.txt", 44209, "1c3ac390aded677808d035c79f67b4e53f267b4834d534945d4ab80f8ac3d31b"),
    ("scp62.txt", 44884, "d496833a8234fb5fd2b091f87d72e40bba573b4bd3c2dc321930f2a0b8604500"),
    ("scp63.txt", 44531, "312a97df057b8a9059dbd8c057b41a1506af2a809dd14daafeae61c984062fa6"),
    ("scp64.txt", 44318, "8503f1cc32c8641b0ece857518131b973bf79708a41efcd4d3368a2c5d93921c"),
    ("scp65.txt", 44657, "cd7deeaf475aacc8997c10337a2a7005d7e5c4eb3d9d6b6a71daf9799c6c2eca"),
    ("scpa1.txt", 97110, "e47f63dcaf249b141396a0ad9dbb34ace7b97de3d5554907e0bbf5389a5bf39d"),
    ("scpa2.txt", 97016, "e8fd17b3e0e505c905531d561f4f594a592d23963fb4bff4115fcf0e58b307de"),
    ("scpa3.txt", 97052, "f94819f246404fec3e84ea05c04dacca271a1c8f93cfb2dc398dd693d9eda7a9"),
    ("scpa4.txt", 97021, "bee46166d53b16141d0148cbe25b16da358bb0de8b7b2ae935c70a302cd481d3"),
    ("scpa5.txt", 97012, "676c40fc9a984507922345cefb59a6b1f5ff42256e8913e4d470d151eb625255"),
    ("scpb1.txt", 225212, "301b3235b29af5e20f4f4478d5e0f8a472ade9139495fb74d8a9c70811c91fc1"),
    ("scpb2.txt", 225038, "d89600b2f4c6300199063aa84346e537819e2ff7837873e911ba2fdeefd059ff"),
    ("scpb3.txt", 225263, "fb76451bf349d1ecdbcfad1dbf12902e901a306b5caa9be78095ea7860cb0924"),
    ("scpb4.txt", 225215, "2af8da888923351f192fc7b604e8b3aca58fdb7b65dfa9660a824669742b6e22"),
    ("scpb5.txt", 225198, "ba760cb95a5294a4b64f8fbddb67f4030833f89817c869d64d94208d4b1a72cf"),
    ("scpc1.txt", 170051, "2edb7c60a7b237184d2d1bd2e0548626e7cb68274fb5ed8729ff3c96274f30b4"),
    ("scpc2.txt", 169702, "e5eee8ff791b3cef6d798d22de4adef0c29ace58c956557c9ac57e2366f04b4c"),
    ("scpc3.txt", 169682, "ee57a67bdedf79cd8fd4db862d5c24534a29ce485b11a67d18e07107bdf2e515"),
    ("scpc4.txt", 169724, "50f6664962ab5310c0f69cd1c7279da4a8df6ababe6b1ff8af6817e44d606b6c"),
    ("scpc5.txt", 169664, "964524c45719d928d9f8f78da721e118c8cd5ca3e8406b25e74e7499bb9911ac"),
    ("scpd1.txt", 404191, "df385a06892e9c72f70555a08187407d38322a7b2a4a0ef8c7f8c5b0cf72a9f5"),
    ("scpd2.txt", 404045, "d7f1f02605500b679842e5c83d90dd30caee92fa4384bee4940d9719c63e6be2"),
    ("scpd3.txt", 404398, "e22e632b7392bf13dc7cf322130a7ab1239b0bcbfda511856d81fb73ecd99ee4"),
    ("scpd4.txt", 403746, "735a292f127584092bdb62941e042f44cbf7c93d8d9c7468d6a97c9d5548ccb0"),
    ("scpd5.txt", 403952, "52aa055bd3ef900a451a7c665e72677dc989010e12287edca1ee4bf9550fa1b7"),
    ("scpe1.txt", 20221, "c04388428fd4050661d9a14e2beb50bc3fc203856a0cab2a782c3ea751da6246"),
    ("scpe2.txt", 20588, "4f8cc3b46794583980f3ba8a0d1ba4ec8a7ce8e0e08553caa4c49f7221d41c8c"),
    ("scpe3.txt", 20679, "b314906d85d852a2dbff9b6b536b44720c22b7d0fc7039d37a722ed3f5ba700b"),
    ("scpe4.txt", 20329, "dddeb72f933467237223f2fbd35abca659f1fe22bf4abfbd36d649ce16d4e236"),
    ("scpe5.txt", 20590, "c45d19716391da9500acbc6f36ea76efbbc48407aee681723140538c95acdf38"),
    ("scpclr10.txt", 51720, "7ae9fa82a59ca6d411cf179ef3541183c4c18c03bac0a18fb81814536563a441"),
    ("scpclr11.txt", 167247, "4de5c8fa47124988b35839eeaee3b67a6f28b24159a3db854826e29298673847"),
    ("scpclr12.txt", 511915, "10f228f4419bdc4b2a698289b58509606a92c222ec2612234970e39e02fa528d"),
    ("scpcyc06.txt", 5167, "d92472193b3eb69ce675941da0a4a6a4c5a7d31f6d2b4e1ff7815d4d298011d5"),
    ("scpcyc07.txt", 15119, "0b358ecba9227bb2e942f9b4edf9a6c557483df6157b5aa2b73e4e4882f020e3"),
    ("scpcyc08.txt", 41076, "89a8a298d01cb8a87597cc15b7498ed2e0066ca0a8bdb87a37f897488adda504"),
    ("scpcyc09.txt", 115957, "7a1e374bcf61ab77bf3913738f0fcd01a4cf0d13912a3a6005bc9db85fc774b0"),
    ("scpcyc10.txt", 300665, "0f53dc9cd09c16ee3e11e01313be0ea209b81832658770a1f2d35e267b5d46e7"),
    ("scpcyc11.txt", 758161, "77f9b41b62caa047b1d99dac1cb87f77c11ac0acd8bafb59a45fc0fe65ee80d4"),
]
_FILES += [(f"orlib-scp/{f}", b, f"sha256:{h}", _USCP, f"OR-Library/{f}", _USCP_COMMIT) for f, b, h in _ORLIB]
FILES: dict[str, DataFile] = {f[0]: DataFile(*f) for f in _FILES}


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

    search: folders to look in (default: :func:`cpo.core.paths.data_search_path`);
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

    @staticmethod
    def _too_big(name: str, url: str, got: int, cap: int) -> str:
        return (
            f"the download of {name} from {url} is larger than the published {cap:,} bytes "
            f"(at least {got:,}); stopped, nothing was kept"
        )

    def _download(self, name: str) -> Path:
        entry = self.entry(name)
        target = self.cache / name
        target.parent.mkdir(parents=True, exist_ok=True)
        remove_orphans(target.parent, f".{target.name}.", ".part")  # a killed download's leftovers
        fd, tmp = tempfile.mkstemp(prefix=owned_prefix(f".{target.name}."), suffix=".part", dir=target.parent)
        try:
            with os.fdopen(fd, "wb") as out:
                try:
                    req = urllib.request.Request(entry.url, headers={"User-Agent": "cpo"})
                    with urllib.request.urlopen(req, timeout=self.timeout_s) as resp:
                        total = resp.length or entry.size
                        cap = entry.size if entry.size is not None else MAX_DOWNLOAD
                        if resp.length is not None and resp.length > cap:
                            raise DataUnavailableError(self._too_big(name, entry.url, resp.length, cap))
                        written = 0
                        with progress(f"download {name}", total) as bar:
                            for block in iter(lambda: resp.read(1 << 16), b""):
                                written += len(block)
                                if written > cap:
                                    raise DataUnavailableError(self._too_big(name, entry.url, written, cap))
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
