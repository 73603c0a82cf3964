"""The kernels' ``njit``: numba's, or, when numba is told to run the kernels as Python (``NUMBA_DISABLE_JIT`` set
to a non-zero integer before the first kernel module is imported), a decorator that returns the function itself,
as numba's does then, without importing numba.

``pinleg solve X Y`` with a closed-form method sets that variable for its one target: the kernels run as the same
Python code with the same answers, and the process does not pay for importing numba's compiler."""

from __future__ import annotations

import os
from typing import Any


def interpreted() -> bool:
    """Whether the kernels run as Python: ``NUMBA_DISABLE_JIT`` read as numba reads it (an integer, 0 if unset)."""
    value = os.environ.get("NUMBA_DISABLE_JIT", "").strip() or "0"
    try:
        return int(value) != 0
    except ValueError:
        return False


def _plain(*args: Any, **options: Any) -> Any:
    """``njit`` when the kernels run as Python: ``@njit`` and ``@njit(...)`` both give the function unchanged."""
    if len(args) == 1 and callable(args[0]) and not options:
        return args[0]
    return lambda function: function


if interpreted():
    njit = _plain
    #: ``njit`` options of a loop without reference counts (none apply when the kernels run as Python).
    NO_REFCOUNTS: dict[str, Any] = {}
else:
    from numba import njit
    from numba.core.cpu import CPUTargetOptions

    #: ``njit`` options of a loop without reference counts (:func:`~pinleg.kernels.planar.tip_errors_loop`, the
    #: LMDLS loop). ``_nrt`` is a private option of numba's CPU target: where a numba release lacks it, the loop
    #: compiles with the counts (same answers, slower).
    NO_REFCOUNTS = {"_nrt": False} if hasattr(CPUTargetOptions, "_nrt") else {}

__all__ = ["NO_REFCOUNTS", "interpreted", "njit"]
