"""Rigid displacements from line correspondences: the seed's construction R = f_i ⊗ e^i.

Three lines give R exactly (Theorem 2, eq. 8, then the nearest proper orthogonal
dual tensor); more lines give a weighted least-squares fit."""

from __future__ import annotations

from typing import Any

import numpy as np

from .. import _kernels as K
from .._validate import tolerance as _tolerance
from ..algebra.tensor import BASIS_TOL, DualTensor
from ..algebra.vector import DualVector
from ..errors import DegenerateBasisError, format_indices
from ..kinematics.displacement import Displacement

__all__ = ["displacement_from_lines"]


# --------------------------------------------------------------------- kernels
def _proper_svd_rotation(H: np.ndarray) -> np.ndarray:
    """The rotation Q ∈ SO(3) maximising trace(Q H) (Kabsch with the reflection fix).

    With H = U S Vᵀ: Q = V diag(1, 1, det(V Uᵀ)) Uᵀ.  Shape (..., 3, 3).
    """
    U, _, Vt = np.linalg.svd(H)
    s = np.sign(np.linalg.det(U) * np.linalg.det(Vt))
    s = np.where(s == 0, 1.0, s)
    Vt = Vt.copy()
    Vt[..., 2, :] *= s[..., None]
    return np.swapaxes(Vt, -1, -2) @ np.swapaxes(U, -1, -2)


def _polar_rotation(A: np.ndarray) -> np.ndarray:
    """The rotation nearest to A in the Frobenius norm (polar factor with det fix)."""
    U, _, Vt = np.linalg.svd(A)
    s = np.sign(np.linalg.det(U) * np.linalg.det(Vt))
    s = np.where(s == 0, 1.0, s)
    U = U.copy()
    U[..., :, 2] *= s[..., None]
    return U @ Vt


