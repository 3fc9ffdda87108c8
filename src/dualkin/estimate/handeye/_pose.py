"""One-pose SO(3)/SE(3) pieces of the hand-eye solver.

The solver's rotation arithmetic is the library's own (:mod:`dualkin._so3`, :mod:`dualkin._se3`,
:mod:`dualkin._kernels`): the exp update is the single-pose kernel; the inverse left Jacobian
below uses the kernels' factors and thresholds.
"""

from __future__ import annotations

import numpy as np

from ... import _kernels as K


def left_update(R: np.ndarray, t: np.ndarray, xi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """exp(ξ) ∘ (R, t) with ξ = (ω, v) in dualkin's exp coordinates (one 6-vector).

    One pose: the library's single-pose exp (:func:`dualkin._kernels.se3_exp_pose`, the
    formula every batch path evaluates too), then one composition."""
    E, rho = K.se3_exp_pose(xi[:3], xi[3:])
    return E @ R, E @ t + rho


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
