"""Array helpers the core shares."""

from __future__ import annotations

import numpy as np


def read_only(array: np.ndarray) -> np.ndarray:
    """``array`` made read-only in place and returned: the arrays of frozen results cannot change
    under them."""
    array.flags.writeable = False
    return array
