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
