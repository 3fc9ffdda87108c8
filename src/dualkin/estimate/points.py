"""Rigid poses estimated from measured lines and marker positions.

Two estimators, both batched over leading axes (one pose per frame):

- :func:`displacement_from_lines` — the seed paper's construction: if lines
  eᵢ map to fᵢ, then R = fᵢ ⊗ eⁱ (Theorem 2, eq. 8) for three
  lines, and a least-squares fit for more.
- :func:`displacement_from_points` / :func:`fit_displacement` — marker sets,
  by Söderkvist–Wedin/Kabsch (``method="svd"``, the maximum-likelihood estimate
  for independent isotropic Gaussian marker noise) or by the paper's lines
  through the markers (``method="lines"``).  Missing markers (NaN) are dropped
  frame by frame; frames that cannot give a pose get a NaN pose and are reported.

Everything is written with whole-batch numpy operations; there are no
per-frame Python loops.  The least-squares fit solves Horn's quaternion
eigenproblem by the QCP method (Newton on the characteristic quartic of the
4×4 Horn matrix, then the top eigenvector as a pivoted adjugate row), with the
collinearity test from the closed-form eigenvalues of the 3×3 cloud
covariances; the rare frames whose top eigenvalue is (nearly) double go to the
batched SVD.  Long batches are evaluated in chunks of ``CHUNK`` frames (see
docs/performance.md), and with ``dk.set_backend("numba")`` by a compiled kernel
of the same formulas.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from enum import IntEnum
from typing import Any, Literal

import numpy as np

from .. import _backend, _so3
from .. import _kernels as K
from .._text import summary_repr
from .._validate import freeze
from .._validate import tolerance as _tolerance
from ..algebra.vector import DualVector
from ..errors import DegenerateMarkersError, format_indices
from ..kinematics.displacement import Displacement
from .lines import (
    _check_weights,
    _proper_svd_rotation,
    displacement_from_lines,
)

__all__ = [
    "COLLINEAR_TOL",
    "DegenerateFramesWarning",
    "PoseFit",
    "PoseStatus",
    "displacement_from_points",
    "fit_displacement",
]

#: Default collinearity tolerance of the marker fits: a frame is degenerate when
#: s₂/s₁ < COLLINEAR_TOL, s₁ ≥ s₂ ≥ s₃ the singular values of the (weighted,
#: centred) marker cloud in either marker set.  The ratio is scale free; at 1e-3
#: a 100 mm cluster is within 0.1 mm of a line — marker-noise level, where the
#: rotation about that line is no longer measured.
COLLINEAR_TOL = 1e-3


class DegenerateFramesWarning(UserWarning):
    """Some frames of a batched marker fit have no pose (they are NaN).

    Emitted by :func:`displacement_from_points` (unless ``on_invalid="nan"``);
    the message says how many frames, which ones and why.
    """


class PoseStatus(IntEnum):
    """Why a frame of a marker fit has (or has no) pose: the codes of :attr:`PoseFit.reason`."""

    OK = 0
    #: no marker is present (and weighted > 0) in both sets
    NO_MARKERS = 1
    #: fewer than ``min_markers`` usable markers
    TOO_FEW_MARKERS = 2
    #: the usable markers are (nearly) collinear: s₂/s₁ < ``collinear_tol``
    COLLINEAR = 3


_REASON_TEXT = {
    PoseStatus.NO_MARKERS: "no usable marker",
    PoseStatus.TOO_FEW_MARKERS: "fewer than {min_markers} usable markers",
    PoseStatus.COLLINEAR: "(nearly) collinear markers",
}


@dataclass(frozen=True, eq=False)
class PoseFit:
    """The result of :func:`fit_displacement`: poses and how well each frame was fitted.

    Attributes
    ----------
    displacement : Displacement, batch shape (...)
        The fitted x ↦ Q x + ρ mapping the first marker set onto the second;
        NaN where ``valid`` is False.
    rms : ndarray, shape (...)
        Weighted RMS residual √(Σ w‖Q p0 + ρ − p1‖² / Σ w) over the markers
        used, in the units of the markers; NaN where invalid.
    n_used : ndarray of int, shape (...)
        Number of markers used (present in both sets, weight > 0).
    valid : ndarray of bool, shape (...)
        Where a pose was computed.
    reason : ndarray of int8, shape (...)
        A :class:`PoseStatus` code per frame (0 = ``PoseStatus.OK``).
    min_markers : int
        The ``min_markers`` of the fit (for the messages).

    Examples
    --------
    >>> p0 = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]])
    >>> p1 = np.stack([p0 + 1.0, np.full((3, 3), np.nan)])
    >>> fit = fit_displacement(p0, p1)
    >>> fit.valid, fit.n_used
    (array([ True, False]), array([3, 0]))
    >>> print(fit.describe())
    1 of 2 frames have no pose (at batch index (1,)): 1 with no usable marker (at batch index (1,))
    """

    __repr__ = summary_repr  # numpy-like summary, not every array in full

    displacement: Displacement
    rms: np.ndarray
    n_used: np.ndarray
    valid: np.ndarray
    reason: np.ndarray
    min_markers: int = 3

    def __post_init__(self) -> None:
        for name in ("rms", "n_used", "valid", "reason"):
            object.__setattr__(self, name, np.asarray(getattr(self, name)))
        freeze(self)

    @property
    def shape(self) -> tuple[int, ...]:
        """Batch shape."""
        return tuple(self.valid.shape)

    @property
    def n_invalid(self) -> int:
        """Number of frames without a pose."""
        return int(np.count_nonzero(~self.valid))

    def describe(self) -> str:
        """One line: how many frames have no pose, and which ones for each reason.

        Examples
        --------
        >>> p0 = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]])
        >>> p1 = np.stack([p0, p0, p0])
        >>> p1[1, :2] = np.nan                   # frame 1 keeps a single marker
        >>> print(fit_displacement(p0, p1).describe())
        1 of 3 frames have no pose (at batch index (1,)): 1 with fewer than 3 usable markers \
