"""Means of displacements: the bi-invariant mean (Newton on dual tensors) and the chordal mean.

The bi-invariant mean of R_1 … R_n with weights w_i is the pose m with

    Σ w_i log(m⁻¹ R_i) = 0

(the group exponential barycentre).  Its rotation part is the bi-invariant
(Karcher) mean on SO(3); given the rotation, the condition is linear in the
translation.  Newton's method on the dual equation solves both at once: with
ψ_i = log(m⁻¹ R_i), log(exp(−δ) exp(ψ_i)) = ψ_i − J_l(ψ_i)⁻¹ δ to first order,
so the step δ = (Σ w_i J_l(ψ_i)⁻¹)⁻¹ Σ w_i ψ_i is the inverse of a sum of dual
tensors applied to a dual vector (3×3 real algebra only), and m ← m exp(δ).  Far
from the mean, where a Newton step could increase the rotational spread
Σ w_i α_i², the fixed-point step m exp(Σ w_i ψ_i) (steepest descent of the
spread) is taken instead, halved until it descends.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from .. import _dseries as DS
from .. import _kernels as K
from .. import _so3
from .._base import as_float_array
from ..algebra.tensor import DualTensor, spin
from ..algebra.vector import DualVector
from ..errors import NotConvergedError, format_indices
from .jacobians import dual_factor

if TYPE_CHECKING:  # no import at run time: displacement.py imports this module (no cycle)
    from .displacement import Displacement

__all__ = ["MEAN_TOL", "displacement_mean"]

MeanMethod = Literal["bi-invariant", "chordal"]

#: Convergence of the bi-invariant mean: the last Newton step is below this in
#: rotation (rad) and below this times the translation scale of the data.
MEAN_TOL = 1e-12
#: Most iterations before NotConvergedError (Newton typically needs 2–4; the
#: descent steps used far from the mean converge linearly).
_MAX_ITER = 200
#: Most step halvings of the descent step in one iteration.
_MAX_HALVINGS = 30


def _weights(weights: Any, shape: tuple[int, ...]) -> np.ndarray:
    if weights is None:
        return np.ones(int(np.prod(shape, dtype=np.int64)))
    try:
        w = as_float_array(weights, np.dtype(np.float64))
    except TypeError as exc:
        raise TypeError(f"mean: weights must be real numbers ({exc})") from None
    try:
        w = np.broadcast_to(w, shape)
    except ValueError:
        raise ValueError(
            f"mean: weights of shape {w.shape} do not broadcast to the batch shape {shape}"
        ) from None
    bad = ~np.isfinite(w)
    if np.any(bad):
        raise ValueError(f"mean: weights must be finite; not finite {format_indices(bad)}")
    neg = w < 0
    if np.any(neg):
        raise ValueError(f"mean: weights must be >= 0; negative {format_indices(neg)}")
    return w.reshape(-1)


def _wsum(w: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Σ_n w_n x_n over the first axis (einsum: steadier than BLAS for these skinny shapes)."""
    return np.einsum("n,n...->...", w, x)


def _residual(m: Displacement, X: Displacement, w: np.ndarray) -> tuple[DualVector, DualVector]:
    """(ψ_i = log(m⁻¹ X_i), r = Σ w_i ψ_i)."""
    psi = (m.inv() @ X).log()
    r = DualVector._new(_wsum(w, psi.real), _wsum(w, psi.dual))
    return psi, r


def _sum_left_jacobian_inv(psi: DualVector, w: np.ndarray) -> DualTensor:
    """Σ w_i J_l(ψ_i)⁻¹ = I − ½ spin(Σ w_i ψ_i) + Σ u_i (ψ_i ⊗ ψ_i − (ψ_i·ψ_i) I).

    J_l(ψ)⁻¹ = I − ½ψ̃ + c ψ̃² with ψ̃² = ψ ⊗ ψ − (ψ·ψ) I, so the sum is a sum of
    dual dyads with dual weights u_i = w_i c(α̂_i) (two 3×n by n×3 products)
    rather than n dual 3×3 products.  Weights sum to 1.
    """
    u = dual_factor(K.log_coeff, DS.log_coeff_d1, psi) * w
    om, v = psi.real, psi.dual
    dd_real = np.einsum("n,ni,nj->ij", u.real, om, om)
    uv = np.einsum("n,ni,nj->ij", u.real, om, v)
    dd_dual = uv + uv.T + np.einsum("n,ni,nj->ij", u.dual, om, om)
    eye = np.eye(3)
    sq = psi.dot(psi)
    tr_real = float(_wsum(u.real, sq.real))
    tr_dual = float(_wsum(u.real, sq.dual) + _wsum(u.dual, sq.real))
    half = spin(DualVector._new(0.5 * _wsum(w, om), 0.5 * _wsum(w, v)))
    return DualTensor._new(eye - half.real + dd_real - tr_real * eye,
                           -half.dual + dd_dual - tr_dual * eye)


