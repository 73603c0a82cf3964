"""The one integer test behind every count and seed check (each caller raises its own error, naming the value)."""

from __future__ import annotations

import numpy as np


def is_count(value, minimum: int = 0) -> bool:
    """Whether ``value`` is an integer (Python's or numpy's; a bool is refused, though Python counts it one)
    that is >= ``minimum``."""
    return isinstance(value, (int, np.integer)) and not isinstance(value, bool) and bool(value >= minimum)
