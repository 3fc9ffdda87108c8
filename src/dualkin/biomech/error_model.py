"""First-order (Woltring-type) error model of a finite helical axis from marker noise.

:func:`fha_error` gives the expected direction and position errors of one axis;
:func:`marker_spread` the cluster size it depends on."""

from __future__ import annotations

from typing import Any

import numpy as np

from .. import _kernels as K
from ..kinematics.displacement import Displacement
from ..kinematics.screw import InstantaneousScrew, Screw
from .segments import RelativePoses

__all__ = ["fha_error", "marker_spread"]


def marker_spread(markers: Any) -> np.ndarray:
    """RMS distance of markers from their centroid, ignoring missing (NaN) markers.

    Parameters
    ----------
    markers : array_like, shape (..., n, 3)

    Returns
    -------
    ndarray, shape (...)
        √(mean ‖p − c‖²) over the present markers (NaN where none is present).

    Examples
    --------
    >>> float(marker_spread([[1.0, 0, 0], [-1, 0, 0], [0, 3, 0], [0, -3, 0]]))
    2.23606797749979
    """
    p = np.asarray(markers, dtype=np.float64)
    if p.ndim < 2 or p.shape[-1] != 3:
        raise ValueError(f"marker_spread: markers must have shape (..., n, 3), got {p.shape}")
    present = np.asarray(np.isfinite(p).all(axis=-1))
    cnt = present.sum(axis=-1)
    q = np.where(present[..., None], p, 0.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        c = q.sum(axis=-2) / cnt[..., None]
        x = np.where(present[..., None], p - c[..., None, :], 0.0)
        return np.sqrt(K.dot(x, x).sum(axis=-1) / cnt)


def fha_error(sigma: Any, n_markers: Any, spread: Any, angle: Any, *, distance: Any = 0.0,
              translation: Any = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """First-order error of a finite helical axis caused by marker noise.

    Parameters
    ----------
    sigma : array_like
        Standard deviation of the marker noise, per coordinate (independent,
        isotropic, Gaussian), the same in both frames of the pair.
    n_markers : array_like
        Number m of markers of the cluster.
    spread : array_like
        Cluster size r: RMS distance of the markers from their centroid
        (:func:`marker_spread`).
    angle : array_like
        Rotation angle α of the finite displacement, radians.
    distance : array_like, optional
        Distance D from the cluster centroid to the axis (default 0).
    translation : array_like, optional
        Slide d along the axis (default 0, a hinge).

    Returns
    -------
    direction_error : ndarray
        RMS angle (radians) between the estimated and the true axis direction:
        √6 σ / (√m r · 2 sin(α/2)).
    position_error : ndarray
        RMS distance between the estimated and the true axis, measured in the
        plane perpendicular to the axis through the foot point of the cluster
        centroid: σ/(√m · 2 sin(α/2)) · √(4 + 3 D²/r² + 1.5 d²/(r² sin²(α/2))).

    Notes
    -----
    Woltring, Huiskes, de Lange & Veldpaus (1985), *Finite centroid and helical
    axis estimation from noisy landmark measurements in the study of human joint
    kinematics*, J. Biomech. 18, 379–389: the errors grow as 1/α, and the
    direction error is ≈ √6 σ/(√m r α) (docs/theory.md, "Estimation from
    noisy markers").  The formulas above are a first-order perturbation of the
    Kabsch fit, re-derived here, for an isotropic cluster (inertia ∝ I, e.g. a
    regular tetrahedron):

    * the rotation error δθ of a Kabsch fit with noise σ in both frames has
      covariance 2σ² [Σ(‖x‖² I − x xᵀ)]⁻¹ = 3σ²/(m r²) I, independent of the
      centroid error, whose covariance is 2σ²/m I;
    * a rotation error δθ⊥ normal to the axis turns the axis by
      ‖δθ⊥‖/(2 sin(α/2)) (this is where 2 sin(α/2) ≈ α comes from), hence the
      direction error √(2·3σ²/(m r²))/(2 sin(α/2));
    * the axis moves in its normal plane by (Q − I)⁻¹ (restricted to that
      plane, norm 1/(2 sin(α/2))) times the normal part of: the centroid error,
      δθ∥ × (the lever arm D), and d × (the direction error).

    They reduce to Woltring's small-angle forms √6 σ/(√m r α) and
    2σ/(√m α)·√(1 + ¾ D²/r²) (for d = 0) and are checked by Monte Carlo in the
    test suite (within a few per cent from 5° to 90° for a tetrahedral cluster).
    Anisotropic clusters have direction-dependent errors; r then gives an
    average.

    Examples
    --------
    >>> de, pe = fha_error(0.5, 4, 50.0, np.radians(10.0))
    >>> round(float(np.degrees(de)), 2), round(float(pe), 3)
    (4.03, 2.868)
    """
    s = np.asarray(sigma, dtype=np.float64)
    m = np.asarray(n_markers, dtype=np.float64)
    r = np.asarray(spread, dtype=np.float64)
    a = np.asarray(angle, dtype=np.float64)
    D = np.asarray(distance, dtype=np.float64)
    d = np.asarray(translation, dtype=np.float64)
    with np.errstate(invalid="ignore", divide="ignore"):
        h = 2.0 * np.sin(0.5 * np.abs(a))
        base = s / (np.sqrt(m) * h)
        direction = np.sqrt(6.0) * base / r
        position = base * np.sqrt(4.0 + 3.0 * (D / r) ** 2 + 6.0 * (d / (r * h)) ** 2)
    return direction, position



def _errors(rel: RelativePoses | None, poses: Displacement, start: np.ndarray, end: np.ndarray,
            screws: Screw | InstantaneousScrew, sigma: Any, effective_angle: np.ndarray,
            slide: np.ndarray) -> tuple[np.ndarray, np.ndarray, tuple[float, float]]:
    """Per-axis first-order errors, the segment and reference clusters combined in quadrature."""
    K_ = start.shape[0]
    if rel is None:
        nan = np.full(K_, np.nan)
        return nan, nan.copy(), (float("nan"), float("nan"))
    s_given = None if sigma is None else float(sigma)
    se = np.clip(end, 0, None)
    clusters = [(rel.segment, rel.segment_template, True)]
    if rel.reference is not None:
        assert rel.reference_template is not None
        clusters.append((rel.reference, rel.reference_template, False))
    de2 = np.zeros(K_)
    pe2 = np.zeros(K_)
    sig = []
    for fit, tpl, moving in clusters:
        s = (rel.sigma[0] if moving else rel.sigma[1]) if s_given is None else s_given
        sig.append(s)
        m = np.minimum(fit.n_used[start], fit.n_used[se])
        r = float(marker_spread(tpl))
        c0 = tpl.mean(axis=0)
        # the cluster's centroid at the start frame, in the reference segment's frame
        # (the centroid's trajectory once, then picked: no copy of the poses per axis)
        c = poses.apply(c0)[start] if moving else np.broadcast_to(c0, (K_, 3))
        D = screws.distance_to(c)
        de, pe = fha_error(s, m, r, effective_angle, distance=D, translation=slide)
        de2 += de**2
        pe2 += pe**2
    if len(sig) == 1:
        sig.append(0.0)
    return np.sqrt(de2), np.sqrt(pe2), (sig[0], sig[1])


