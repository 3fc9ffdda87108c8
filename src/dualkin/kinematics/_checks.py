"""Checks shared by the constructors of :class:`~dualkin.Displacement`."""

from __future__ import annotations

from typing import Any

import numpy as np

from .. import _kernels as K
from .. import _so3
from .._validate import check_core_shape, raise_at_worst
from .._validate import tolerance as _tolerance
from ..errors import NotOrthogonalError, format_indices

#: Default tolerance of the orthogonality checks (max-abs deviation of QᵀQ
#: from I, of sym(ρ̃) from 0 relative to 1 + ‖ρ‖, and of the bottom row of a
#: 4×4 from (0, 0, 0, 1); det Q must be positive).  float32 input uses at least
#: 1e-4.  A rotation block accepted within it is projected to the nearest
#: rotation (see ``Displacement.from_matrix``).
DEFAULT_TOL = 1e-6



def _tol_for(dtype: np.dtype[Any], tol: float | None, where: str) -> float:
    t = DEFAULT_TOL if tol is None else _tolerance(tol, "tol", where)
    return max(t, 1e-4) if dtype == np.float32 else t


def _refuse_infinite(where: str, *parts: tuple[np.ndarray, int]) -> None:
    """Raise NotOrthogonalError where a batch element has an infinite entry.

    ``parts`` are (array, number of trailing non-batch axes), each checked in turn.
    """
    for a, core in parts:
        inf = np.isinf(a)
        bad = inf.any(axis=tuple(range(-core, 0))) if core and inf.ndim >= core else inf
        if np.any(bad):
            raise NotOrthogonalError(
                f"{where}: infinite entries {format_indices(bad)}; a rigid displacement has "
                "finite entries"
            )


def _max_ignoring_nan(parts: list[Any]) -> np.ndarray:
    """Elementwise max of the arrays, ignoring NaN (NaN only where all are NaN)."""
    out = np.array(parts[0], dtype=np.result_type(parts[0], np.float32), copy=True)
    for p in parts[1:]:
        np.fmax(out, p, out=out)
    return out


def _gram_deviations(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> list[np.ndarray]:
    """|entries of GᵀG − I| for the three vectors a, b, c (NaN where a NaN is involved)."""
    return [np.abs(g) for g in (K.dot(a, a) - 1.0, K.dot(b, b) - 1.0, K.dot(c, c) - 1.0,
                                K.dot(a, b), K.dot(a, c), K.dot(b, c))]


def _check_rotation(Q: np.ndarray, tol: float, where: str) -> np.ndarray:
    """Raise NotOrthogonalError unless Q is in SO(3) within tol; return max|QᵀQ − I| (...).

    NaN stays per element: the entries of QᵀQ, QQᵀ and det Q that involve a NaN are
    not checked, every other entry is (so 2I or a shear with one NaN entry is still
    refused).  Within tol, |det Q − 1| ≤ 1.5 tol + O(tol²) follows, so the determinant is
    checked for its sign only (a reflection has det Q = −1).
    Infinite entries get their own message.
    """
    check_core_shape(Q, (3, 3), f"{where}: rotation")
    _refuse_infinite(where, (Q, 2))
    c0, c1, c2 = Q[..., :, 0], Q[..., :, 1], Q[..., :, 2]
    with np.errstate(over="ignore", invalid="ignore"):  # huge entries: dev = inf, refused
        dev = _max_ignoring_nan(_gram_deviations(c0, c1, c2))
        partial = np.isnan(Q).any(axis=(-2, -1))
        if np.any(partial):  # QQᵀ = I too: the rows check the entries the columns cannot
            rows = _max_ignoring_nan(_gram_deviations(Q[..., 0, :], Q[..., 1, :], Q[..., 2, :]))
            dev = np.where(partial, np.fmax(dev, rows), dev)
        det = np.asarray(K.dot(c0, K.cross(c1, c2)))
        bad_o = dev > tol
        bad_d = ~bad_o & (det < 0)
    raise_at_worst(bad_o, dev, lambda w, at: (
        f"{where}: not a rotation {at}; worst at index {w}: "
        f"max|QᵀQ − I| = {float(dev[w]):.3g} > tol {tol:g}"))
    raise_at_worst(bad_d, np.abs(det - 1), lambda w, at: (
        f"{where}: a reflection, not a rotation (orthogonal with det Q = {float(det[w]):.6g} "
        f"< 0) {at}"))
    return np.asarray(dev)


#: Rotation blocks off orthogonal by at most this many ulps (max|QᵀQ − I|) are used as
#: given; those off by more (but within ``tol``) are projected to the nearest rotation.
EXACT_ULPS = 64


def _projected(Q: np.ndarray, dev: np.ndarray) -> np.ndarray:
    """Q with each element off orthogonal by more than rounding replaced by its polar factor.

    The polar factor (the nearest rotation in the Frobenius norm, as scipy's
    ``from_matrix`` takes it) by Newton–Schulz steps X ← X(3I − XᵀX)/2, which act on the
    singular values only (σ ← σ(3 − σ²)/2) and converge quadratically: from 1e-6 off to
    rounding in three steps.  Elements within :data:`EXACT_ULPS` ulps, and elements with
    a NaN entry (NaN stays per element), are kept as they are.  A tol so large that the
    steps have not converged after 8 (max|QᵀQ − I| ≳ 1) goes to the SVD instead.
    """
    fix = dev > EXACT_ULPS * np.finfo(Q.dtype).eps
    if not np.any(fix):
        return Q
    fix &= ~np.isnan(Q).any(axis=(-2, -1))
    if not np.any(fix):
        return Q
    X = np.array(Q[fix])
    eye = np.eye(3, dtype=Q.dtype)
    for _ in range(8):
        G = np.matmul(np.swapaxes(X, -1, -2), X)
        X = np.matmul(X, 1.5 * eye - 0.5 * G)
        if float(np.max(np.abs(G - eye))) <= 16 * np.finfo(Q.dtype).eps:
            break
    else:
        X = _so3.nearest_rotation(np.array(Q[fix]))[0]
    out = np.array(Q)
    out[fix] = X
    return out
