"""Jacobians of the SE(3) exponential as dual tensors: the SO(3) formulas at the dual angle.

With ψ = ω + ε v (the screw vector α û, dual angle α̂ = α + ε d) and its dual spin
tensor ψ̃ = ω̃ + ε ṽ (whose 6×6 block matrix is the adjoint ad ψ), every power
series in ψ̃ collapses by ψ̃³ = −α̂² ψ̃ exactly as it does on SO(3), so

    J_l(ψ)   = I + (1 − cos α̂)/α̂² ψ̃ + (α̂ − sin α̂)/α̂³ ψ̃²,
    J_l(ψ)⁻¹ = I − ½ ψ̃ + (1 − (α̂/2) cot(α̂/2))/α̂² ψ̃²,
    J_r(ψ)   = J_l(−ψ),   J_r(ψ)⁻¹ = J_l(−ψ)⁻¹,

one formula at every angle: each factor f is even, and at the dual angle
f(α̂) = f(α) + ε (ω·v) f′(α)/α (see :mod:`dualkin._kernels`), finite at α = 0
(pure translations included) and up to π (the inverse up to 2π).  The 6×6
matrices acting on (ω, v) are ``J.as_block_matrix()`` = [[J, 0], [Q, J]] with
Barfoot's Q; see ``docs/se3-calculus.md``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .. import _dseries as DS
from .. import _kernels as K
from .._base import as_float_array
from ..algebra.number import DualNumber
from ..algebra.tensor import DualTensor, spin
from ..algebra.vector import DualVector

__all__ = ["left_jacobian", "left_jacobian_inv", "right_jacobian", "right_jacobian_inv"]


def as_screw_vector(psi: Any, name: str = "psi") -> DualVector:
    """``psi`` as a DualVector: a DualVector, or exponential coordinates (ω, v) of shape (..., 6).

    A real array of shape (..., 3) is a rotation vector (dual part 0).
    """
    if isinstance(psi, DualVector):
        return psi
    x = as_float_array(psi)
    if x.ndim >= 1 and x.shape[-1] == 6:
        return DualVector._new(np.ascontiguousarray(x[..., :3]), np.ascontiguousarray(x[..., 3:]))
    if x.ndim >= 1 and x.shape[-1] == 3:
        return DualVector._new(np.array(x), np.zeros_like(x))
    raise ValueError(
        f"{name} must be a DualVector, exponential coordinates (ω, v) of shape (..., 6) or a "
        f"rotation vector of shape (..., 3), got an array of shape {x.shape}"
    )


def dual_factor(f: Any, df: Any, psi: DualVector) -> DualNumber:
    """The even factor f at the dual angle of ψ: f(α) + ε (ω·v) Df(α), Df = f′/α."""
    alpha = K.norm(psi.real)
    return DualNumber._new(np.asarray(f(alpha)), K.dot(psi.real, psi.dual) * df(alpha))


def _series2(psi: DualVector, c1: Any, c2: DualNumber) -> DualTensor:
    """I + c1 ψ̃ + c2 ψ̃² (c1 a real number or a DualNumber)."""
    S = spin(psi)
    ident = DualTensor.identity(psi.shape, psi.dtype)
    return ident + S * c1 + (S @ S) * c2


def left_jacobian(psi: Any) -> DualTensor:
    """The left Jacobian J_l(ψ) of SE(3) as a dual tensor, batch shape of ψ.

    exp(ψ + δ) = exp(J_l(ψ) δ) exp(ψ) to first order in δ, and
    J_l(ψ) = Σ ψ̃ⁿ/(n + 1)! = I + (1 − cos α̂)/α̂² ψ̃ + (α̂ − sin α̂)/α̂³ ψ̃²
    at the dual angle α̂ (series near α = 0).  It is also the matrix V of the
    exponential: ρ = Re(J_l(ψ)) v, and for a curve ψ(t) the spatial twist of
    exp(ψ(t)) is J_l(ψ) ψ̇.

    Parameters
    ----------
    psi : DualVector, shape (..., 3), or array_like, shape (..., 6) or (..., 3)
        The screw vector ω + ε v: a DualVector, exponential coordinates (ω, v) stacked
        in the last axis (6), or a rotation vector ω alone (3; the dual part is 0).

    Returns
    -------
    DualTensor, shape (..., 3, 3)
        Its ``as_block_matrix()`` is the 6×6 Jacobian acting on (ω, v).

    Examples
    --------
    >>> import dualkin as dk
    >>> psi = dk.DualVector([0.0, 0.0, np.pi / 2], [1.0, 0.0, 0.5])
    >>> J = dk.kinematics.left_jacobian(psi)
    >>> bool(np.allclose((J @ psi).real, psi.real) and np.allclose((J @ psi).dual, psi.dual))
    True
    >>> bool(np.allclose(J.real @ psi.dual, dk.Displacement.exp(psi).translation))  # ρ = V v
    True
    >>> dk.kinematics.left_jacobian([0.0, 0.0, 0.0, 1.0, 2.0, 3.0]).as_block_matrix()[3:, :3]  # ½ ṽ
    array([[ 0. , -1.5,  1. ],
           [ 1.5,  0. , -0.5],
           [-1. ,  0.5,  0. ]])
    """
    psi = as_screw_vector(psi)
    return _series2(psi, dual_factor(K.cosc, DS.cosc_d1, psi),
                    dual_factor(K.sinc3, DS.sinc3_d1, psi))


def right_jacobian(psi: Any) -> DualTensor:
    """The right Jacobian J_r(ψ) = J_l(−ψ) of SE(3) as a dual tensor.

    exp(ψ + δ) = exp(ψ) exp(J_r(ψ) δ) to first order in δ;
    J_r(ψ) = I − (1 − cos α̂)/α̂² ψ̃ + (α̂ − sin α̂)/α̂³ ψ̃².  For a curve ψ(t)
    the body twist of exp(ψ(t)) is J_r(ψ) ψ̇.  Also J_l(ψ) = Ad_R J_r(ψ) with
    R = exp(ψ): as dual tensors, J_l = R @ J_r.

    Parameters
    ----------
    psi : DualVector, shape (..., 3), or array_like, shape (..., 6) or (..., 3)
        As in :func:`left_jacobian` (a rotation vector alone when the last axis is 3).

    Returns
    -------
    DualTensor, shape (..., 3, 3)

    Examples
    --------
    >>> import dualkin as dk
    >>> psi = dk.DualVector([0.3, -0.2, 0.9], [0.1, 0.4, -0.3])
    >>> R = dk.Displacement.exp(psi)
    >>> (R @ dk.kinematics.right_jacobian(psi)).allclose(dk.kinematics.left_jacobian(psi))
    True
    """
    psi = as_screw_vector(psi)
    return _series2(psi, -dual_factor(K.cosc, DS.cosc_d1, psi),
                    dual_factor(K.sinc3, DS.sinc3_d1, psi))


def left_jacobian_inv(psi: Any) -> DualTensor:
    """The inverse of the left Jacobian, I − ½ ψ̃ + (1 − (α̂/2)cot(α̂/2))/α̂² ψ̃².

    log(exp(δ) exp(ψ)) = ψ + J_l(ψ)⁻¹ δ to first order.  Exact (no solve) and
    finite for angles up to 2π (exclusive); its real part is the V⁻¹ of the
    logarithm (v = V⁻¹ ρ).

    Parameters
    ----------
    psi : DualVector, shape (..., 3), or array_like, shape (..., 6) or (..., 3)
        As in :func:`left_jacobian` (a rotation vector alone when the last axis is 3).

    Returns
    -------
    DualTensor, shape (..., 3, 3)

    Examples
    --------
    >>> import dualkin as dk
    >>> psi = dk.DualVector([0.0, np.pi - 1e-9, 0.0], [2.0, 0.0, -1.0])
    >>> J, J_inv = dk.kinematics.left_jacobian(psi), dk.kinematics.left_jacobian_inv(psi)
    >>> (J_inv @ J).allclose(dk.DualTensor.identity())
    True
    """
    psi = as_screw_vector(psi)
    return _series2(psi, -0.5, dual_factor(K.log_coeff, DS.log_coeff_d1, psi))


def right_jacobian_inv(psi: Any) -> DualTensor:
    """The inverse of the right Jacobian, I + ½ ψ̃ + (1 − (α̂/2)cot(α̂/2))/α̂² ψ̃².

    log(exp(ψ) exp(δ)) = ψ + J_r(ψ)⁻¹ δ to first order.

    Parameters
    ----------
    psi : DualVector, shape (..., 3), or array_like, shape (..., 6) or (..., 3)
        As in :func:`left_jacobian` (a rotation vector alone when the last axis is 3).

    Returns
    -------
    DualTensor, shape (..., 3, 3)

    Examples
    --------
    >>> import dualkin as dk
    >>> psi = dk.DualVector([[0.1, 0.2, 0.3], [0.0, 0.0, 0.0]], [[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    >>> Jri = dk.kinematics.right_jacobian_inv(psi)
    >>> Jri.shape, (Jri @ dk.kinematics.right_jacobian(psi)).allclose(dk.DualTensor.identity(2))
    ((2,), True)
    """
    psi = as_screw_vector(psi)
    return _series2(psi, 0.5, dual_factor(K.log_coeff, DS.log_coeff_d1, psi))


def acceleration_term_factors(p: DualVector) -> tuple[DualNumber, DualNumber, DualNumber]:
    """(D cosc(α̂), D sinc3(α̂), sinc3(α̂)) of p, for :func:`body_acceleration_term`."""
    return (dual_factor(DS.cosc_d1, DS.cosc_d2, p), dual_factor(DS.sinc3_d1, DS.sinc3_d2, p),
            dual_factor(K.sinc3, DS.sinc3_d1, p))


def body_acceleration_term(p: DualVector, p_dot: DualVector,
                           factors: tuple[DualNumber, DualNumber, DualNumber] | None = None
                           ) -> DualVector:
    """N(p, ṗ) with d/dt[J_r(p) ṗ] = J_r(p) p̈ + N(p, ṗ): the body acceleration of exp(p(t)).

    N = (p·ṗ) (−D cosc(α̂) p × ṗ + D sinc3(α̂) p × (p × ṗ)) + sinc3(α̂) ṗ × (p × ṗ),
    the SO(3) formula (the derivative of the Jacobian's factors along the
    curve) in dual algebra; it vanishes when ṗ is parallel to p.  ``factors``
    (from :func:`acceleration_term_factors`) may be passed when p is reused.
    """
    a1, b1, b = acceleration_term_factors(p) if factors is None else factors
    c = p.cross(p_dot)
    pp = p.dot(p_dot)
    return (c * (-a1) + p.cross(c) * b1) * pp + p_dot.cross(c) * b
