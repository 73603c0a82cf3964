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
"""

from __future__ import annotations

import sys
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
