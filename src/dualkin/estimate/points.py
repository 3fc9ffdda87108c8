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

Everything is written with whole-batch numpy operations (batched
``np.linalg.svd``/``eigh``/``solve``); there are no per-frame Python loops.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from enum import IntEnum
from typing import Any, Literal

import numpy as np

from .. import _kernels as K
from .._validate import freeze
from .._validate import tolerance as _tolerance
from ..algebra.vector import DualVector
from ..errors import DegenerateMarkersError, format_indices
from ..kinematics.displacement import Displacement
from .lines import (
    _check_weights,
    _eig_ratio,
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


def _kabsch(p0: np.ndarray, p1: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Weighted Söderkvist–Wedin/Kabsch fit p1 ≈ Q p0 + ρ (p finite, w ≥ 0 with Σ w > 0)."""
    W = w.sum(axis=-1)[..., None]
    c0 = (w[..., None] * p0).sum(axis=-2) / W
    c1 = (w[..., None] * p1).sum(axis=-2) / W
    x0 = p0 - c0[..., None, :]
    x1 = p1 - c1[..., None, :]
    H = np.swapaxes(w[..., None] * x0, -1, -2) @ x1  # Σ w x0 x1ᵀ
    Q = _proper_svd_rotation(H)
    return Q, c1 - K.matvec(Q, c0)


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
    w = np.ones(batch + (n,)) if weights is None else _check_weights(
        weights, batch + (n,), where)
    present = np.isfinite(a).all(axis=-1) & np.isfinite(b).all(axis=-1)
    w = np.where(present, w, 0.0)
    a = np.where(present[..., None], a, 0.0)
    b = np.where(present[..., None], b, 0.0)
    n_used = np.count_nonzero(w > 0, axis=-1)

    reason = np.zeros(batch, dtype=np.int8)
    reason[n_used < int(min_markers)] = PoseStatus.TOO_FEW_MARKERS
    reason[n_used == 0] = PoseStatus.NO_MARKERS
    enough = reason == 0
    # collinearity: s2/s1 of the weighted centred clouds (frames with enough markers)
    W = np.where(enough, w.sum(axis=-1), 1.0)[..., None]
    ratio = np.full(batch, np.inf)
    for p in (a, b):
        c = (w[..., None] * p).sum(axis=-2) / W
        x = p - c[..., None, :]
        C = np.swapaxes(w[..., None] * x, -1, -2) @ x
        ratio = np.minimum(ratio, _eig_ratio(C))
    reason[enough & ~(ratio >= collinear_tol)] = PoseStatus.COLLINEAR
    valid = reason == 0

    # invalid frames get a harmless stand-in (identity) so the batched kernels run
    if not np.all(valid):
        stand = np.broadcast_to(np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]]), (3, 3))
        a = a.copy()
        b = b.copy()
        a[~valid, :3] = stand
        b[~valid, :3] = stand
        w = w.copy()
        w[~valid] = 0.0
        w[~valid, :3] = 1.0
    if method == "svd":
        Q, rho = _kabsch(a, b, w)
    else:
        d0, m0, d1, m1, wl = _lines_through_markers(a, b, w)
        if n == 3:
            R = displacement_from_lines(DualVector._new(d0, m0), DualVector._new(d1, m1))
        else:
            R = displacement_from_lines(DualVector._new(d0, m0), DualVector._new(d1, m1),
                                        weights=wl)
        Q, rho = np.array(R.rotation), np.array(R.translation)
    resid = np.einsum("...ij,...nj->...ni", Q, a) + rho[..., None, :] - b
    Wv = np.where(valid, w.sum(axis=-1), 1.0)
    rms = np.sqrt((w * K.dot(resid, resid)).sum(axis=-1) / Wv)
    Q = np.where(valid[..., None, None], Q, np.nan)
    rho = np.where(valid[..., None], rho, np.nan)
    rms = np.where(valid, rms, np.nan)
    return PoseFit(
        displacement=Displacement._from_qr(np.ascontiguousarray(Q), np.ascontiguousarray(rho)),
        rms=rms, n_used=n_used, valid=valid, reason=reason, min_markers=int(min_markers),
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
        :class:`~dualkin.DegenerateMarkersError` naming the frames.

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
