"""Uncertainty of a trial's mean helical axis by parametric bootstrap.

The first-order errors of :func:`~dualkin.fha_error` describe one axis.  The
mean axis of a trial is better than one axis, but not by √N: every axis is
expressed in the reference cluster's frame at the reference frame k0, and
the error of those k0 markers is common to all of them.  The parametric
bootstrap measures the whole chain instead: it rebuilds noise-free marker
trajectories from the fitted cluster poses, adds a fresh error to every
coordinate of every frame, k0 included — gaps stay gaps — and repeats the
analysis; the scatter of the replicates' mean axes about the noise-free one
is the uncertainty of the mean axis.

The error is drawn from one of two models.  ``noise="residual"`` (the
default, the headline figure): a stationary Gaussian series with the power
spectrum of the clusters' fit residuals to their reference template, which
hold the slow soft-tissue artefact of skin markers as well as the noise.
``noise="marker"``: white noise of the frame-to-frame marker σ, the precision
the markers alone would allow (reported beside the headline as ``marker_*``).
The design and its measured coverage: docs/helical-axes.md.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from .. import _kernels as K
from .._validate import freeze
from ..estimate.points import COLLINEAR_TOL as _COLLINEAR
from .fha import finite_helical_axes
from .isa import instantaneous_helical_axes
from .mean_axis import MeanAxis
from .segments import RelativePoses, _as_markers, _relative_poses, segment_poses

__all__ = ["AxisUncertainty", "inverse_variance_weights", "mean_axis_uncertainty"]

#: Upper bound of the 95th percentile of |x| / RMS(|x|) for a two-dimensional Gaussian x of
#: any anisotropy (1.73 when isotropic, 1.96 when degenerate to one dimension).
_BOUND_95 = 1.959964


def inverse_variance_weights(axes: Any) -> np.ndarray | None:
    """Weights 1/e² of the valid axes from their predicted direction errors e, shape (K,).

    Returns None when no valid axis has a finite, positive predicted error
    (then an unweighted mean is the only choice).

    Examples
    --------
    >>> import dualkin as dk
    >>> tpl = np.array([[0.0, 0, 0], [100, 0, 0], [0, 100, 0], [0, 0, 100]])
    >>> R = dk.Displacement.exp(dk.DualVector(np.radians([0.0, 2, 20, 40])[:, None] * [0, 0, 1], 0))
    >>> w = inverse_variance_weights(finite_helical_axes(R[:, None].apply(tpl), sigma=0.5))
    >>> w > 0  # not valid: weight 0
    array([False, False,  True,  True])
    >>> print(f"{w[3] / w[2]:.6f}")  # the error grows as 1/sin(α/2)
    3.879385
    >>> inverse_variance_weights(finite_helical_axes(R)) is None  # poses only: no errors
    True
    """
    err = np.asarray(axes.direction_error, dtype=np.float64)
    ok = np.isfinite(err) & (err > 0) & np.asarray(axes.valid)
    if not ok.any():
        return None
    w: np.ndarray = np.zeros_like(err)
    w[ok] = 1.0 / err[ok] ** 2
    return w


@dataclass(frozen=True, eq=False, repr=False)
class AxisUncertainty:
    """The uncertainty of a mean axis: the result of :func:`mean_axis_uncertainty`.

    Attributes
    ----------
    mean : MeanAxis
        The mean axis of the data.
    direction_rms : float
        RMS angle (radians) between the replicates' mean axes and the
        noise-free one, under the error model ``noise`` (the headline figure).
    direction_95 : float
        95 % bound 1.96 · direction_rms.  A direction error has two degrees of
        freedom; for a Gaussian error of that RMS the 95th percentile of its
        size lies between √(ln 20) = 1.73 × RMS (isotropic) and 1.96 × RMS (all
        of it in one direction), so 1.96 × RMS bounds it whatever the anisotropy,
        and is more stable than the empirical percentile of a few dozen replicates.
    position_rms, position_95 : float
        Likewise for the distance between the axes at the mean point (length
        units of the markers); also two-dimensional.
    n : int
        Replicates that gave a mean axis.
    sigma : tuple of float
        Marker noise used (segment, reference) by the marker-noise model.
    directions, points : ndarray, shape (n, 3)
        The replicates' mean directions (oriented like ``mean``) and points.
    noise : {"residual", "marker"}
        The error model of the headline figures: the clusters' fit residuals to their
        reference template, with their spectrum, or white marker noise of ``sigma``.
    residual_sigma : tuple of float
        RMS per coordinate of the residual model's error (segment, reference; 0 for the
        lab; NaN with ``noise="marker"``).
    marker_direction_rms, marker_direction_95, marker_position_rms, marker_position_95 : float
        The same figures under white marker noise of ``sigma`` alone: the precision the
        markers would allow if the clusters were rigid on the bone (with ``noise="marker"``
        equal to the headline ones).
    marker_n : int
        Replicates of the marker-noise model that gave a mean axis.

    Examples
    --------
    >>> from dualkin.demo import simulate_joint, ARM_LABELS, FOREARM_LABELS
    >>> demo = simulate_joint(n_frames=100, noise_mm=0.2, seed=1)
    >>> u = mean_axis_uncertainty(demo.markers.select(list(FOREARM_LABELS)),
    ...                           demo.markers.select(list(ARM_LABELS)), n_boot=3,
    ...                           min_angle=np.radians(10))
    >>> u.n, u.directions.shape, round(u.direction_95 / u.direction_rms, 2)
    (3, (3, 3), 1.96)
    >>> u.noise, u.marker_n  # white noise: the two figures agree (to the replicates' scatter)
    ('residual', 3)
    >>> true_u = demo.axis_in_lab(0)[0]  # the hinge in the arm frame at k0 = 0
    >>> bool(np.degrees(np.arccos(abs(u.mean.direction @ true_u))) < u.direction_95_deg)
    True
    """

    mean: MeanAxis
    direction_rms: float
    direction_95: float
    position_rms: float
    position_95: float
    n: int
    sigma: tuple[float, float]
    directions: np.ndarray
    points: np.ndarray
    noise: str = "marker"
    residual_sigma: tuple[float, float] = (float("nan"), float("nan"))
    marker_direction_rms: float = float("nan")
    marker_direction_95: float = float("nan")
    marker_position_rms: float = float("nan")
    marker_position_95: float = float("nan")
    marker_n: int = 0

    def __post_init__(self) -> None:
        freeze(self)

    def __repr__(self) -> str:
        return (f"AxisUncertainty(direction_rms={self.direction_rms_deg:.3g} deg, "
                f"direction_95={self.direction_95_deg:.3g} deg, "
                f"position_rms={self.position_rms:.3g}, position_95={self.position_95:.3g}, "
                f"n={self.n}, noise={self.noise!r}, "
                f"marker_direction_95={self.marker_direction_95_deg:.3g} deg, "
                f"marker_position_95={self.marker_position_95:.3g}, mean={self.mean!r})")

    @property
    def direction_rms_deg(self) -> float:
        """:attr:`direction_rms` in degrees."""
        return float(np.degrees(self.direction_rms))

    @property
    def direction_95_deg(self) -> float:
        """:attr:`direction_95` in degrees."""
        return float(np.degrees(self.direction_95))

    @property
    def marker_direction_rms_deg(self) -> float:
        """:attr:`marker_direction_rms` in degrees."""
        return float(np.degrees(self.marker_direction_rms))

    @property
    def marker_direction_95_deg(self) -> float:
        """:attr:`marker_direction_95` in degrees."""
        return float(np.degrees(self.marker_direction_95))


def _noise_free(rel: RelativePoses) -> tuple[np.ndarray, np.ndarray | None]:
    """Marker trajectories rebuilt from the fitted cluster poses; NaN where the data are."""
    s = rel.segment.displacement[:, None].apply(rel.segment_template)
    if rel.segment_present is not None:
        s[~rel.segment_present] = np.nan
    r = None
    if rel.reference is not None and rel.reference_template is not None:
        r = rel.reference.displacement[:, None].apply(rel.reference_template)
        if rel.reference_present is not None:
            r[~rel.reference_present] = np.nan
    return s, r


@dataclass(frozen=True, eq=False)
class _ResidualModel:
    """The error process of one cluster, estimated from its fits to the reference template.

    ``power`` (F,) is the pooled power spectrum (``numpy.fft.rfft`` bins of the T frames) of
    one marker coordinate in the cluster's own frame, with the degrees of freedom absorbed by
    the fit given back; ``sigma`` the per-coordinate RMS it implies; ``rotation`` (T, 3, 3)
    turns the cluster's frame at k0 into its frame at t.
    """

    power: np.ndarray
    sigma: float
    rotation: np.ndarray
    n_frames: int

    def draw(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """A fresh error series of the n markers, shape (T, n, 3), in laboratory axes."""
        F = self.power.shape[0]
        amp = np.sqrt(self.power)[:, None, None]
        z = rng.standard_normal((F, n, 3)) + 1j * rng.standard_normal((F, n, 3))
        z *= amp * np.sqrt(0.5)
        z[0] = 0.0  # a constant offset is another rigid cluster: it moves no pose
        if self.n_frames % 2 == 0:
            z[-1] = amp[-1] * rng.standard_normal((n, 3))
        e = np.fft.irfft(z, n=self.n_frames, axis=0) * np.sqrt(self.n_frames)
        out: np.ndarray = K.matvec(self.rotation[:, None], e)
        return out


def _residual_model(markers: np.ndarray, fit: Any, template: np.ndarray) -> _ResidualModel:
    """The error model of a cluster from its residuals to the fitted reference template.

    The residual of frame t, taken back into the cluster's frame at k0, is
    dₜ = Π(eₜ − e_k0): the markers' error eₜ at t minus that at k0, less what the rigid fit
    absorbed (Π, a projection that keeps 3n − 6 of the 3n coordinates).  Centred over the
    trial it is Π(eₜ − ē), whose spectrum is that of the error (without its constant part,
    which moves no pose).  The power of all 3n coordinates is pooled (markers taken as
    independent and alike) and scaled by 3n / (3n − 6), what the projection took.
    """
    T, n = markers.shape[:2]
    Q = np.asarray(fit.displacement.rotation)
    ok = np.isfinite(markers).all(axis=-1) & np.asarray(fit.valid)[:, None]
    hat = fit.displacement[:, None].apply(template)
    with np.errstate(invalid="ignore"):
        d = K.matvec(np.swapaxes(Q, -1, -2)[:, None], markers - hat)
    d = np.where(ok[..., None], d, 0.0)
    cnt = ok.sum(axis=0)  # (n,)
    mean = d.sum(axis=0) / np.maximum(cnt, 1)[:, None]
    d = np.where(ok[..., None], d - mean, 0.0)
    frac = float(cnt.sum()) / float(T * n)
    if frac == 0.0 or 3 * n - 6 <= 0:
        power = np.zeros(T // 2 + 1)
    else:
        X = np.fft.rfft(d, axis=0) / np.sqrt(T)
        power = (np.abs(X) ** 2).mean(axis=(1, 2)) / frac * (3.0 * n / (3.0 * n - 6.0))
    rot = np.where(np.isfinite(Q), Q, np.eye(3))
    # the RMS per coordinate of the series the spectrum gives (Parseval)
    w = np.full(power.shape, 2.0)
    w[0] = 1.0
    if T % 2 == 0:
        w[-1] = 1.0
    sigma = float(np.sqrt((w * power)[1:].sum() / T))
    return _ResidualModel(power=power, sigma=sigma, rotation=rot, n_frames=T)


def _replicate(rel: RelativePoses, s: np.ndarray, r: np.ndarray | None) -> RelativePoses:
    """The relative poses of replicate markers, at the data's template frame, no noise fit."""
    method: Any = "svd"
    return _relative_poses(s, r, rel.reference_frame, method, rel.segment.min_markers,
                           _COLLINEAR, noise=False, sigma=rel.sigma)


