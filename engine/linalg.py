"""Typed wrappers of the few numpy linear-algebra calls on the hot path.

numpy's stubs type ``np.linalg.solve`` as returning ``floating[Any]``; the engine works in
float64 throughout, so these wrappers state that once instead of casting at every call.
"""

from __future__ import annotations

from typing import cast

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


def solve(a: Array, b: Array) -> Array:
    """x with a·x = b (a square, non-singular)."""
    return cast(Array, np.linalg.solve(a, b))
