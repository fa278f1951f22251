"""Finding and downloading the thesis data: tested against a local HTTP server."""

import functools
import http.server
import shutil
import socket
import threading
from pathlib import Path

import pytest

from cpo.core.checksum import checksum_of
from cpo.core.errors import DataUnavailableError
from cpo.instances.data import FILES, DataStore


@pytest.fixture
def served(tmp_path):
    """Serve a folder over HTTP on localhost; yields (folder, base URL)."""
    root = tmp_path / "www"
    root.mkdir()
    handler = functools.partial(http.server.SimpleHTTPRequestHandler, directory=str(root))
    handler.log_message = lambda *a, **k: None
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    server.handle_error = lambda *_a: None  # a client that stops reading (a capped download) is no error here
    t = threading.Thread(target=server.serve_forever, daemon=True)
    t.start()
    yield root, f"http://127.0.0.1:{server.server_address[1]}"
    server.shutdown()
    server.server_close()


def _source(data_file, name: str) -> Path:
    return data_file(name)


@pytest.mark.parametrize("name", ["voxels/JCP_32.vtk", "orlib-scp/scp41.txt"])
def test_download_verify_and_cache(name, served, tmp_path, monkeypatch, data_file):
    root, url = served
    folder = name.split("/")[0]
    (root / folder).mkdir()
    shutil.copy(_source(data_file, name), root / name)
    monkeypatch.setenv("CPO_DATA_URL", url)
    cache = tmp_path / "cache"
    store = DataStore(search=[], cache=cache)
    assert store.find(name) is None
    p = store.path(name)
    assert p == cache / name and checksum_of(p, "sha256") == FILES[name].checksum
    (root / name).unlink()  # the server no longer has it: the cache answers
    assert DataStore(search=[], cache=cache).path(name) == p
    assert [f.name for f in (cache / folder).iterdir()] == [name.split("/")[1]]


def test_checksum_mismatch_keeps_nothing(served, tmp_path, monkeypatch, data_file):
    root, url = served
    name = "voxels/Scraper_32.vtk"
    (root / "voxels").mkdir()
    data = bytearray(_source(data_file, name).read_bytes())
    data[-1] ^= 0xFF
    (root / name).write_bytes(bytes(data))
    monkeypatch.setenv("CPO_DATA_URL", url)
    cache = tmp_path / "cache"
    with pytest.raises(DataUnavailableError, match="does not match the published checksum"):
        DataStore(search=[], cache=cache).path(name)
    assert [p for p in cache.rglob("*") if p.is_file()] == []


def test_offline_message(tmp_path, monkeypatch):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]  # closed again: nobody listens there
    monkeypatch.setenv("CPO_DATA_URL", f"http://127.0.0.1:{port}")
    store = DataStore(search=[tmp_path / "mine"], cache=tmp_path / "cache", timeout_s=5)
    with pytest.raises(DataUnavailableError) as e:
        store.path("voxels/bulldoser_256.vtk")
    msg = str(e.value)
    assert "download failed" in msg and f"127.0.0.1:{port}/voxels/bulldoser_256.vtk" in msg
    assert str(tmp_path / "mine" / "voxels" / "bulldoser_256.vtk") in msg and "CPO_DATA_DIR" in msg
    with pytest.raises(DataUnavailableError, match="downloads are disabled"):
        DataStore(search=[], cache=tmp_path / "cache", download=False).path("voxels/JCP_32.vtk")


def test_local_folder_first_and_corrupt_copy_refused(tmp_path, data_file):
    name = "voxels/bulldoser_32.vtk"
    mine = tmp_path / "mine"
    (mine / "voxels").mkdir(parents=True)
    shutil.copy(_source(data_file, name), mine / name)
    assert DataStore(search=[mine], cache=tmp_path / "c").path(name) == mine / name
    (mine / name).write_bytes(b"# vtk DataFile Version 3.0\n")
    with pytest.raises(DataUnavailableError, match="is not the published file"):
        DataStore(search=[mine], cache=tmp_path / "c").path(name)


def test_git_blob_checksum(tmp_path):
    p = tmp_path / "empty"
    p.write_bytes(b"")
    assert checksum_of(p, "gitblob") == "gitblob:e69de29bb2d1d6434b8b29ae775ad8c2e48c5391"  # git hash-object
    p.write_bytes(b"hello\n")
    assert checksum_of(p, "gitblob") == "gitblob:ce013625030ba8dba906f756967f9e9ca394464a"


