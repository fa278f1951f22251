"""Leftovers of killed runs are cleaned by the next run: a build's .tmp/.old folders (also on
a cache hit), orphaned temporary files of this host's dead processes, stale lock files."""

import fcntl
import os
import subprocess
import sys
import threading
import time

import cpo
from cpo.core.atomic import owned_prefix, remove_orphans
from cpo.instances.build import _lock, _remove_stale_locks


def _dead_pid() -> int:
    return int(subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True).stdout)


def test_orphans_of_dead_processes_only(tmp_path):
    host = owned_prefix("").rsplit("-", 2)[0]
    dead = tmp_path / f".visibility-parts-{host}-{_dead_pid()}-x1"
    dead.mkdir()
    (dead / "block.npz").write_bytes(b"1")
    alive = tmp_path / f"{owned_prefix('.visibility-parts-')}x2"
    alive.mkdir()
    foreign = tmp_path / ".visibility-parts-elsewhere-1-x3"
    foreign.mkdir()
    odd = tmp_path / ".visibility-parts-abc"
    odd.mkdir()
    assert remove_orphans(tmp_path, ".visibility-parts-") == [dead]
    assert not dead.exists() and alive.exists() and foreign.exists() and odd.exists()


def test_a_killed_builds_old_copy_goes_on_the_next_cache_hit(tmp_path, monkeypatch):
    monkeypatch.setenv("CPO_INSTANCE_DIR", str(tmp_path))
    cpo.instance("dozer")
    left = tmp_path / ".dozer.ab12cd34.old"  # what atomic_directory leaves when killed mid-swap
    left.mkdir()
    (left / "visibility.parquet").write_bytes(b"old")
    tmp = tmp_path / ".dozer.zz99yy88.tmp"
    tmp.mkdir()
    other = tmp_path / ".car-S.ab12cd34.old"  # another folder's: not this build's to remove
    other.mkdir()
    cpo.instance("dozer")  # a cache hit
    assert not left.exists() and not tmp.exists() and other.exists()


def test_stale_lock_files_are_removed_but_not_held_ones(tmp_path):
    (tmp_path / "kept").mkdir()
    with _lock(tmp_path, "kept"):
        pass
    with _lock(tmp_path, "gone"):
        pass
    locks = tmp_path / ".locks"
    held = open(locks / "busy.lock", "a")  # noqa: SIM115 - held below
    fcntl.flock(held, fcntl.LOCK_EX)
    try:
        _remove_stale_locks(tmp_path)
        names = sorted(p.name for p in locks.iterdir())
        assert names == ["busy.lock", "kept.lock"]
    finally:
        fcntl.flock(held, fcntl.LOCK_UN)
        held.close()


def _opened(path) -> int:
    """How many of this process's file descriptors refer to ``path``."""
    n = 0
    for fd in os.listdir("/proc/self/fd"):
        try:
            n += os.readlink(f"/proc/self/fd/{fd}") == str(path)
        except OSError:
            continue
    return n


def test_a_lock_unlinked_while_waiting_is_taken_afresh(tmp_path):
    """A builder that opened the lock file just before it was unlinked and replaced must not
    hold the old inode while another holds the new one: it waits for the new file."""
    path = tmp_path / ".locks" / "a.lock"
    path.parent.mkdir()
    first = open(path, "a")  # noqa: SIM115 - the current holder
    fcntl.flock(first, fcntl.LOCK_EX)
    entered = threading.Event()

    def builder():
        with _lock(tmp_path, "a"):
            entered.set()

    t = threading.Thread(target=builder, daemon=True)
    t.start()
    for _ in range(2000):  # until the builder has opened the file (and waits in flock)
        if _opened(path) >= 2:
            break
        time.sleep(0.005)
    os.unlink(path)
    second = open(path, "a")  # noqa: SIM115 - a new holder of the new file
    fcntl.flock(second, fcntl.LOCK_EX)
    fcntl.flock(first, fcntl.LOCK_UN)
    first.close()
    assert not entered.wait(0.5)  # the old inode is free, but the name now belongs to the new one
    fcntl.flock(second, fcntl.LOCK_UN)
    second.close()
    assert entered.wait(30)
    t.join(30)