def _analyse(rel: RelativePoses, kind: str, times: np.ndarray, sigma: float | None,
             kwargs: dict[str, Any], robust: bool) -> MeanAxis | None:
    """The (inverse-variance weighted) mean axis of the relative poses, or None."""
    if kind == "isa":
        axes: Any = instantaneous_helical_axes(rel, times=times, sigma=sigma, **kwargs)
    else:
        axes = finite_helical_axes(rel, times=times, sigma=sigma, **kwargs)
    if not np.any(axes.valid):
        return None
    return axes.mean(weights=inverse_variance_weights(axes), robust=robust)


def mean_axis_uncertainty(segment: Any, reference: Any = None, *,
                          kind: Literal["fha", "isa"] = "fha", n_boot: int = 30,
                          seed: int | None = 0, sigma: float | None = None,
                          reference_frame: int = 0, times: Any = None, robust: bool = False,
                          method: Literal["fha", "isa"] | None = None,
                          noise: Literal["residual", "marker"] = "residual",
                          markers: Any = None,
                          **axes_kwargs: Any) -> AxisUncertainty:
    """The mean helical axis of a trial and its uncertainty, by parametric bootstrap.

    Parameters
    ----------
    segment, reference : array_like (T, n, 3) / (T, m, 3) or MarkerData, or RelativePoses
        Marker trajectories of the moving and the reference segment
        (reference None: the laboratory); or the already fitted poses of
        :func:`~dualkin.segment_poses` (then ``reference`` is None, and their
        fits, template frame and noise estimate are reused, not recomputed).
    kind : {"fha", "isa"}
        Finite (:func:`~dualkin.finite_helical_axes`) or instantaneous
        (:func:`~dualkin.instantaneous_helical_axes`) helical axes.
    n_boot : int
        Number of replicates of each model (≥ 2; 30 gives the RMS to about ±13 %).
    seed : int or None
        Seed of the replicates' noise (the marker-noise replicates draw from
        ``default_rng(seed)``, as in the first release).
    sigma : float, optional
        Marker noise per coordinate of the marker-noise model and of the axes'
        first-order errors (hence the weights); default: the one estimated from
        the fits (for each cluster).
    reference_frame : int
        As in :func:`~dualkin.segment_poses` (ignored with RelativePoses: theirs is used).
    times : array_like (T,), optional
        Frame times (default: the MarkerData's, else frame numbers).
    robust : bool
        Use the robust mean axis (outliers left out, see :func:`~dualkin.mean_axis`)
        for the data and for every replicate.
    method : {"fha", "isa"}, optional
        Deprecated name of ``kind`` (a DeprecationWarning): in dualkin ``method=``
        names the marker fit ("svd" or "lines").
    noise : {"residual", "marker"}
        The error model of the headline figures (see Notes); with "residual" the
        marker-noise figures are computed too (twice the work).
    markers : (segment, reference) array_like, optional
        With RelativePoses and ``noise="residual"``: the marker trajectories
        (T, n, 3) / (T, m, 3) they were fitted from (reference None for the lab).
    **axes_kwargs
        Passed to the axes function (``mode``, ``min_angle``, ``smoothing``,
        ``min_speed``, …).

    Returns
    -------
    AxisUncertainty
        The data's mean axis (weighted by :func:`inverse_variance_weights`) and
        the RMS and 95 % scatter of the replicates' mean axes.

    Raises
    ------
    ValueError
        If ``n_boot`` < 2, or no axis of the data is valid; RelativePoses
        without ``markers`` for the residual model.

    Notes
    -----
    The residual model.  Taken back into its cluster's frame, the fit residual
    of marker i at frame t to the reference template is dᵢ(t) = Π[eᵢ(t) − eᵢ(k0)],
    eᵢ the marker's error (noise and soft-tissue artefact) and Π what remains of
    the 3n coordinates after the rigid fit absorbed 6.  Centred over the trial
    it is Π[eᵢ(t) − ēᵢ]: the error with its time structure.  Its power spectrum,
    pooled over the coordinates and scaled by 3n / (3n − 6), is the model; each
    replicate draws a fresh stationary Gaussian series of that spectrum for
    every marker, at every frame including k0, so that the error all axes share
    (that of the template) is drawn afresh too.  No resampling of frames can
    see that shared error.  On white noise the model is white noise of the
    marker σ and both figures agree; on skin markers the headline is often ten
    times the marker-noise figure.

    Examples
    --------
    >>> from dualkin.demo import simulate_joint, ARM_LABELS, FOREARM_LABELS
    >>> demo = simulate_joint(n_frames=200, seed=1)
    >>> u = mean_axis_uncertainty(demo.markers.select(list(FOREARM_LABELS)),
    ...                           demo.markers.select(list(ARM_LABELS)), n_boot=5,
    ...                           min_angle=np.radians(10))
    >>> 0.0 < u.direction_rms_deg < 5.0
    True
    """
    if int(n_boot) < 2:
        raise ValueError(f"mean_axis_uncertainty: n_boot must be >= 2, got {n_boot}")
    if method is not None:  # the first release's name; ``method=`` means the fit elsewhere
        warnings.warn("mean_axis_uncertainty(method=...) is deprecated; use kind='fha' or 'isa' "
                      "(method= names the marker fit, 'svd' or 'lines', everywhere else)",
                      DeprecationWarning, stacklevel=2)
        kind = method
    if kind not in ("fha", "isa"):
        raise ValueError(f"mean_axis_uncertainty: kind must be 'fha' or 'isa', got {kind!r}")
    if noise not in ("residual", "marker"):
        raise ValueError(
            f"mean_axis_uncertainty: noise must be 'residual' or 'marker', got {noise!r}")
    if sigma is not None and not (np.isfinite(sigma) and sigma >= 0):
        raise ValueError(f"mean_axis_uncertainty: sigma must be finite and >= 0, got {sigma}")
    if isinstance(segment, RelativePoses):
        if reference is not None:
            raise ValueError("mean_axis_uncertainty: the reference is part of the RelativePoses; "
                             "pass reference=None with them")
        if segment.segment_present is None or (
                segment.reference is not None and segment.reference_present is None):
            raise ValueError("mean_axis_uncertainty: these RelativePoses do not record which "
                             "markers are present; pass the marker trajectories instead")
        rel = segment
        if times is None:
            times = np.arange(len(rel), dtype=float)
    else:
        seg, seg_times = _as_markers(segment, "segment")
        ref = None if reference is None else _as_markers(reference, "reference")[0]
        if times is None:
            times = seg_times if seg_times is not None else np.arange(seg.shape[0], dtype=float)
        if markers is not None:
            raise ValueError("mean_axis_uncertainty: markers= goes with RelativePoses; the "
                             "marker trajectories are already given")
        markers = (seg, ref)
        rel = segment_poses(seg, ref, reference_frame=reference_frame)
    times = np.asarray(times, dtype=np.float64)
    has_ref = rel.reference is not None
    sig = (float(sigma), float(sigma) if has_ref else 0.0) if sigma is not None \
        else (float(rel.sigma[0]), float(rel.sigma[1]))
    mean = _analyse(rel, kind, times, sigma, axes_kwargs, robust)
    if mean is None:
        raise ValueError("mean_axis_uncertainty: no valid axis in the data")
    models = None
    if noise == "residual":
        if markers is None:
            raise ValueError(
                "mean_axis_uncertainty: the noise model of the fit residuals needs the marker "
                "trajectories the RelativePoses were fitted from: pass markers=(segment, "
                "reference), or noise='marker' for the marker-noise-only figure")
        models = _models(rel, markers)
    s_hat, r_hat = _noise_free(rel)
    # The noise-free trajectories are rigid images of the templates by the fitted poses, so
    # their fits return those poses (to rounding, ~1e-12 relative): their mean axis is the
    # data's, and is not computed again.
    rng = np.random.default_rng(seed)

    def white(shape: tuple[int, ...], which: int) -> np.ndarray:
        out: np.ndarray = sig[which] * rng.standard_normal(shape)
        return out

    marker = _scatter(rel, mean, s_hat, r_hat, white, kind, times, sigma, axes_kwargs,
                      robust, int(n_boot))
    if models is None:
        head, res_sig = marker, (float("nan"), float("nan"))
    else:
        rng_r = np.random.default_rng(None if seed is None else [int(seed), 1])
        mods = models

        def artefact(shape: tuple[int, ...], which: int) -> np.ndarray:
            m = mods[which]
            assert m is not None
            return m.draw(rng_r, shape[1])

        head = _scatter(rel, mean, s_hat, r_hat, artefact, kind, times, sigma, axes_kwargs,
                        robust, int(n_boot))
        res_sig = (models[0].sigma, 0.0 if models[1] is None else models[1].sigma)
    a_rms, d_rms, dirs, pts = head
    ma_rms, md_rms = marker[0], marker[1]
    return AxisUncertainty(
        mean=mean,
        direction_rms=a_rms,
        direction_95=_BOUND_95 * a_rms,
        position_rms=d_rms,
        position_95=_BOUND_95 * d_rms,
        n=len(dirs), sigma=sig,
        directions=dirs, points=pts,
        noise=noise, residual_sigma=res_sig,
        marker_direction_rms=ma_rms, marker_direction_95=_BOUND_95 * ma_rms,
        marker_position_rms=md_rms, marker_position_95=_BOUND_95 * md_rms,
        marker_n=len(marker[2]),
    )


