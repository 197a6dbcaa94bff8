"""One writer per output folder: an advisory lock held for the whole run.

Why: two runs writing one folder delete each other's temporary files, and two
runs with different arguments can leave shards of one under the index of the
other. ``render``, ``adt-shards``, ``import`` and ``fit-smpl`` therefore take
:func:`folder_lock` on their output folder first; a second run into the same
folder is refused at once with one line naming the holder's pid.

How: the ``filelock`` package's native lock (``flock`` on Unix) on
``DIR/.simxr.lock``, taken without waiting (``blocking=False``) and without its
soft-lock fallback, so that a lock is always one the kernel drops when the
holder's process ends, however it ends (``kill -9`` included): a lock never
outlives its run. The file holds the holder's pid and command (written as the
lock is taken). filelock leaves its lock file in place on release; this module
removes it while still locked, and a process that locked the file after it was
unlinked is told so by filelock and tries again. A folder the lock had to
create is removed again if the run left it empty (a failed start leaves
nothing behind).
"""

from __future__ import annotations

import contextlib
import errno
import os
from collections.abc import Iterator
from pathlib import Path

from filelock import FileLock, Timeout

from .errors import InputError

LOCK_NAME = ".simxr.lock"


#: the errors of a disk that cannot take what is written (full, quota, file-size limit, read-only, permission)
DISK_ERRNOS = (errno.ENOSPC, errno.EDQUOT, errno.EFBIG, errno.EROFS, errno.EACCES, errno.EPERM)


def os_problem(exc: OSError) -> str:
    """A short phrase for a file-system error (read-only, no space, permission...)."""
    if exc.errno == errno.ENOSPC:
        return "no space left on device"
    if exc.errno == errno.EROFS:
        return "read-only file system"
    if exc.errno in (errno.EACCES, errno.EPERM):
        return "not writable (permission denied)"
    if exc.errno == errno.EFBIG:
        return "file too large (file-size limit reached)"
    return exc.strerror or str(exc)


def _holder(path: Path) -> str:
    """Who holds the lock, as written in the lock file ("pid 123 (render)")."""
    try:
        text = path.read_text().split()
    except OSError:
        text = []
    if not text:
        return "another process"
    return f"pid {text[0]}" + (f" ({' '.join(text[1:])})" if len(text) > 1 else "")


def _acquire(folder: Path, command: str) -> FileLock:
    """Lock ``folder``'s lock file at once; returns the held lock (raises InputError if held)."""
    path = folder / LOCK_NAME

    def stamp(fd: int) -> None:  # who holds it, for the message of a refused second writer
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()} {command}\n".encode())

    lock = FileLock(path, blocking=False, fallback_to_soft=False, thread_local=False, on_acquired=stamp)
    for _ in range(100):  # a releasing holder may unlink the file between our open and our lock
        try:
            lock.acquire()
            return lock
        except Timeout:
            if path.exists():
                raise InputError(
                    folder,
                    f"{_holder(path)} is writing this folder; wait for it to finish or choose another output folder",
                ) from None
        except OSError as exc:
            raise InputError(folder, f"cannot write to the output folder: {os_problem(exc)}") from None
    raise InputError(folder, "could not lock the output folder")  # pragma: no cover


@contextlib.contextmanager
def folder_lock(folder: str | Path, command: str) -> Iterator[Path]:
    """Hold the write lock of ``folder`` (created if missing) for the ``with`` block.

    Raises :class:`InputError` at once if another process holds it (naming its pid)
    or if the folder cannot be created or written. On leaving, the lock file is
    removed, and the folder too if this call created it and it is empty.
    """
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise InputError(folder, "output exists and is not a folder")
    created: list[Path] = []
    for p in reversed([folder, *folder.parents]):
        if not p.exists():
            try:
                p.mkdir()
            except FileExistsError:
                continue
            except OSError as exc:
                raise InputError(folder, f"cannot create the output folder: {os_problem(exc)}") from None
            created.append(p)
    try:
        lock = _acquire(folder, command)
    except BaseException:
        _remove_empty(created)
        raise
    try:
        yield folder
    finally:
        with contextlib.suppress(OSError):  # while still locked: a waiter that opened it sees the unlink
            (folder / LOCK_NAME).unlink()
        lock.release()
        _remove_empty(created)


def _remove_empty(created: list[Path]) -> None:
    """Remove the folders a lock created (innermost first) where they are empty."""
    for p in reversed(created):
        try:
            p.rmdir()
        except OSError:
            return


__all__ = ["LOCK_NAME", "folder_lock", "os_problem"]
