"""The Leibniz recursion of the acceleration dual tensors Φₖ, entry by entry (private).

One formula for both backends: :class:`~dualkin.kinematics.jet.MotionJet` runs it with numpy on
whole chunks of a batch, and :mod:`dualkin.kinematics._jet_numba` compiles this very function.
It lives in a module of its own, importing nothing, so that neither of those two imports the
other (no import cycle).
"""

from __future__ import annotations

from typing import Any

__all__ = ["leibniz_tensors"]


def leibniz_tensors(w: Any, v: Any, A: Any, D: Any, binom: Any, n: int) -> None:
    """Φₖ = Σ_{j<k} C(k-1, j) ξ̃⁽ʲ⁾ Φ_{k-1-j} (Φ₀ = I) for k = 1 … n, into A + ε D.

    ``w``, ``v`` hold ω⁽ʲ⁾, v⁽ʲ⁾ indexed ``[j, i]`` and ``A``, ``D`` (zero on
    entry) receive Φₖ indexed ``[k - 1, row, column]``.  The one formula of both
    backends, written entry by entry: numpy runs it on component-first arrays
    whose trailing axis is the batch (each entry a whole chunk at once), the numba
    kernel compiles this very function and runs it on one pose's scalars.
    ``binom[a, b]`` = C(a, b).
    """
    for k in range(1, n + 1):
        # the j = k - 1 term: ξ̃⁽ᵏ⁻¹⁾ Φ₀
        A[k - 1, 0, 1] = -w[k - 1, 2]
        A[k - 1, 0, 2] = w[k - 1, 1]
        A[k - 1, 1, 0] = w[k - 1, 2]
        A[k - 1, 1, 2] = -w[k - 1, 0]
        A[k - 1, 2, 0] = -w[k - 1, 1]
        A[k - 1, 2, 1] = w[k - 1, 0]
        D[k - 1, 0, 1] = -v[k - 1, 2]
        D[k - 1, 0, 2] = v[k - 1, 1]
        D[k - 1, 1, 0] = v[k - 1, 2]
        D[k - 1, 1, 2] = -v[k - 1, 0]
        D[k - 1, 2, 0] = -v[k - 1, 1]
        D[k - 1, 2, 1] = v[k - 1, 0]
        for j in range(k - 1):
            c = binom[k - 1, j]
            m = k - 2 - j  # index of Φ_{k-1-j}
            w0, w1, w2 = c * w[j, 0], c * w[j, 1], c * w[j, 2]
            v0, v1, v2 = c * v[j, 0], c * v[j, 1], c * v[j, 2]
            for col in range(3):
                b0, b1, b2 = A[m, 0, col], A[m, 1, col], A[m, 2, col]
                e0, e1, e2 = D[m, 0, col], D[m, 1, col], D[m, 2, col]
                A[k - 1, 0, col] += w1 * b2 - w2 * b1
                A[k - 1, 1, col] += w2 * b0 - w0 * b2
                A[k - 1, 2, col] += w0 * b1 - w1 * b0
                D[k - 1, 0, col] += w1 * e2 - w2 * e1 + (v1 * b2 - v2 * b1)
                D[k - 1, 1, col] += w2 * e0 - w0 * e2 + (v2 * b0 - v0 * b2)
                D[k - 1, 2, col] += w0 * e1 - w1 * e0 + (v0 * b1 - v1 * b0)