def _models(rel: RelativePoses, markers: Any
            ) -> tuple[_ResidualModel, _ResidualModel | None]:
    """The residual error models of the segment and the reference cluster."""
    try:
        seg, ref = markers
    except (TypeError, ValueError):
        raise ValueError("mean_axis_uncertainty: markers must be (segment, reference) "
                         "marker trajectories") from None
    out: list[_ResidualModel | None] = []
    for name, x, fit, tpl in (("segment", seg, rel.segment, rel.segment_template),
                              ("reference", ref, rel.reference, rel.reference_template)):
        if fit is None or tpl is None:
            if x is not None:
                raise ValueError("mean_axis_uncertainty: reference markers given for "
                                 "RelativePoses without a reference segment")
            out.append(None)
            continue
        if x is None:
            raise ValueError(f"mean_axis_uncertainty: the {name} markers are missing")
        p = _as_markers(x, name)[0]
        if p.shape != (len(rel), tpl.shape[0], 3):
            raise ValueError(f"mean_axis_uncertainty: {name} markers of shape {p.shape} do "
                             f"not fit these RelativePoses ({len(rel)} frames, "
                             f"{tpl.shape[0]} markers)")
        out.append(_residual_model(p, fit, tpl))
    assert out[0] is not None
    return out[0], out[1]


