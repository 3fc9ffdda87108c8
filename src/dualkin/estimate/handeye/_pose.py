"""One-pose SO(3)/SE(3) pieces of the hand-eye solver still waiting for a shared kernel.

Everything else of the solver's rotation arithmetic is the library's own (:mod:`dualkin._so3`,
:mod:`dualkin._se3`, :mod:`dualkin._kernels`); what is here has no kernel equivalent yet and
uses the kernels' factors and thresholds, so that it can be swapped without a change of result.
"""

from __future__ import annotations

import math

import numpy as np

from ... import _kernels as K


# TODO(kernels): replace with _kernels per-pose exp
def left_update(R: np.ndarray, t: np.ndarray, xi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """exp(ξ) ∘ (R, t) with ξ = (ω, v) in dualkin's exp coordinates (one 6-vector).

    One pose, so scalar arithmetic with the library's factors and thresholds (the batch
    kernels' per-call overhead is 10× the work here)."""
    w, v = xi[:3], xi[3:]
    a2 = float(w @ w)
    a = math.sqrt(a2)
    if a < K.SMALL:
        s1, s2 = K.sinc_series(a2), K.cosc_series(a2)
    else:
        s1, s2 = math.sin(a) / a, float(K.cosc_closed(a))
    s3 = K.sinc3_series(a2) if a < K.SMALL_CANCEL else float(K.sinc3_closed(a))
    W = np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])
    W2 = W @ W
    E = np.eye(3) + s1 * W + s2 * W2
    V = np.eye(3) + s2 * W + s3 * W2
    return E @ R, E @ t + V @ v


# TODO(kernels): replace with a batched SO(3) inverse left Jacobian of _kernels when one exists
# (kinematics.jacobians.left_jacobian_inv(r).real is this formula, but it also computes the
# dual part: 7x slower, and this runs at every Gauss-Newton iteration on every station).
def jl_inv(r: np.ndarray) -> np.ndarray:
    """Inverse left Jacobian of SO(3): d log(exp(δ) M)/dδ at δ = 0, log M = r."""
    a2 = np.einsum("...i,...i->...", r, r)
    S = K.skew(r)
    if np.all(a2 < K.SMALL_CANCEL ** 2):  # all on the series branch (small loop residuals)
        c = np.asarray(K.log_coeff_series(a2))[..., None, None]
    else:
        c = np.asarray(K.log_coeff(np.sqrt(a2)))[..., None, None]
    return np.eye(3) - 0.5 * S + c * (S @ S)