def _lines_least_squares(d0: np.ndarray, m0: np.ndarray, d1: np.ndarray, m1: np.ndarray,
                         w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Q from Kabsch on directions, then ρ from the moments (normal equations).

    d, m: (..., n, 3) unit directions and moments; w: (..., n).  Minimises
    Σ w‖d1 − Q d0‖² over SO(3), then Σ w‖m1 − (Q m0 + ρ × Q d0)‖² over ρ,
    whose normal equations are [Σ w (I − a aᵀ)] ρ = Σ w a × b with a = Q d0,
    b = m1 − Q m0.
    """
    wd0 = w[..., None] * d0
    H = np.swapaxes(wd0, -1, -2) @ d1  # Σ w d0 d1ᵀ
    Q = _proper_svd_rotation(H)
    a = np.einsum("...ij,...nj->...ni", Q, d0)
    b = m1 - np.einsum("...ij,...nj->...ni", Q, m0)
    wa = w[..., None] * a
    N = w.sum(axis=-1)[..., None, None] * np.eye(3) - np.swapaxes(wa, -1, -2) @ a
    rhs = (w[..., None] * K.cross(a, b)).sum(axis=-2)
    rho = np.linalg.solve(N, rhs[..., None])[..., 0]
    return Q, rho


def _lines_exact(d0: np.ndarray, m0: np.ndarray, d1: np.ndarray,
                 m1: np.ndarray, tol: float) -> tuple[np.ndarray, np.ndarray]:
    """Theorem 2 for three lines, then the projection onto proper orthogonal tensors."""
    e = [DualVector._new(d0[..., i, :], m0[..., i, :]) for i in range(3)]
    f = [DualVector._new(d1[..., i, :], m1[..., i, :]) for i in range(3)]
    T = DualTensor.from_basis_images(e, f, tol=tol)
    Q = _polar_rotation(T.real)
    # ρ̃ is the skew matrix nearest to Du(T) Qᵀ, i.e. ρ minimises ‖Du(T) − ρ̃ Q‖_F.
    rho = K.vee(T.dual @ np.swapaxes(Q, -1, -2))
    return Q, rho


def _unit_lines(lines: DualVector, name: str) -> tuple[np.ndarray, np.ndarray]:
    """Directions and moments of the normalised lines (Theorem 1), checking directions ≠ 0."""
    n = K.norm(lines.real)
    zero = n == 0
    if np.any(zero):
        raise DegenerateBasisError(
            f"displacement_from_lines: {name} has lines with zero direction "
            f"(not lines) {format_indices(zero)}"
        )
    u = lines.normalized()
    return u.real, u.dual


def displacement_from_lines(lines0: DualVector, lines1: DualVector, *, weights: Any = None,
                            tol: float = BASIS_TOL) -> Displacement:
    """The displacement R that maps the lines ``lines0`` onto ``lines1``.

    Parameters
    ----------
    lines0, lines1 : DualVector, shape (..., n, 3)
        n ≥ 3 corresponding lines in each batch element (axis -2 of the
        parts indexes the lines); unit or labelled (they are normalised by
        Theorem 1 first, so only the line matters, not its label, but the
        *orientation* of each line must correspond).  Batch shapes broadcast.
    weights : array_like, shape (..., n), optional
        Non-negative weight of each line (default 1).
    tol : float
        Degeneracy tolerance, see Raises.

    Returns
    -------
    Displacement, batch shape (...)
        Always proper orthogonal (Q ∈ SO(3)); NaN where the input is NaN.

    Raises
    ------
    ValueError
        Fewer than 3 lines, shapes that do not fit, negative weights.
    DegenerateBasisError
        n = 3: the directions do not form a basis (abs⟨e1, e2, e3⟩ ≤ tol·‖e1‖‖e2‖‖e3‖,
        the test of :func:`~dualkin.dual.reciprocal_basis`).  n > 3 (least squares):
        all (weighted) directions parallel: λ₂ ≤ tol·λ₁ for the eigenvalues of
        Σ w d dᵀ in either set.  A line with zero direction.  The message names
        the batch indices.

    Notes
    -----
    n = 3 with positive weights: the exact construction R = fᵢ ⊗ eⁱ
    through :meth:`DualTensor.from_basis_images` (Theorem 2, eq. 8).  With
    noisy lines this tensor is not exactly orthogonal; it is projected: Q is the
    rotation nearest to its real part A (polar factor of the SVD A = U S Vᵀ,
    Q = U diag(1, 1, det U Vᵀ) Vᵀ), and ρ = vect(A₀ Qᵀ) with A₀ its dual part
    — the skew part of A₀ Qᵀ, i.e. the ρ minimising ‖A₀ − ρ̃ Q‖_F.  Exact
    data pass unchanged.

    Otherwise (n > 3, or a zero weight): least squares.  Q maximises
    Σ w d1·(Q d0) (Kabsch on the directions, SVD with the det fix), then ρ
    minimises Σ w ‖m1 − (Q m0 + ρ × Q d0)‖², the moment residual of the
    lines' images R(**d0** + ε **m0**) = Q d0 + ε(Q m0 + ρ × Q d0): linear in
    ρ, with normal equations [Σ w (I − a aᵀ)] ρ = Σ w a × (m1 − Q m0), a = Q d0,
    solved batched with ``np.linalg.solve``.  Two non-parallel lines suffice.

    Examples
    --------
    >>> R = Displacement.exp(DualVector([0.3, -0.2, 0.9], [0.1, 0.5, -0.4]))
    >>> e = DualVector.from_line(np.eye(3), [[0.0, 1, 1], [1, 0, 1], [1, 1, 0]])
    >>> bool(displacement_from_lines(e, R @ e).allclose(R))
    True
    """
    if not isinstance(lines0, DualVector) or not isinstance(lines1, DualVector):
        raise TypeError("displacement_from_lines: lines0 and lines1 must be DualVector")
    tol = _tolerance(tol, "tol", "displacement_from_lines")
    if lines0.ndim < 1 or lines1.ndim < 1:
        raise ValueError(
            "displacement_from_lines: lines must have shape (..., n, 3), got batch shapes "
            f"{lines0.shape} and {lines1.shape}"
        )
    if lines0.shape[-1] != lines1.shape[-1]:
        raise ValueError(
            f"displacement_from_lines: lines0 of shape {lines0.shape + (3,)} and lines1 of "
            f"shape {lines1.shape + (3,)} hold different numbers of lines"
        )
    n = lines0.shape[-1]
    if n < 3:
        raise ValueError(f"displacement_from_lines: need at least 3 lines, got {n}")
    try:
        batch = np.broadcast_shapes(lines0.shape[:-1], lines1.shape[:-1])
    except ValueError:
        raise ValueError(
            f"displacement_from_lines: lines0 of shape {lines0.shape + (3,)} and lines1 of "
            f"shape {lines1.shape + (3,)} do not broadcast"
        ) from None
    d0, m0 = _unit_lines(lines0, "lines0")
    d1, m1 = _unit_lines(lines1, "lines1")
    shp = batch + (n, 3)
    d0, m0, d1, m1 = (np.broadcast_to(x, shp).astype(np.float64) for x in (d0, m0, d1, m1))
    if weights is None:
        w = np.ones(batch + (n,))
    else:
        w = _check_weights(weights, batch + (n,), "displacement_from_lines")
    if n == 3 and np.all(w > 0):
        Q, rho = _lines_exact(d0, m0, d1, m1, tol)
    else:
        bad = np.zeros(batch, dtype=bool)
        for d in (d0, d1):
            wd = w[..., None] * d
            C = np.swapaxes(wd, -1, -2) @ d
            finite = np.asarray(np.isfinite(C).all(axis=(-2, -1)))
            Cs = np.where(finite[..., None, None], C, np.eye(3))
            lam = np.linalg.eigvalsh(Cs)
            bad |= finite & ~(lam[..., 1] > tol * lam[..., 2])
        if np.any(bad):
            raise DegenerateBasisError(
                "displacement_from_lines: the (weighted) line directions are all parallel "
                f"and do not determine a rotation {format_indices(bad)}"
            )
        nan = np.asarray(~np.isfinite(d0 + m0 + d1 + m1).all(axis=(-2, -1)))
        if np.any(nan):  # keep the batched solve away from NaN (it may raise on them)
            axes = np.eye(3)[np.arange(n) % 3]  # a stand-in set of spanning directions
            d0, m0, d1, m1 = (np.where(nan[..., None, None], s, x) for x, s in
                              ((d0, axes), (m0, 0.0), (d1, axes), (m1, 0.0)))
        Q, rho = _lines_least_squares(d0, m0, d1, m1, w)
        if np.any(nan):
            Q = np.where(nan[..., None, None], np.nan, Q)
            rho = np.where(nan[..., None], np.nan, rho)
    return Displacement._new(np.ascontiguousarray(Q), np.ascontiguousarray(rho))


# ------------------------------------------------------------------ markers
def _check_weights(weights: Any, shape: tuple[int, ...], where: str) -> np.ndarray:
    w = np.asarray(weights, dtype=np.float64)
    try:
        w = np.broadcast_to(w, shape)
    except ValueError:
        raise ValueError(
            f"{where}: weights of shape {w.shape} do not broadcast to {shape}"
        ) from None
    if np.any(~np.isfinite(w)) or np.any(w < 0):
        raise ValueError(f"{where}: weights must be finite and >= 0")
    return w