(at batch index (1,))
        """
        n_bad = self.n_invalid
        total = int(self.valid.size)
        if n_bad == 0:
            return f"all {total} frames have a pose"
        parts = []
        for code, text in _REASON_TEXT.items():
            mask = self.reason == code
            k = int(np.count_nonzero(mask))
            if k:
                what = text.format(min_markers=self.min_markers)
                parts.append(f"{k} with {what} ({format_indices(mask)})")
        where = format_indices(~self.valid)
        return f"{n_bad} of {total} frames have no pose ({where}): " + "; ".join(parts)



def _marker_arrays(p0: Any, p1: Any, where: str) -> tuple[np.ndarray, np.ndarray]:
    a = np.asarray(p0, dtype=np.float64)
    b = np.asarray(p1, dtype=np.float64)
    for name, x in (("p0", a), ("p1", b)):
        if x.ndim < 2 or x.shape[-1] != 3:
            raise ValueError(f"{where}: {name} must have shape (..., n, 3), got {x.shape}")
    if a.shape[-2] != b.shape[-2]:
        raise ValueError(
            f"{where}: p0 of shape {a.shape} and p1 of shape {b.shape} hold different "
            "numbers of markers"
        )
    try:
        shape = np.broadcast_shapes(a.shape, b.shape)
    except ValueError:
        raise ValueError(
            f"{where}: p0 of shape {a.shape} and p1 of shape {b.shape} do not broadcast"
        ) from None
    return np.broadcast_to(a, shape), np.broadcast_to(b, shape)


def _flat(x: np.ndarray, shape: tuple[int, ...], core: int) -> np.ndarray:
    """``x`` broadcast to ``shape`` with the batch axes flattened (a view where numpy can)."""
    return np.broadcast_to(x, shape).reshape((-1,) + shape[len(shape) - core:])


def _block_status(a: np.ndarray, b: np.ndarray, w: np.ndarray, min_markers: int,
                  collinear_tol: float, unit_weights: bool) -> tuple[Any, ...]:
    """Usable markers, centred clouds and the frame status of a block of frames.

    a, b: (m, n, 3); w: (m, n).  Works marker-major — every array is (n, m),
    so the sums over markers are n − 1 adds of contiguous rows.  With unit
    weights and no missing marker, the products by w (exactly 1) are skipped.
    Returns the weights wt (n, m) (0 where unusable) or None for unit weights,
    W = Σ w, the centroids c0, c1 (m, 3), the six centred coordinate arrays
    (n, m), the diagonals of both clouds' covariances, n_used, reason, the weights
    and ``thin``: the frames where a cloud is not surely spread at
    :data:`~dualkin._kernels.QCP_REFINE_RATIO` (their QCP rotation gets a Newton step).
    """
    # (3, n, m): contiguous rows, always a private copy (centred in place below; a view
    # of a read-only or of the caller's array must never be written)
    at = np.array(a.transpose(2, 1, 0), order="C")
    bt = np.array(b.transpose(2, 1, 0), order="C")
    present = np.isfinite(at[0])
    for x in (at[1], at[2], bt[0], bt[1], bt[2]):
        present &= np.isfinite(x)
    absent = ~present
    gaps = bool(absent.any())
    wt = np.where(present, w.T, 0.0)
    n_used = np.count_nonzero(wt > 0, axis=0)
    m = wt.shape[1]
    reason = np.zeros(m, dtype=np.int8)
    reason[n_used < min_markers] = PoseStatus.TOO_FEW_MARKERS
    reason[n_used == 0] = PoseStatus.NO_MARKERS
    W = wt.sum(axis=0)
    Ws = np.where(W > 0, W, 1.0)
    unit = unit_weights and not gaps
    wu = None if unit else wt

    def mul(x: np.ndarray) -> np.ndarray:
        return x if wu is None else wu * x

    xs = []
    cs = []
    for pt in (at, bt):
        c = np.empty((m, 3))
        for i in range(3):
            pi = pt[i]
            if gaps:
                pi[absent] = 0.0
            c[:, i] = mul(pi).sum(axis=0) / Ws
            pi -= c[:, i]
            if gaps:
                pi[absent] = 0.0
            xs.append(pi)
        cs.append(c)
    collinear = np.zeros(m, dtype=bool)
    thin = np.zeros(m, dtype=bool)
    diag = []
    for x, y, z in (xs[:3], xs[3:]):
        wx, wy = mul(x), mul(y)
        C = ((wx * x).sum(0), (wy * y).sum(0), (mul(z) * z).sum(0), (wx * y).sum(0),
             (wx * z).sum(0), (wy * z).sum(0))
        diag.append(C[:3])
        thin |= ~K.cloud_surely_spread(*C, K.QCP_REFINE_RATIO)
        check = np.flatnonzero(~K.cloud_surely_spread(*C, collinear_tol))
        if check.size:  # the closed-form eigenvalues only where the cheap test cannot tell
            c00, c11, c22, c01, c02, c12 = (c[check] for c in C)
            pm, l1, l2 = K.sym3_top_eigenvalues(c00, c11, c22, c01, c02, c12)
            collinear[check[~(_cloud_ratio(pm, l1, l2) >= collinear_tol)]] = True
    reason[(reason == 0) & collinear] = PoseStatus.COLLINEAR
    return wu, W, cs[0], cs[1], xs, diag, n_used, reason, wt, thin


def _cloud_ratio(p: np.ndarray, l1: np.ndarray, l2: np.ndarray) -> np.ndarray:
    """s₂/s₁ = √(λ₂/λ₁) of a cloud from its mean and two top covariance eigenvalues.

    NaN eigenvalues mean q = 0 in the closed form: all three eigenvalues equal p, an
    isotropic cloud (ratio 1) — unless p = 0, markers that all coincide (ratio 0).
    """
    iso = np.isnan(l1)
    l2 = np.where(iso, np.where(p > 0, 1.0, 0.0), np.maximum(l2, 0.0))
    l1 = np.where(iso, 1.0, l1)
    r = np.sqrt(l2 / np.where(l1 > 0, l1, 1.0))
    return np.where(l1 > 0, r, 0.0)


def _qcp_block(S: tuple[np.ndarray, ...], lam0: np.ndarray, todo: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray]:
    """Rotations (m, 3, 3) of the frames ``todo`` by QCP, and the frames left for the SVD.

    S: the 9 entries of S = Σ w x0 x1ᵀ, each (m,); lam0: an upper bound of the
    top eigenvalue of Horn's matrix.  Newton on the characteristic quartic from
    lam0 (monotone from above), then the top eigenvector as the pivot row of
    adj(N − λI): the generalised cross product of the three other rows.
    """
    m = len(lam0)
    c2, c1, c0 = K.horn_quartic(*S)
    lam = lam0.copy()
    active = todo.copy()
    for _ in range(K.QCP_MAX_ITER):  # on whole arrays; settled frames take no more steps
        if not active.any():
            break
        d = K.newton_step(lam, c2, c1, c0)
        d[~active] = 0.0
        lam -= d
        active &= np.abs(d) > K.QCP_NEWTON_RTOL * np.abs(lam)
    stuck = active
    n00, n01, n02, n03, n11, n12, n13, n22, n23, n33 = K.horn_matrix(*S)
    n00 = n00 - lam
    n11 = n11 - lam
    n22 = n22 - lam
    n33 = n33 - lam
    diag = K.horn_adjugate_diagonal(n00, n01, n02, n03, n11, n12, n13, n22, n23, n33)
    dabs = np.abs(np.stack(diag))
    k = np.argmax(dabs, axis=0)
    pivot = np.max(dabs, axis=0)
    r0, r1, r2, r3 = ((n00, n01, n02, n03), (n01, n11, n12, n13), (n02, n12, n22, n23),
                      (n03, n13, n23, n33))
    k0, k1, k2 = k == 0, k <= 1, k <= 2
    slots = (*(np.where(k0, x, y) for x, y in zip(r1, r0, strict=True)),
             *(np.where(k1, x, y) for x, y in zip(r2, r1, strict=True)),
             *(np.where(k2, x, y) for x, y in zip(r3, r2, strict=True)))
    q = K.cross4(*slots)
    Q = np.stack(K.quat_to_matrix_entries(*q), axis=-1).reshape(m, 3, 3)
    svd = todo & (stuck | ~(pivot > K.QCP_FALLBACK * lam0 * lam0 * lam0))
    return Q, svd


def _newton_refine(Q: np.ndarray, S: tuple[np.ndarray, ...], xs: list[np.ndarray],
                   wu: np.ndarray | None) -> np.ndarray:
    """One Newton step of the rotations Q (m, 3, 3) of m frames (the thin ones of a block).

    QCP's quaternion is as accurate as the characteristic quartic's root, which
    loses ~eps·(s₁/s₂)⁴ on thin clusters (s₁ ≥ s₂ the cloud's singular values).
    The step maximises Σ w x1ᵀ exp(δ̃) Q x0 by Newton's method from Q
    (:func:`dualkin._kernels.rotation_newton_step`), its gradient g = Σ w a × (x1 − a),
    a = Q x0, taken from the residuals themselves (never from S, whose rounding
    would cost eps·(s₁/s₂)²): exp(δ̃) Q is then exact to the data's own rounding.
    A non-finite step (a singular Hessian) leaves Q as it is.
    """
    m = Q.shape[0]
    q = np.ascontiguousarray(Q.reshape(m, 9).T)  # (9, m): the entries as contiguous rows
    a = [q[3 * i] * xs[0] + q[3 * i + 1] * xs[1] + q[3 * i + 2] * xs[2] for i in range(3)]
    r = [xs[3 + i] - a[i] for i in range(3)]
    crs = (a[1] * r[2] - a[2] * r[1], a[2] * r[0] - a[0] * r[2], a[0] * r[1] - a[1] * r[0])
    g = [(c if wu is None else wu * c).sum(axis=0) for c in crs]
    M = [q[3 * i] * S[k] + q[3 * i + 1] * S[3 + k] + q[3 * i + 2] * S[6 + k]
         for i in range(3) for k in range(3)]  # M = Q S
    d0, d1, d2 = K.rotation_newton_step(*M, *g)
    ok = np.isfinite(d0) & np.isfinite(d1) & np.isfinite(d2)
    if not np.any(ok):
        return Q
    d0, d1, d2 = (np.where(ok, d, 0.0) for d in (d0, d1, d2))
    _, sa, cb, ca, _ = _so3.exp_factors_rows(d0, d1, d2)
    E = K.rodrigues_entries(sa, cb, ca, d0, d1, d2)
    out = np.stack([E[3 * i] * q[k] + E[3 * i + 1] * q[3 + k] + E[3 * i + 2] * q[6 + k]
                    for i in range(3) for k in range(3)], axis=-1).reshape(m, 3, 3)
    if not np.all(ok):
        out[~ok] = Q[~ok]
    return out


def _fit_block(a: np.ndarray, b: np.ndarray, w: np.ndarray, method: str, min_markers: int,
               collinear_tol: float, unit_weights: bool = False) -> tuple[np.ndarray, ...]:
    """Q (m, 3, 3), ρ (m, 3), rms, n_used, reason of a block of m frames (numpy path)."""
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        wu, W, c0, c1, xs, diag, n_used, reason, w, thin = _block_status(
            a, b, w, min_markers, collinear_tol, unit_weights)
    valid = reason == 0
    m = w.shape[1]  # w is marker-major (n, m)
    if method == "svd":
        wx0 = xs[:3] if wu is None else [wu * x for x in xs[:3]]
        S = tuple((wx0[i] * xs[3 + j]).sum(axis=0) for i in range(3) for j in range(3))
        with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
            # Σ w x0ᵢ² + Σ w x1ᵢ²: the diagonals of the clouds' covariances
            g = 0.5 * sum(diag[0][i] + diag[1][i] for i in range(3))
            frob = np.sqrt(3.0 * sum(s * s for s in S))
            lam0 = np.minimum(g, frob)
            Q, svd = _qcp_block(S, lam0, valid)
        if np.any(svd):
            H = np.stack(S, axis=-1).reshape(m, 3, 3)[svd]
            Q[svd] = _proper_svd_rotation(H)
        idx = np.flatnonzero(valid & ~svd & thin)
        if idx.size:
            with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
                Q[idx] = _newton_refine(Q[idx], tuple(x[idx] for x in S),
                                        [x[:, idx] for x in xs],
                                        None if wu is None else wu[:, idx])
        rho = c1 - K.matvec(Q, c0)
        r2 = np.zeros_like(xs[0])
        for i in range(3):
            ri = Q[:, i, 0] * xs[0] + Q[:, i, 1] * xs[1] + Q[:, i, 2] * xs[2]
            ri -= xs[3 + i]
            r2 += ri * ri
        wsum = (r2 if wu is None else wu * r2).sum(axis=0)
    else:
        w = np.ascontiguousarray(w.T)
        a = np.where(np.isfinite(a), a, 0.0)
        b = np.where(np.isfinite(b), b, 0.0)
        if not np.all(valid):  # invalid frames get a harmless stand-in so the kernels run
            stand = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]])
            a[~valid, :3] = stand
            b[~valid, :3] = stand
            w = w.copy()
            w[~valid] = 0.0
            w[~valid, :3] = 1.0
        d0, m0, d1, m1, wl = _lines_through_markers(a, b, w)
        D0, D1 = DualVector._new(d0, m0), DualVector._new(d1, m1)
        R = (displacement_from_lines(D0, D1) if a.shape[-2] == 3
             else displacement_from_lines(D0, D1, weights=wl))
        Q, rho = np.array(R.rotation), np.array(R.translation)
        resid = np.einsum("...ij,...nj->...ni", Q, a) + rho[..., None, :] - b
        wsum = (w * K.dot(resid, resid)).sum(axis=-1)
        W = np.where(valid, w.sum(axis=-1), 1.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        rms = np.sqrt(wsum / np.where(W > 0, W, 1.0))
    Q[~valid] = np.nan
    rho[~valid] = np.nan
    rms[~valid] = np.nan
    return Q, rho, rms, n_used, reason


def _lines_through_markers(p0: np.ndarray, p1: np.ndarray,
                           w: np.ndarray) -> tuple[np.ndarray, ...]:
    """The paper's lines through the markers, for both sets, with their weights.

    Per frame, P1 is the first usable marker; the lines are P1Pj for every
    other marker j, and the normal through P1 to the plane P1 Pa Pb of the
    usable pair (a, b) that maximises ‖(Pa − P1) × (Pb − P1)‖ in the first set.
    Unusable markers get weight 0.  Returns d0, m0, d1, m1 (..., n, 3), w (..., n).
    """
    n = p0.shape[-2]
    use = w > 0
    order = np.argsort(~use, axis=-1, kind="stable")  # usable markers first
    p0 = np.take_along_axis(p0, order[..., None], axis=-2)
    p1 = np.take_along_axis(p1, order[..., None], axis=-2)
    w = np.take_along_axis(w, order, axis=-1)
    use = w > 0
    q0, q1 = p0[..., :1, :], p1[..., :1, :]
    v0, v1 = p0[..., 1:, :] - q0, p1[..., 1:, :] - q1  # (..., n-1, 3)
    # the pair (a, b) spanning the largest triangle with P1 in the first set
    c = K.cross(v0[..., :, None, :], v0[..., None, :, :])  # (..., n-1, n-1, 3)
    area = K.norm(c)
    ok = use[..., 1:, None] & use[..., None, 1:] & np.triu(np.ones((n - 1, n - 1), bool), 1)
    flat = np.where(ok, area, -1.0).reshape(area.shape[:-2] + (-1,))
    best = np.argmax(flat, axis=-1)
    ia, ib = np.divmod(best, n - 1)

    def pick(v: np.ndarray, i: np.ndarray) -> np.ndarray:
        return np.take_along_axis(v, i[..., None, None], axis=-2)[..., 0, :]

    n0 = K.cross(pick(v0, ia), pick(v0, ib))
    n1 = K.cross(pick(v1, ia), pick(v1, ib))
    dir0 = np.concatenate([v0, n0[..., None, :]], axis=-2)
    dir1 = np.concatenate([v1, n1[..., None, :]], axis=-2)
    wa = np.take_along_axis(w[..., 1:], ia[..., None], axis=-1)[..., 0]
    wb = np.take_along_axis(w[..., 1:], ib[..., None], axis=-1)[..., 0]
    wl = np.concatenate([np.sqrt(w[..., :1] * w[..., 1:]),
                         np.cbrt(w[..., 0] * wa * wb)[..., None]], axis=-1)
    out = []
    for dirs, q in ((dir0, q0), (dir1, q1)):
        length = K.norm(dirs)
        wl = np.where(length > 0, wl, 0.0)
        u = dirs / np.where(length > 0, length, 1.0)[..., None]
        out += [u, K.cross(np.broadcast_to(q, u.shape), u)]
    return out[0], out[1], out[2], out[3], wl


def fit_displacement(p0: Any, p1: Any, *, weights: Any = None,
                     method: Literal["svd", "lines"] = "svd", min_markers: int = 3,
                     collinear_tol: float = COLLINEAR_TOL) -> PoseFit:
    """Fit x ↦ Q x + ρ mapping markers ``p0`` onto ``p1``, frame by frame, with a report.

    Parameters
    ----------
    p0, p1 : array_like, shape (..., n, 3)
        Corresponding marker positions; the batch shapes broadcast (e.g. one
        reference set (n, 3) against trajectories (T, n, 3)).  NaN marks a
        missing marker.
    weights : array_like, shape (..., n), optional
        Non-negative marker weights (default 1); broadcast to the batch.
    method : {"svd", "lines"}
        ``"svd"``: Söderkvist–Wedin/Kabsch — weighted centroids c0, c1,
        cross-covariance H = Σ w (p0 − c0)(p1 − c1)ᵀ = U S Vᵀ,
        Q = V diag(1, 1, det V Uᵀ) Uᵀ (reflection fix), ρ = c1 − Q c0.
        ``"lines"``: the seed's construction — lines P1P2, P1P3 and the normal
        to their plane through P1 give a dual basis and
        :func:`displacement_from_lines` (more markers add the lines P1Pj,
        weighted √(w1 wj); the normal uses the pair spanning the largest
        triangle with P1).  Exact on exact data, but not optimal with noise.
    min_markers : int, ≥ 3
        Fewest usable markers for a pose.
    collinear_tol : float
        A frame is degenerate where s₂/s₁ < ``collinear_tol`` in either set,
        s₁ ≥ s₂ the largest singular values of the weighted centred cloud
        √w (p − c) of the usable markers (a scale-free test; see
        :data:`COLLINEAR_TOL`).

    Returns
    -------
    PoseFit
        Batch shape (...): displacement (NaN where invalid), rms, n_used,
        valid, reason.

    Raises
    ------
    ValueError
        Shapes: not (..., n, 3), different n, batch shapes that do not
        broadcast (the message names both shapes); bad weights or method.
    DegenerateMarkersError
        n < 3 (or n < ``min_markers``) markers in all.

    Notes
    -----
    A marker is usable in a frame when it is finite in both sets and its
    weight is > 0; the others get weight 0 (vectorised masking, no loops).
    Kabsch is the maximum-likelihood pose for independent isotropic Gaussian
    marker noise.  Computed in float64.

    Examples
    --------
    >>> p0 = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])
    >>> p1 = np.stack([p0 + [0.0, 0, 1], p0 + [0.0, 0, 2]])
    >>> p1[1, 3] = np.nan                  # a missing marker: fitted from the other 3
    >>> fit = fit_displacement(p0, p1)
    >>> print(np.array2string(fit.displacement.translation, precision=6, suppress_small=True))
    [[0. 0. 1.]
     [0. 0. 2.]]
    >>> fit.n_used, fit.valid
    (array([4, 3]), array([ True,  True]))
    """
    where = "fit_displacement"
    a, b = _marker_arrays(p0, p1, where)
    n = a.shape[-2]
    if n < 3:
        raise DegenerateMarkersError(f"{where}: a rigid pose needs at least 3 markers, got {n}")
    if int(min_markers) < 3:
        raise ValueError(f"{where}: min_markers must be >= 3, got {min_markers}")
    collinear_tol = _tolerance(collinear_tol, "collinear_tol", where)
    if n < int(min_markers):
        raise DegenerateMarkersError(
            f"{where}: {n} markers in all, fewer than min_markers = {min_markers}"
        )
    if method not in ("svd", "lines"):
        raise ValueError(f"{where}: method must be 'svd' or 'lines', got {method!r}")
    batch = a.shape[:-2]
    w = np.broadcast_to(1.0, batch + (n,)) if weights is None else _check_weights(
        weights, batch + (n,), where)
    shape = a.shape
    N = int(np.prod(batch, dtype=np.int64))
    af, bf = _flat(a, shape, 2), _flat(b, shape, 2)
    wf = _flat(w, batch + (n,), 1)
    mm = int(min_markers)
    Q = np.empty((N, 3, 3))
    rho = np.empty((N, 3))
    rms = np.empty(N)
    n_used = np.empty(N, dtype=np.int64)
    reason = np.empty(N, dtype=np.int8)
    if method == "svd" and _backend.use_numba(N):
        svd = _backend.numba_kernels().fit_points(
            af, bf, wf, mm, float(collinear_tol), Q, rho, rms, n_used, reason)
        for i in np.flatnonzero(svd):  # the rare frames with a double top eigenvalue
            Q[i], rho[i], rms[i], n_used[i], reason[i] = (
                x[0] for x in _fit_block(af[i:i + 1], bf[i:i + 1], wf[i:i + 1], method, mm,
                                         collinear_tol))
    else:
        for s in range(0, N, _backend.CHUNK):
            e = min(N, s + _backend.CHUNK)
            Q[s:e], rho[s:e], rms[s:e], n_used[s:e], reason[s:e] = _fit_block(
                af[s:e], bf[s:e], wf[s:e], method, mm, collinear_tol, weights is None)
    return PoseFit(
        displacement=Displacement._new(Q.reshape(batch + (3, 3)), rho.reshape(batch + (3,))),
        rms=rms.reshape(batch), n_used=n_used.reshape(batch), valid=(reason == 0).reshape(batch),
        reason=reason.reshape(batch), min_markers=mm,
    )


def displacement_from_points(p0: Any, p1: Any, *, weights: Any = None,
                             method: Literal["svd", "lines"] = "svd", min_markers: int = 3,
                             collinear_tol: float = COLLINEAR_TOL,
                             on_invalid: Literal["warn", "nan", "raise"] = "warn"
                             ) -> Displacement:
    """The rigid displacement x ↦ Q x + ρ that best maps markers ``p0`` onto ``p1``.

    The poses of :func:`fit_displacement` (see there for the parameters and
    the methods), without the report.

    Parameters
    ----------
    p0, p1 : array_like, shape (..., n, 3)
        Corresponding marker sets (NaN = missing); batch shapes broadcast.
    weights, method, min_markers, collinear_tol
        As in :func:`fit_displacement`.
    on_invalid : {"warn", "nan", "raise"}
        Frames with too few usable or collinear markers get a NaN pose; with
        ``"warn"`` (default) a :class:`DegenerateFramesWarning` says how many
        and which, ``"nan"`` is silent, ``"raise"`` raises
        :class:`~dualkin.errors.DegenerateMarkersError` naming the frames.

    Returns
    -------
    Displacement, batch shape (...)
        Proper (det Q = +1) everywhere it is not NaN.

    Raises
    ------
    ValueError
        Shapes that do not match (naming both), bad weights, method or on_invalid.
    DegenerateMarkersError
        Fewer than 3 markers in all; with ``on_invalid="raise"``, any invalid frame.

    Examples
    --------
    >>> p0 = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])
    >>> R = Displacement.exp(DualVector([0.0, 0.0, np.pi / 2], [0.0, 0.0, 1.0]))
    >>> est = displacement_from_points(p0, R.apply(p0))
    >>> bool(est.allclose(R))
    True
    >>> bool(displacement_from_points(p0, R.apply(p0), method="lines").allclose(R))
    True
    """
    if on_invalid not in ("warn", "nan", "raise"):
        raise ValueError(
            f"displacement_from_points: on_invalid must be 'warn', 'nan' or 'raise', "
            f"got {on_invalid!r}"
        )
    fit = fit_displacement(p0, p1, weights=weights, method=method, min_markers=min_markers,
                           collinear_tol=collinear_tol)
    if fit.n_invalid and on_invalid != "nan":
        msg = f"displacement_from_points: {fit.describe()}"
        if on_invalid == "raise":
            raise DegenerateMarkersError(msg)
        warnings.warn(msg + " (NaN poses; on_invalid='nan' silences this)",
                      DegenerateFramesWarning, stacklevel=2)
    return fit.displacement
