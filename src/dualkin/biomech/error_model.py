"""First-order (Woltring-type) error model of a finite helical axis from marker noise.

:func:`fha_error` gives the expected direction and position errors of one axis;
:func:`marker_spread` the cluster size it depends on; :func:`noise_check` whether a
trial's axes and fit residuals are what marker noise explains, and
:func:`sigma_contradiction` whether a marker noise given by the user contradicts the fits."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import _kernels as K
from .._deprecate import warn_renamed
from ..kinematics.displacement import Displacement
from ..kinematics.screw import InstantaneousScrew, Screw
from .segments import RelativePoses

__all__ = ["NOISE_CHECK_FACTOR", "SIGMA_CHECK_FACTOR", "NoiseCheck", "fha_error",
           "marker_spread", "noise_check", "sigma_contradiction"]

#: :func:`noise_check` speaks when the axes scatter, or a cluster's fit residual is, more than
#: this many times what marker noise explains (about 1 on white noise; 20–50 on skin markers).
NOISE_CHECK_FACTOR = 3.0
#: A marker noise given by the user more than this many times above what the fit residuals
#: allow, or below what the frame-to-frame fits show, contradicts the data
#: (:func:`sigma_contradiction`).
SIGMA_CHECK_FACTOR = 10.0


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
              slide: Any = None, translation: Any = None) -> tuple[np.ndarray, np.ndarray]:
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
    slide : array_like, optional
        Slide d along the axis (default 0, a hinge).
    translation : array_like, optional
        Deprecated name of ``slide``.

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
    if translation is not None:
        warn_renamed("fha_error(translation=...)", "slide= (the slide along the axis)")
        if slide is not None:
            raise TypeError("fha_error: give slide, not also translation")
        slide = translation
    d = np.asarray(0.0 if slide is None else slide, dtype=np.float64)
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
        de, pe = fha_error(s, m, r, effective_angle, distance=D, slide=slide)
        de2 += de**2
        pe2 += pe**2
    if len(sig) == 1:
        sig.append(0.0)
    return np.sqrt(de2), np.sqrt(pe2), (sig[0], sig[1])


def _residual_factor(n: float) -> float:
    """RMS fit residual to the reference template per unit marker noise: √(2(3n − 6)/n)."""
    return float(np.sqrt(max(2.0 * (3.0 * n - 6.0) / n, 0.0))) if n > 0 else float("nan")


def _clusters(rel: RelativePoses) -> list[tuple[float, float]]:
    """(median fit residual to the template, median markers used) per cluster."""
    (ms, _), (mr, _) = rel.residual_threshold()
    out = [(ms, rel.segment)]
    if rel.reference is not None:
        out.append((mr, rel.reference))
    res = []
    for med, fit in out:
        n = np.asarray(fit.n_used)[np.asarray(fit.valid)]
        res.append((float(med), float(np.median(n)) if n.size else float("nan")))
    return res


@dataclass(frozen=True)
class NoiseCheck:
    """Whether a trial's axes and fits are what marker noise explains: :func:`noise_check`.

    Attributes
    ----------
    scatter_ratio : float
        RMS over the axes of the mean axis of (angle to the mean axis) / (the axis' expected
        direction error from marker noise): about 1 or less when marker noise explains
        the scatter (NaN when the axes carry no expected error).
    residual_ratio : float
        The larger over the clusters of (median fit residual to the reference template) /
        (what marker noise σ gives, σ √(2(3n − 6)/n) for n markers).
    residual : tuple of float
        Median fit residual of the segment and the reference cluster (NaN for the lab).
    sigma : tuple of float
        The marker noise the comparison used (segment, reference).
    factor : float
        The ratio above which :attr:`message` speaks.
    """

    scatter_ratio: float
    residual_ratio: float
    residual: tuple[float, float]
    sigma: tuple[float, float]
    factor: float = NOISE_CHECK_FACTOR

    @property
    def message(self) -> str | None:
        """One plain line when the data contradict the marker-noise model, else None."""
        parts = []
        if self.scatter_ratio > self.factor:
            parts.append(f"the axes scatter {self.scatter_ratio:.0f}x more than marker noise "
                         "explains")
        if self.residual_ratio > self.factor:
            parts.append(f"the clusters' fit residual is {self.residual_ratio:.0f}x what it "
                         "gives")
        if not parts:
            return None
        return " and ".join(parts) + ": soft-tissue artefact or a joint that is not a fixed hinge"


def noise_check(rel: RelativePoses, axes: Any, mean: Any = None,
                factor: float = NOISE_CHECK_FACTOR) -> NoiseCheck:
    """Compare a trial's axis scatter and fit residuals with what marker noise explains.

    Parameters
    ----------
    rel : RelativePoses
        The fitted poses (:func:`~dualkin.segment_poses`).
    axes : HelicalAxes or InstantaneousHelicalAxes
        Their axes, with the expected errors (``direction_error``) of their marker noise
        ``axes.sigma`` (estimated frame to frame, or given).
    mean : MeanAxis, optional
        The mean axis of ``axes`` (default: their unweighted mean); its outliers are left out.
    factor : float
        :attr:`NoiseCheck.message` speaks above this ratio (default 3).

    Returns
    -------
    NoiseCheck

    Notes
    -----
    Marker noise is estimated from fits of consecutive frames, which see only what changes
    from one frame to the next.  Soft-tissue artefact (skin markers sliding over the bone by
    millimetres over hundreds of milliseconds) and a joint whose axis moves escape it; they
    show in the fit residual to the reference template (markers at t against markers at
    k0) and in the scatter of the axes.  Under white noise both ratios are about 1.

    Examples
    --------
    >>> import dualkin as dk
    >>> from dualkin.demo import simulate_joint
    >>> m = simulate_joint(seed=0).markers
    >>> rel = dk.segment_poses(m.select(["ForearmR*"]), m.select(["ArmR*"]))
    >>> chk = noise_check(rel, dk.finite_helical_axes(rel, min_angle=np.radians(10)))
    >>> bool(chk.scatter_ratio < 2 and chk.residual_ratio < 1.5), chk.message
    (True, None)
    """
    sig = tuple(float(x) for x in axes.sigma)
    clusters = _clusters(rel)
    residual = [c[0] for c in clusters] + [float("nan")] * (2 - len(clusters))
    ratios = []
    for (med, n), s in zip(clusters, sig, strict=False):
        expected = s * _residual_factor(n)
        with np.errstate(invalid="ignore", divide="ignore"):
            ratios.append(float(med / expected) if expected > 0 else
                          (float("inf") if med > 0 else float("nan")))
    residual_ratio = float(np.nanmax(ratios)) if np.isfinite(ratios).any() or \
        np.isinf(ratios).any() else float("nan")
    if mean is None:
        from .mean_axis import mean_axis
        mean = mean_axis(axes) if np.any(axes.valid) else None
    scatter = float("nan")
    if mean is not None:
        ang = np.asarray(mean.angles, dtype=np.float64).reshape(-1)
        err = np.asarray(axes.direction_error, dtype=np.float64).reshape(-1)
        out = np.zeros(ang.shape, bool) if mean.outliers is None else \
            np.asarray(mean.outliers).reshape(-1)
        use = np.isfinite(ang) & np.isfinite(err) & (err > 0) & ~out
        if use.any():
            scatter = float(np.sqrt(np.mean((ang[use] / err[use]) ** 2)))
    return NoiseCheck(scatter_ratio=scatter, residual_ratio=residual_ratio,
                      residual=(residual[0], residual[1]), sigma=(sig[0], sig[1]),
                      factor=float(factor))


def _times(x: float) -> str:
    """A ratio as ``"12x"`` or ``"7370x"``."""
    return f"{x:.0f}x" if x >= 10 else f"{x:.2g}x"


def sigma_contradiction(rel: RelativePoses, sigma: float, units: str = "",
                        factor: float = SIGMA_CHECK_FACTOR) -> str | None:
    """A one-line message when a given marker noise contradicts the fits, else None.

    The noise ``sigma`` (per coordinate) contradicts the data when it exceeds ``factor`` ×
    the largest noise the fit residuals to the reference template allow (their median /
    √(2(3n − 6)/n): all of the residual taken as noise), or lies below the frame-to-frame
    estimate (:attr:`RelativePoses.sigma`) / ``factor`` — typically a value in metres for a
    recording in millimetres, or the reverse.

    Examples
    --------
    >>> import dualkin as dk
    >>> from dualkin.demo import simulate_joint
    >>> m = simulate_joint(seed=0).markers   # millimetres, 0.5 mm of noise
    >>> rel = dk.segment_poses(m.select(["ForearmR*"]), m.select(["ArmR*"]))
    >>> sigma_contradiction(rel, 0.4, "mm") is None
    True
    >>> print(sigma_contradiction(rel, 0.0005, "mm"))  # doctest: +ELLIPSIS
    the marker noise given (sigma) 0.0005 mm contradicts the fits: they show noise of 0.5... mm ...
    """
    s = float(sigma)
    u = f" {units}" if units else ""
    clusters = _clusters(rel)
    allow = [med / _residual_factor(n) for med, n in clusters]
    allow = [a for a in allow if np.isfinite(a)]
    hf = [x for x in rel.sigma[:len(clusters)] if np.isfinite(x)]
    if not allow or not hf:
        return None
    top, low = max(allow), min(hf)
    if s > factor * top:
        return (f"the marker noise given (sigma) {s:g}{u} contradicts the fits: their "
                f"residuals to the reference template allow at most {top:.3g}{u}, "
                f"{_times(s / top)} less; is the value in other units than the recording?")
    if s < low / factor:
        return (f"the marker noise given (sigma) {s:g}{u} contradicts the fits: they show "
                f"noise of {low:.3g}{u} frame to frame, {_times(low / s)} more; is the value "
                "in other units than the recording?")
    return None

