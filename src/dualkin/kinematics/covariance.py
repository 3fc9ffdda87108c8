"""Pose uncertainty: composition and inversion of uncertain displacements.

Convention (the same for every function here and for the hand-eye result):
**left perturbations**.  An uncertain pose is a mean Â and a 6×6 covariance Σ of
ξ = (ω, v) stacked, with A_true = exp(ξ) Â, ξ ~ N(0, Σ): the noise is a spatial
twist, expressed in the frame in which Â is given (world coordinates).  This is
pytransform3d's "globally uncertain" transform and Barfoot & Furgale's
T = exp(ξ^) T̄, with the blocks in dualkin's (ω, v) order (theirs is (v, ω)).

The adjoint Ad_R = [[Q, 0], [ρ̃Q, Q]] is the block matrix of the dual tensor R
(``R.as_adjoint_matrix()``): exp(ξ) R = R exp(Ad_R⁻¹ ξ), exactly.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .._base import as_float_array
from ..errors import format_indices
from .displacement import Displacement

__all__ = ["compose_covariance", "invert_covariance"]

#: Relative tolerance of the covariance checks: |Σ − Σᵀ| and the most negative
#: eigenvalue, both relative to the largest |entry| of Σ.
COV_TOL = 1e-8


def _generators() -> np.ndarray:
    """G_k, k = 0…5, with ad(ξ) = Σ_k ξ_k G_k (the block matrices of spin(e_k), spin(ε e_k))."""
    G = np.zeros((6, 6, 6))
    eps = np.zeros((3, 3, 3))  # Levi-Civita: (ẽ_k)_ij = −ε_kij
    eps[0, 1, 2] = eps[1, 2, 0] = eps[2, 0, 1] = 1.0
    eps[0, 2, 1] = eps[2, 1, 0] = eps[1, 0, 2] = -1.0
    for k in range(3):
        sk = -eps[k]
        G[k, :3, :3] = sk
        G[k, 3:, 3:] = sk
        G[3 + k, 3:, :3] = sk
    return G


_G = _generators()


def _as_pose(R: Any, name: str) -> Displacement:
    if not isinstance(R, Displacement):
        raise TypeError(f"{name} must be a Displacement, got {type(R).__name__}")
    return R


def _as_cov(cov: Any, name: str) -> np.ndarray:
    S = as_float_array(cov, np.dtype(np.float64))
    if S.ndim < 2 or S.shape[-2:] != (6, 6):
        raise ValueError(f"{name} must have shape (..., 6, 6), got {S.shape}")
    bad = ~np.isfinite(S).all(axis=(-2, -1))
    if np.any(bad):
        raise ValueError(f"{name} must be finite; not finite {format_indices(bad)}")
    scale = np.abs(S).max(axis=(-2, -1))
    asym = np.abs(S - np.swapaxes(S, -1, -2)).max(axis=(-2, -1))
    bad = asym > COV_TOL * scale
    if np.any(bad):
        raise ValueError(f"{name} is not symmetric {format_indices(bad)} "
                         f"(max |Σ − Σᵀ| = {float(asym.max()):.3g})")
    S = 0.5 * (S + np.swapaxes(S, -1, -2))
    low = np.linalg.eigvalsh(S)[..., 0]
    bad = low < -COV_TOL * scale
    if np.any(bad):
        raise ValueError(f"{name} is not positive semi-definite {format_indices(bad)} "
                         f"(smallest eigenvalue {float(low.min()):.3g})")
    return S


def _sandwich(M: np.ndarray, S: np.ndarray) -> np.ndarray:
    out = M @ S @ np.swapaxes(M, -1, -2)
    return 0.5 * (out + np.swapaxes(out, -1, -2))


def _ad_square_mean(S: np.ndarray) -> np.ndarray:
    """E[ad(ξ)²] for ξ ~ N(0, S), shape (..., 6, 6).

    ad(ξ)² is the block matrix of the dual tensor ξ̃² = ξ ⊗ ξ − (ξ·ξ) I, so its
    mean is the block matrix of S_ωω − tr(S_ωω) I + ε (S_ωv + S_vω − 2 tr(S_ωv) I).
    """
    eye = np.eye(3)
    Sww, Swv, Svw = S[..., :3, :3], S[..., :3, 3:], S[..., 3:, :3]
    re = Sww - np.trace(Sww, axis1=-2, axis2=-1)[..., None, None] * eye
    du = Swv + Svw - 2.0 * np.trace(Swv, axis1=-2, axis2=-1)[..., None, None] * eye
    out = np.zeros(np.broadcast_shapes(re.shape[:-2], du.shape[:-2]) + (6, 6))
    out[..., :3, :3] = re
    out[..., 3:, 3:] = re
    out[..., 3:, :3] = du
    return out


def _cross_sandwich(X: np.ndarray, C: np.ndarray) -> np.ndarray:
    """E[ã X b̃ᵀ] for zero-mean a, b with E[a bᵀ] = C (batched 3×3).

    From ε_ijk ε_mln X_jl C_kn expanded by the δ-determinant identity:
    (tr X tr C − tr(X C)) I − tr C Xᵀ − tr X Cᵀ + (C X)ᵀ + (X C)ᵀ.
    """
    tX = np.trace(X, axis1=-2, axis2=-1)[..., None, None]
    tC = np.trace(C, axis1=-2, axis2=-1)[..., None, None]
    tXC = np.einsum("...ij,...ji->...", X, C)[..., None, None]
    XC = X @ C
    CX = C @ X
    T = np.swapaxes
    return ((tX * tC - tXC) * np.eye(3) - tC * T(X, -1, -2) - tX * T(C, -1, -2)
            + T(CX, -1, -2) + T(XC, -1, -2))


def _ad_sandwich_mean(S1: np.ndarray, S2: np.ndarray) -> np.ndarray:
    """E[ad(ξ) S2 ad(ξ)ᵀ] for ξ = (ω, v) ~ N(0, S1), in 3×3 blocks.

    With ad(ξ) = [[ω̃, 0], [ṽ, ω̃]] and S2 = [[M11, M12], [M21, M22]] (ω, v blocks),
    every block is a sum of terms E[ã X b̃ᵀ] (:func:`_cross_sandwich`) with a, b ∈ {ω, v}.
    """
    F = _cross_sandwich
    Cww, Cwv = S1[..., :3, :3], S1[..., :3, 3:]
    Cvw, Cvv = S1[..., 3:, :3], S1[..., 3:, 3:]
    M11, M12 = S2[..., :3, :3], S2[..., :3, 3:]
    M21, M22 = S2[..., 3:, :3], S2[..., 3:, 3:]
    b11 = F(M11, Cww)
    b12 = F(M11, Cwv) + F(M12, Cww)
    b21 = F(M11, Cvw) + F(M21, Cww)
    b22 = F(M11, Cvv) + F(M21, Cwv) + F(M12, Cvw) + F(M22, Cww)
    shape = np.broadcast_shapes(b11.shape, b12.shape, b21.shape, b22.shape)[:-2]
    out = np.empty((*shape, 6, 6))
    out[..., :3, :3], out[..., :3, 3:] = b11, b12
    out[..., 3:, :3], out[..., 3:, 3:] = b21, b22
    return out


def _ad_sandwich_mean_generators(S1: np.ndarray, S2: np.ndarray) -> np.ndarray:
    """The same as :func:`_ad_sandwich_mean` by Σ_kl S1_kl G_k S2 G_lᵀ (a check in the tests)."""
    return np.einsum("...kl,kab,...bc,ldc->...ad", S1, _G, S2, _G, optimize=True)


def _broadcast(R: Displacement, S: np.ndarray) -> tuple[Displacement, np.ndarray]:
    shape = np.broadcast_shapes(R.shape, S.shape[:-2])
    if R.shape != shape:
        R = R.broadcast_to(shape)
    return R, np.broadcast_to(S, shape + (6, 6)).copy()


def compose_covariance(A: Displacement, cov_A: Any, B: Displacement, cov_B: Any, *,
                       second_order: bool = False) -> tuple[Displacement, np.ndarray]:
    """The mean and covariance of A @ B for independent uncertain poses A and B.

    Left perturbations: A = exp(ξ_A) Â, B = exp(ξ_B) B̂ with ξ = (ω, v)
    stacked, ξ_A ~ N(0, Σ_A), ξ_B ~ N(0, Σ_B) independent.  Then
    A B = exp(ξ_A) exp(Ad_Â ξ_B) Â B̂ exactly, and to first order

        Σ = Σ_A + Ad_Â Σ_B Ad_Âᵀ,      Ad_Â = Â.as_adjoint_matrix().

    With ``second_order=True`` the terms of fourth order in ξ of Barfoot &
    Furgale (2014, eq. 55) are added: with Σ₁ = Σ_A, Σ₂ = Ad_Â Σ_B Ad_Âᵀ,
    𝒜ᵢ = E[ad(ξᵢ)²] and ℬ = E[ad(ξ₁) Σ₂ ad(ξ₁)ᵀ],

        Σ += (𝒜₁Σ₂ + Σ₂𝒜₁ᵀ + 𝒜₂Σ₁ + Σ₁𝒜₂ᵀ)/12 + ℬ/4,

    from the Baker–Campbell–Hausdorff series of log(exp(ξ₁) exp(ξ₂)).  It
    matters when the rotational uncertainty times the lever arm is no longer
    small against the translational one (σ_ω ‖ρ‖ ≳ σ_v).

    Parameters
    ----------
    A, B : Displacement
        Mean poses; batch shapes broadcast with each other and with the
        covariances' batch shapes.
    cov_A, cov_B : array_like, shape (..., 6, 6)
        Symmetric positive semi-definite covariances of (ω, v).
    second_order : bool, keyword-only
        Add Barfoot & Furgale's fourth-order terms (default False).

    Returns
    -------
    (Displacement, ndarray of shape (..., 6, 6))
        A @ B and the covariance of its left perturbation.

    Raises
    ------
    TypeError
        If A or B is not a Displacement.
    ValueError
        For a covariance of the wrong shape, non-finite, not symmetric or not
        positive semi-definite (relative tolerance 1e-8).

    Examples
    --------
    >>> import dualkin as dk
    >>> A = dk.Displacement.from_rotation_translation(np.eye(3), [0.0, 0.0, 1.0])
    >>> S = np.diag([1e-4, 1e-4, 1e-4, 0.0, 0.0, 0.0])  # 0.01 rad of rotation noise in A
    >>> I = dk.Displacement.identity()
    >>> AB, S_AB = dk.kinematics.compose_covariance(A, np.zeros((6, 6)), I, S)
    >>> np.round(S_AB[3:, 3:] / 1e-4, 12) + 0.0  # B's rotation noise moved by A: lever arm 1
    array([[1., 0., 0.],
           [0., 1., 0.],
           [0., 0., 0.]])
    """
    A = _as_pose(A, "A")
    B = _as_pose(B, "B")
    SA = _as_cov(cov_A, "cov_A")
    SB = _as_cov(cov_B, "cov_B")
    AB = A @ B
    S2 = _sandwich(A.as_adjoint_matrix().astype(np.float64), SB)
    S = SA + S2
    if second_order:
        A1 = _ad_square_mean(SA)
        A2 = _ad_square_mean(S2)
        T = A1 @ S2 + A2 @ SA
        S = S + (T + np.swapaxes(T, -1, -2)) / 12.0 + 0.25 * _ad_sandwich_mean(SA, S2)
    return _broadcast(AB, 0.5 * (S + np.swapaxes(S, -1, -2)))


def invert_covariance(A: Displacement, cov_A: Any) -> tuple[Displacement, np.ndarray]:
    """The mean and covariance of A⁻¹ for an uncertain pose A = exp(ξ) Â.

    A⁻¹ = Â⁻¹ exp(−ξ) = exp(−Ad_Â⁻¹ ξ) Â⁻¹ exactly, so the covariance of the
    left perturbation of the inverse is Ad_Â⁻¹ Σ Ad_Â⁻¹ᵀ — no approximation
    (and no second-order term).

    Parameters
    ----------
    A : Displacement
    cov_A : array_like, shape (..., 6, 6)
        Symmetric positive semi-definite covariance of (ω, v).

    Returns
    -------
    (Displacement, ndarray of shape (..., 6, 6))

    Raises
    ------
    TypeError, ValueError
        As :func:`compose_covariance`.

    Examples
    --------
    >>> import dualkin as dk
    >>> A = dk.Displacement.random(0)
    >>> S = np.diag([1e-4, 2e-4, 3e-4, 1e-3, 2e-3, 3e-3])
    >>> Ai, Si = dk.kinematics.invert_covariance(A, S)
    >>> _, S_back = dk.kinematics.invert_covariance(Ai, Si)
    >>> bool(np.allclose(S_back, S, rtol=1e-10, atol=1e-15))
    True
    """
    A = _as_pose(A, "A")
    SA = _as_cov(cov_A, "cov_A")
    Ai = A.inv()
    S = _sandwich(Ai.as_adjoint_matrix().astype(np.float64), SA)
    return _broadcast(Ai, S)
