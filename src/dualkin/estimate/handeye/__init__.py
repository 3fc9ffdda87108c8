"""Hand-eye calibration: AX = XB and AX = ZB with orthogonal dual tensors.

A robot carries a camera (eye-in-hand) or holds a calibration target in front of a
fixed camera (eye-to-hand).  At each *station* i the robot reports the gripper's
pose Gᵢ in its base frame and the camera reports the target's pose Cᵢ in the
camera frame.  The unknowns are two fixed displacements X and Z closing every
station's loop (eye-in-hand: Gᵢ X Cᵢ = Z, X = cam2gripper, Z = target2base).

The estimator (docs/hand-eye.md):

1. *Closed form* (the orthogonal dual tensor method).  For a pair of stations the
   relative motions A = Gⱼ⁻¹Gᵢ and B = CⱼCᵢ⁻¹ satisfy A X = X B, so their screw
   vectors (labelled screw axes, dual vectors ψ = α u) satisfy ψ_A = X ψ_B: X is
   the proper orthogonal dual tensor mapping one set of screw axes onto the
   other.  With M = Σ ψ_A ⊗ ψ_B = X S (S symmetric), X is the orthogonal factor
   of the dual polar decomposition of M: its real part Q the polar factor of
   Re M, its translation from the skew part of Qᵀ Du M.  The pairs are the
   consecutive ones and the half-way ones (2N pairs: linear in N).
2. *Maximum likelihood* (default).  Gauss–Newton on X and Z over the station
   loops, each weighted by its own first-order covariance: rotation noise
   R ← exp(w̃)R and translation noise t ← t + e on every robot and camera pose,
   propagated through the loop with the lever arms (so the weights depend on X
   and Z and are recomputed each iteration).  Noise levels not given are
   estimated from the residuals by variance-component estimation (which holds
   the degrees-of-freedom correction).  The covariance of (X, Z) is the inverse of
   the Gauss–Newton information matrix.
3. *Degeneracy* from the spread of the orientations and the spectrum of the
   information matrix in ξ coordinates scaled to be unit-free; unobservable
   directions are fixed to a stated reference and reported
   (:class:`~dualkin.errors.DegenerateMotionWarning`).  One analysis for every
   solver and method (maximum likelihood and the closed forms alike), one cut-off
   (:data:`DEGENERACY_TOL`).
4. *Outliers* (``robust=True``): screw invariants (the rotation angle of A and B
   must agree) screen pairs; a least-median search over small subsets and
   iterative trimming of the loop residuals find the inliers.

One concern per module: :mod:`.closed_form` (dual tensor and lines), :mod:`.model` (the
station loops and their noise), :mod:`.fit` (Gauss–Newton and variance components),
:mod:`.covariance`, :mod:`.degeneracy`, :mod:`.robust`, :mod:`.diagnosis` (given noise
levels, loops that do not close), :mod:`.result` (:class:`HandEyeResult`), :mod:`.run` (the
common driver), :mod:`.api` (the public solvers), :mod:`.demo` (simulated stations).
Imports only :mod:`dualkin.algebra`, :mod:`dualkin.kinematics` and the root helpers.
"""

from __future__ import annotations

from .api import Setup, calibrate_hand_eye, solve_ax_xb, solve_ax_zb
from .covariance import BLOCK_COUNTS, BLOCK_MIN_STATIONS
from .degeneracy import (
    STRUCTURAL_KAPPA,
    WEAK_INFORMATION,
    WEAK_ROTATION_DEG,
    WEAK_TRANSLATION_FRACTION,
)
from .diagnosis import GIVEN_NOISE_FACTOR, LOOP_ROTATION_LIMIT, LOOP_TRANSLATION_FRACTION
from .fit import ROTATION_SPLIT_CORRELATION, ROTATION_SPLIT_MIN_DOF, ROTATION_SPLIT_Z
from .inputs import MAX_STATIONS
from .model import DEGENERACY_TOL
from .result import HandEyeResult

__all__ = [
    "BLOCK_COUNTS",
    "BLOCK_MIN_STATIONS",
    "DEGENERACY_TOL",
    "GIVEN_NOISE_FACTOR",
    "LOOP_ROTATION_LIMIT",
    "LOOP_TRANSLATION_FRACTION",
    "MAX_STATIONS",
    "ROTATION_SPLIT_CORRELATION",
    "ROTATION_SPLIT_MIN_DOF",
    "ROTATION_SPLIT_Z",
    "STRUCTURAL_KAPPA",
    "WEAK_INFORMATION",
    "WEAK_ROTATION_DEG",
    "WEAK_TRANSLATION_FRACTION",
    "HandEyeResult",
    "Setup",
    "calibrate_hand_eye",
    "solve_ax_xb",
    "solve_ax_zb",
]