def displacement_mean(R: Displacement, weights: Any = None,
                      method: MeanMethod = "bi-invariant") -> Displacement:
    """The weighted mean of all batch elements of ``R``; see :meth:`Displacement.mean`."""
    if method not in ("bi-invariant", "chordal"):
        raise ValueError(f"mean: method must be 'bi-invariant' or 'chordal', got {method!r}")
    D = type(R)  # Displacement, without importing it (it imports this module)
    dtype = R.dtype
    w = _weights(weights, R.shape)
    Q = R.rotation.reshape(-1, 3, 3).astype(np.float64, copy=False)
    rho = R.translation.reshape(-1, 3).astype(np.float64, copy=False)
    total = float(w.sum())
    sQ = _wsum(w, Q) / total if total > 0 else np.full((3, 3), np.nan)
    st = _wsum(w, rho) / total if total > 0 else np.full(3, np.nan)
    # fast path: finite weighted sums mean that no pose with a positive weight has a
    # non-finite entry and no zero weight meets one (0·NaN is NaN)
    if not (np.isfinite(sQ).all() and np.isfinite(st).all()):
        finite = np.isfinite(Q).all(axis=(-2, -1)) & np.isfinite(rho).all(axis=-1)
        use = finite & (w > 0)
        if not np.any(use):
            raise ValueError(
                f"mean: no pose to average ({R.size} poses, {int(finite.sum())} finite, "
                f"{int((w > 0).sum())} with a positive weight)"
            )
        Q, rho, w = Q[use], rho[use], w[use]
        total = float(w.sum())
        sQ, st = _wsum(w, Q) / total, _wsum(w, rho) / total
    w = w / total
    # chordal mean: argmin Σ w‖Q − Q_i‖_F² is the polar factor of Σ w Q_i
    Qm, unique = _so3.nearest_rotation(sQ)
    if not unique:
        raise ValueError(
            "mean: the chordal mean rotation is not unique (the weighted sum of the rotation "
            "matrices has rank ≤ 1, e.g. rotations spread symmetrically by π)"
        )
    m = D._new(Qm, st)
    if method == "chordal":
        return m.astype(dtype) if dtype != np.float64 else m
    if np.any(w == 0):  # zero weights: left out of the iterations
        Q, rho, w = Q[w > 0], rho[w > 0], w[w > 0]
    X = D._new(Q, rho)
    scale = float(np.max(np.linalg.norm(rho - m.translation, axis=-1))
                  + np.linalg.norm(m.translation))
    scale = max(scale, np.finfo(np.float64).tiny)

    def spread(p: DualVector) -> float:  # Σ w α², the merit of the rotation part (Karcher)
        return float(_wsum(w, np.einsum("ni,ni->n", p.real, p.real)))

    psi, r = _residual(m, X, w)
    f = spread(psi)
    for _ in range(_MAX_ITER):
        delta = _sum_left_jacobian_inv(psi, w).inv() @ r  # Newton
        newton_done = (np.linalg.norm(delta.real) <= MEAN_TOL
                       and np.linalg.norm(delta.dual) <= MEAN_TOL * scale)
        # accept Newton if the rotational spread does not grow; else the fixed-point
        # (steepest-descent) step m exp(Σ w ψ), halved until it descends
        candidates = [delta] + [r * 0.5**k for k in range(_MAX_HALVINGS)]
        for cand in candidates:
            m_new = m @ D.exp(cand)
            psi_new, r_new = _residual(m_new, X, w)
            f_new = spread(psi_new)
            if f_new <= f * (1.0 + 1e-12) + 1e-300:
                break
        m, psi, r, f = m_new, psi_new, r_new, f_new
        if newton_done:
            break
    else:
        raise NotConvergedError(
            f"mean: the bi-invariant mean did not converge in {_MAX_ITER} steps (last "
            f"residual {float(np.linalg.norm(r.real)):.3g} rad); the rotations are probably "
            "spread too widely (the mean is unique when they lie within π/2 of one rotation); "
            "method='chordal' always has an answer"
        )
    out = D._new(np.array(m.rotation), np.array(m.translation))
    return out.astype(dtype) if dtype != np.float64 else out
