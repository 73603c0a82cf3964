"""Ctrl-C that is never lost.

Python turns SIGINT into a ``KeyboardInterrupt`` raised at the next bytecode the main thread runs. When that
bytecode is inside a callback from C (numba's compiler calls back into Python through ctypes while it writes its
disk cache), the exception cannot travel up: Python reports it to :data:`sys.unraisablehook` ("Exception ignored
on calling ctypes callback function") and the program carries on as if no key had been pressed. A command would
then finish its work and replace an earlier run that the user meant to keep.

:func:`keeping_interrupts` installs a hook that remembers such an interrupt (and prints nothing for it);
:func:`check` raises it again. The points that commit work (a file's rename, a run folder's swap) call
:func:`check` first, so an interrupted command leaves nothing half done behind.

An interrupt that lands while C code runs can also come out as a ``SystemError`` ("returned a result with an
exception set") whose cause is the ``KeyboardInterrupt``: numba loading a kernel from its disk cache is one such
place. :func:`is_interrupt` tells such an error from a real one.

A ``KeyboardInterrupt`` that leaves code run from a string (``exec``/``eval`` of source text, which
``collections.namedtuple`` and ``dataclasses`` do for every class they make, hundreds of times while numba is
imported) makes CPython note an unhandled interrupt, and catching the exception later does not undo the note: at
the end of ``python -m pinleg.app.cli`` (``Py_RunMain``) the interpreter then resets SIGINT to its default and
kills itself with it, whatever status the command returned (-2 in :mod:`subprocess`; a shell shows 130 either
way). A front end that handles an interrupt calls :func:`handled`, which clears that note, inside
:func:`ignoring`, so that a second Ctrl-C does not cut its report short.
"""

from __future__ import annotations

import signal
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager

_lost: list[BaseException] = []


def _hook(previous):
    def hook(unraisable) -> None:
        if unraisable.exc_type is not None and issubclass(unraisable.exc_type, KeyboardInterrupt):
            _lost.append(unraisable.exc_value or KeyboardInterrupt())
        else:
            previous(unraisable)

    return hook


@contextmanager
def keeping_interrupts() -> Iterator[None]:
    """Within the block, a ``KeyboardInterrupt`` swallowed by a C callback is kept for :func:`check`."""
    previous = sys.unraisablehook
    sys.unraisablehook = _hook(previous)
    try:
        yield
    finally:
        sys.unraisablehook = previous
        _lost.clear()


def check() -> None:
    """Raise ``KeyboardInterrupt`` if one was swallowed since the last check (see :func:`keeping_interrupts`)."""
    if _lost:
        _lost.clear()
        raise KeyboardInterrupt


def is_interrupt(exc: BaseException) -> bool:
    """Whether ``exc`` is a ``KeyboardInterrupt`` or an error that a ``KeyboardInterrupt`` caused (its chain of
    ``__cause__`` / ``__context__``, e.g. the ``SystemError`` of a C function interrupted by Ctrl-C)."""
    seen: set[int] = set()
    link: BaseException | None = exc
    while link is not None and id(link) not in seen:
        if isinstance(link, KeyboardInterrupt):
            return True
        seen.add(id(link))
        link = link.__cause__ or link.__context__
    return False


def handled() -> None:
    """Tell the interpreter that the interrupt was handled: the process then exits with the status the command
    returns. CPython clears its unhandled-interrupt note (see the module's docstring) each time it starts to run
    code from a string; running the empty module does only that."""
    exec("", {})


@contextmanager
def ignoring() -> Iterator[None]:
    """Within the block, SIGINT is ignored (a second Ctrl-C while an interrupted command cleans up and reports is
    dropped); the previous handler is restored after. Outside the main thread, or when the handler is not one
    Python set, the block runs unchanged."""
    previous = signal.getsignal(signal.SIGINT) if threading.current_thread() is threading.main_thread() else None
    if previous is None:
        yield
        return
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
