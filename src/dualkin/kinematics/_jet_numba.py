"""Compiled kernel of :class:`dualkin.MotionJet` (numba): imported only on first use.

It compiles :func:`dualkin.kinematics.jet.leibniz_tensors` — the very function the numpy
path evaluates on whole chunks of a batch — inlined into a loop over the poses, with the
project's numba options (``error_model="numpy"``; no fast-math: the same rounding rules).
"""

from __future__ import annotations

from typing import Any

import numba
import numpy as np

from .jet import leibniz_tensors as _formula

__all__ = ["leibniz_tensors"]

_one = numba.njit(cache=True, error_model="numpy", nogil=True, inline="always")(_formula)


@numba.njit(cache=True, error_model="numpy", nogil=True)
def _all(w: Any, v: Any, binom: Any, A: Any, D: Any) -> None:  # pragma: no cover - compiled
    n = w.shape[1]
    for i in range(w.shape[0]):
        _one(w[i], v[i], A[i], D[i], binom, n)


def leibniz_tensors(w: np.ndarray, v: np.ndarray, binom: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray]:
    """Φ₁ … Φₙ of flat batches: w, v (N, n, 3) → A, D (N, n, 3, 3)."""
    N, n = w.shape[0], w.shape[1]
    A = np.zeros((N, n, 3, 3), dtype=w.dtype)
    D = np.zeros_like(A)
    _all(np.ascontiguousarray(w), np.ascontiguousarray(v), binom, A, D)
    return A, D
