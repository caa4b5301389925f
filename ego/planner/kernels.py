"""numpy's compiled kernels called without their Python wrappers, for the planner's hot path
(docs/planner.md "The QP").

`interp(x, xp, fp)` is the function `np.interp` ends in for real data without a period: the
same kernel on the same arguments, so the same numbers; the wrapper's dispatch (a complex
check, the period branch) cost as much as the interpolation of a planner's ~100 nodes.
"""
from __future__ import annotations

from typing import Any

import numpy as np

_compiled_interp: Any = None
try:                    # numpy >= 2: the compiled kernel np.interp calls for float data
    from numpy._core.multiarray import interp as _compiled_interp
except ImportError:     # pragma: no cover - another numpy layout: the public wrapper
    pass


def interp(x, xp, fp):
    """np.interp(x, xp, fp) for real xp, fp (float64 results; x a scalar or an array)."""
    if _compiled_interp is None:                     # pragma: no cover
        return np.interp(x, xp, fp)
    return _compiled_interp(x, xp, fp, None, None)
