"""Atomic file and folder writes: write to a temporary sibling, then rename."""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import stat
import tempfile
from collections.abc import Iterator
from pathlib import Path

from cpo.core.errors import InputError


def _read_umask() -> int:
    """The process's umask, read once at import (setting it to read it is not thread-safe)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


_UMASK = _read_umask()


def publish_mode(path: str | os.PathLike, directory: bool = False) -> None:
    """Give a temporary file (0600) or folder (0700) the mode a normally created one has."""
    os.chmod(path, (0o777 if directory else 0o666) & ~_UMASK)


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Write ``data`` to ``path`` so that readers see the old file or the whole new one. A
    symbolic link is written through (its target is replaced, the link stays); an existing
    file keeps its mode; a path that is not a regular file (a folder, a device, a pipe) is
    refused rather than replaced."""
    path = Path(path)
    if path.is_symlink():
        path = path.resolve()
    mode = None
    if path.exists():
        st = os.stat(path)
        if not stat.S_ISREG(st.st_mode):
            what = "a folder" if stat.S_ISDIR(st.st_mode) else "not a regular file (a device, a pipe or a socket)"
            raise InputError(f"{path}: {what}; cpo writes its files only as regular files")
        mode = stat.S_IMODE(st.st_mode)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        if mode is None:
            publish_mode(tmp)
        else:
            os.chmod(tmp, mode)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
    return path


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    return atomic_write_bytes(path, text.encode("utf-8"))


FAULT_ENV = "CPO_FAULT"  # a test's fault injection: the name of the point where the process is killed


def fault_point(name: str) -> None:
    """Kill this process (SIGKILL: nothing is cleaned up) when the environment's CPO_FAULT
    names this point: how the tests hit the windows between a write and its rename."""
    if os.environ.get(FAULT_ENV) == name:
        os.kill(os.getpid(), signal.SIGKILL)


@contextlib.contextmanager
def atomic_directory(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary folder that replaces ``path`` when the block ends without error.

    On error the temporary folder is removed and ``path`` is left as it was.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent))
    try:
        yield tmp
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    publish_mode(tmp, directory=True)
    fault_point("atomic-directory:written")
    old = None
    if path.exists():
        old = Path(tempfile.mkdtemp(prefix=f".{path.name}.", suffix=".old", dir=path.parent))
        os.rmdir(old)
        os.replace(path, old)
        fault_point("atomic-directory:old-moved")
    try:
        os.replace(tmp, path)
    except BaseException:
        if old is not None:
            os.replace(old, path)
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def reserve(folder: str | os.PathLike, stem: str, suffix: str, limit: int = 10_000) -> Path:
    """A new file ``folder/stem<suffix>`` (or ``stem-2<suffix>``, ``stem-3<suffix>``, ...),
    created empty and exclusively, so that runs started in the same second (two processes,
    two threads) never get the same name; an atomic write then fills it."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    for k in range(1, limit + 1):
        path = folder / (f"{stem}{suffix}" if k == 1 else f"{stem}-{k}{suffix}")
        try:
            fd = os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o666)
        except FileExistsError:
            continue
        os.close(fd)
        return path
    raise FileExistsError(f"{folder}: {limit} files named {stem}*{suffix} exist already")


def owned_prefix(stem: str) -> str:
    """A temporary name's prefix that names its owner, ``<stem><host>-<pid>-``, so that a
    later run can tell a leftover of a killed process (:func:`remove_orphans`)."""
    host = "".join(c if c.isalnum() else "_" for c in os.uname().nodename)[:32]
    return f"{stem}{host}-{os.getpid()}-"


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's process
        return True
    return True


def remove_orphans(folder: str | os.PathLike, stem: str, suffix: str = "") -> list[Path]:
    """Remove the files and folders ``folder/<stem><host>-<pid>-*<suffix>`` that this host's
    processes left when they were killed (their pid no longer runs); returns what was
    removed. Names of other hosts, of running processes and of other shapes stay."""
    folder = Path(folder)
    host = owned_prefix("")[: -len(f"{os.getpid()}-")]
    removed = []
    try:
        candidates = list(folder.glob(f"{stem}*{suffix}"))
    except OSError:
        return removed
    for p in candidates:
        rest = p.name[len(stem) :]
        if not rest.startswith(host):
            continue
        pid_text = rest[len(host) :].split("-", 1)[0]
        if not pid_text.isdigit() or _alive(int(pid_text)):
            continue
        with contextlib.suppress(OSError):
            if p.is_dir() and not p.is_symlink():
                shutil.rmtree(p)
            else:
                p.unlink()
            removed.append(p)
    return removed