def test_manifest_of_the_shared_copy_matches(shared_file):
    """Every file the shared copy lists in its MANIFEST has the checksum cpo expects."""
    import csv

    manifest = shared_file("thesis-data/MANIFEST.csv")
    rows = list(csv.DictReader(manifest.open()))
    assert len(rows) >= 21
    for r in rows:
        assert FILES[r["file"]].checksum == "sha256:" + r["sha256"]
        assert FILES[r["file"]].size == int(r["bytes"])
    for r in csv.DictReader(shared_file("thesis-data/NOT_INCLUDED.csv").open()):
        entry = next(f for f in FILES.values() if f.path == r["origin_path"])
        assert entry.checksum == "gitblob:" + r["git_blob_sha1"]


def test_orlib_checksums_match_the_shared_table(shared_file):
    """The OR-Library entries carry the sizes and sha256 of the published files."""
    import csv

    rows = [r for r in csv.DictReader(shared_file("benchmarks/orlib-scp/known_values.csv").open())]
    plain = [r for r in rows if not r["file"].endswith(".gz")]
    assert len(plain) >= 50
    for r in plain:
        e = FILES[f"orlib-scp/{r['file']}"]
        assert (e.checksum, e.size) == ("sha256:" + r["sha256_uncompressed"], int(r["bytes_uncompressed"]))
        assert e.url.endswith(f"/{e.ref}/OR-Library/{r['file']}") and len(e.ref) == 40


def test_a_collection_name_fetches_every_file_in_it(served, tmp_path, monkeypatch, data_file, capsys):
    from cpo.cli import main

    root, url = served
    (root / "orlib-scp").mkdir()
    want = sorted(n for n in FILES if n.startswith("orlib-scp/scp4"))
    for n in want:
        shutil.copy(data_file(n), root / n)
    monkeypatch.setenv("CPO_DATA_URL", url)
    monkeypatch.setenv("CPO_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setenv("CPO_DATA_DIR", str(tmp_path / "none"))
    monkeypatch.setattr("cpo.core.paths.checkout_root", lambda: None)  # no ../shared: everything is downloaded
    assert main(["data", "fetch", "orlib-scp/scp4"]) == 2  # not a collection: an unknown file
    assert "unknown data file" in capsys.readouterr().err
    for n in want:  # the collection's files one by one, then as a whole from the cache
        assert main(["data", "fetch", n]) == 0
    capsys.readouterr()
    assert main(["data", "where", "orlib-scp"]) == 0
    out = capsys.readouterr().out
    assert all(str(tmp_path / "cache" / "data" / n) in out for n in want)


def test_a_download_larger_than_published_is_stopped(served, tmp_path, monkeypatch):
    """A server sending more than the catalog's size: stopped at the size, nothing kept."""
    root, url = served
    name = "voxels/JCP_32.vtk"
    (root / "voxels").mkdir()
    (root / name).write_bytes(b"x" * (FILES[name].size + 100_000))
    monkeypatch.setenv("CPO_DATA_URL", url)
    cache = tmp_path / "cache"
    with pytest.raises(DataUnavailableError, match="larger than the published"):
        DataStore(search=[], cache=cache).path(name)
    assert [p for p in cache.rglob("*") if p.is_file()] == []


def test_a_killed_downloads_part_file_is_removed_by_the_next(served, tmp_path, monkeypatch, data_file):
    import subprocess
    import sys

    from cpo.core.atomic import owned_prefix

    root, url = served
    name = "voxels/JCP_32.vtk"
    (root / "voxels").mkdir()
    shutil.copy(data_file(name), root / name)
    monkeypatch.setenv("CPO_DATA_URL", url)
    cache = tmp_path / "cache"
    (cache / "voxels").mkdir(parents=True)
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    pid = int(dead.stdout)  # a process that has ended
    host = owned_prefix("").rsplit("-", 2)[0]
    left = cache / "voxels" / f".JCP_32.vtk.{host}-{pid}-abc.part"
    left.write_bytes(b"half a download")
    other_host = cache / "voxels" / ".JCP_32.vtk.otherhost-1-abc.part"
    other_host.write_bytes(b"not ours")
    DataStore(search=[], cache=cache).path(name)
    assert not left.exists() and other_host.exists()