def _scatter(rel: RelativePoses, centre: MeanAxis, s_hat: np.ndarray, r_hat: np.ndarray | None,
             draw: Any, kind: str, times: np.ndarray, sigma: float | None,
             kwargs: dict[str, Any], robust: bool, n_boot: int
             ) -> tuple[float, float, np.ndarray, np.ndarray]:
    """RMS angle and distance of the replicates' mean axes about ``centre``, and the
    replicates' directions and points; ``draw(shape, 0 | 1)`` is the error of a cluster."""
    dirs, pts, ang, dist = [], [], [], []
    for _ in range(n_boot):
        s_b = s_hat + draw(s_hat.shape, 0)
        r_b = None if r_hat is None else r_hat + draw(r_hat.shape, 1)
        try:
            m = _analyse(_replicate(rel, s_b, r_b), kind, times, sigma, kwargs, robust)
        except ValueError:  # a replicate without a reference frame or valid axes
            m = None
        if m is None:
            continue
        u = m.direction if float(m.direction @ centre.direction) >= 0 else -m.direction
        dirs.append(u)
        pts.append(m.point)
        ang.append(float(np.arctan2(K.norm(K.cross(u, centre.direction)),
                                    abs(float(u @ centre.direction)))))
        dist.append(float(m.distance_to(centre.point)))
    if len(ang) < 2:
        raise ValueError("mean_axis_uncertainty: fewer than 2 replicates gave a mean axis")
    a, d = np.asarray(ang), np.asarray(dist)
    return (float(np.sqrt(np.mean(a * a))), float(np.sqrt(np.mean(d * d))),
            np.asarray(dirs), np.asarray(pts))
