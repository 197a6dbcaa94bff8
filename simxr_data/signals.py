"""SIGTERM handled as Ctrl-C is: an exception that unwinds the run, so that it cleans up.

A cluster scheduler, ``timeout`` or ``kill`` ends a process with SIGTERM, whose default
action ends Python at once: no ``finally`` runs, temporary files stay, workers are left to
their parent-death watchdogs, and nothing is said. :func:`sigterm_raises` makes SIGTERM
raise :class:`Terminated` in the main thread instead. It is a :class:`KeyboardInterrupt`,
so every clean-up that Ctrl-C gets (temporary files removed, workers stopped and reaped,
locks released) runs for it too; the command lines (:class:`~simxr_data.cli.base.SimxrGroup`)
print one line and exit 143 (128 + 15) for it, as they exit 130 for Ctrl-C
(:func:`was_terminated` also recognises a KeyboardInterrupt that a library raised in its
place). A second SIGTERM while the run cleans up is ignored (SIGKILL still ends it).
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator

EXIT_CODE = 128 + signal.SIGTERM  # 143, what a shell reports for a process ended by SIGTERM


class Terminated(KeyboardInterrupt):
    """The process received SIGTERM (raised by :func:`sigterm_raises`'s handler)."""


_RECEIVED = False  # a SIGTERM arrived inside sigterm_raises (libraries may re-raise it as KeyboardInterrupt)


def _raise_terminated(signum: int, frame) -> None:
    global _RECEIVED
    _RECEIVED = True
    signal.signal(signal.SIGTERM, signal.SIG_IGN)  # the clean-up that follows is not cut short
    raise Terminated()


def was_terminated(exc: BaseException) -> bool:
    """Whether the interruption ``exc`` came from SIGTERM: a :class:`Terminated`, or a plain
    KeyboardInterrupt that a library raised in its place (Ray's ``ray.get`` does) while a
    SIGTERM had arrived."""
    return isinstance(exc, Terminated) or _RECEIVED


@contextlib.contextmanager
def sigterm_raises() -> Iterator[None]:
    """SIGTERM raises :class:`Terminated` within the block (main thread only; elsewhere,
    where Python cannot set handlers, nothing changes). The previous handler is restored."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    global _RECEIVED
    _RECEIVED = False
    previous = signal.signal(signal.SIGTERM, _raise_terminated)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


__all__ = ["EXIT_CODE", "Terminated", "sigterm_raises", "was_terminated"]
