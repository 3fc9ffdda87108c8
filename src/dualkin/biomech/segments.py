"""Segment poses from marker clusters: the first link of the helical-axis chain.

:func:`segment_poses` fits each cluster's rigid pose from its reference-frame
template and expresses the segment in the reference segment's moving frame
(coordinates: the laboratory's at the reference frame k0)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from .. import _kernels as K
from .. import _se3
from .._backend import CHUNK as _CHUNK
from .._text import summary_repr
from .._validate import freeze as _freeze
from .._validate import tolerance as _tolerance
from ..errors import DegenerateMarkersError
from ..estimate.points import COLLINEAR_TOL, PoseFit, fit_displacement
from ..kinematics.displacement import Displacement

__all__ = ["RESIDUAL_FACTOR", "RelativePoses", "segment_poses"]

#: A frame's cluster fit residual above this many times its median flags the frame
#: (:meth:`RelativePoses.residual_flag`).  With Gaussian marker noise the residual RMS
#: of a cluster of n ≥ 3 markers stays below 3 × its median in 99.9 % of frames, while
#: one marker displaced by d raises it to about d √(n − 1) / n (somewhat less where the
#: rotation of the fit absorbs part of it): 20 mm for 47 mm in a cluster of 4.
RESIDUAL_FACTOR = 5.0


def _as_markers(x: Any, name: str) -> tuple[np.ndarray, np.ndarray | None]:
    """(points (T, n, 3), times or None) from an array or a MarkerData."""
    times = None
    if hasattr(x, "points") and hasattr(x, "times") and hasattr(x, "labels"):
        times = np.asarray(x.times, dtype=np.float64)
        x = x.points
    p = np.asarray(x, dtype=np.float64)
    if p.ndim != 3 or p.shape[-1] != 3:
        raise ValueError(f"{name} must have shape (T, n, 3), got {p.shape}")
    return p, times


# ------------------------------------------------------------ relative poses
@dataclass(frozen=True, eq=False)
class RelativePoses:
    """Poses of a segment relative to a reference segment: the result of :func:`segment_poses`.

    Attributes
    ----------
    poses : Displacement, shape (T,)
        P_rel(t) = P_ref(t)⁻¹ P_seg(t): the displacement of the segment from
        the reference frame k0 to frame t, seen in the reference segment's
        frame (coordinates: the laboratory's at k0).  Identity at k0; NaN
        where ``valid`` is False.
    valid : ndarray of bool, shape (T,)
        Both cluster poses could be fitted.
    gap : ndarray of bool, shape (T,)
        Some marker of either cluster is missing (NaN) in the frame; the pose
        may still be valid (fitted from the remaining markers), it is never
        interpolated.
    reference_frame : int
        The row k0 (0-based) that the poses are relative to.
    segment, reference : PoseFit
        The cluster fits (lab frame, from the k0 marker positions to frame t);
        ``reference`` is None without a reference segment.
    segment_template, reference_template : ndarray, shape (n, 3) / (m, 3)
        The markers at k0 (the fitted templates); ``reference_template`` is
        None without a reference segment.
    sigma : tuple of float
        Marker noise (per coordinate) of the segment and the reference
        clusters, estimated from rigid fits of consecutive frames
        (σ² = Σ n rms² / Σ 2(3n − 6)); 0 for the laboratory.
    segment_present, reference_present : ndarray of bool, shape (T, n) / (T, m)
        Which markers are present (finite) in each frame; what the bootstrap
        keeps as gaps (:func:`~dualkin.mean_axis_uncertainty`).  None when not
        recorded; ``reference_present`` is None without a reference segment.
    """

    __repr__ = summary_repr  # numpy-like summary, not every array in full

    poses: Displacement
    valid: np.ndarray
    gap: np.ndarray
    reference_frame: int
    segment: PoseFit
    reference: PoseFit | None
    segment_template: np.ndarray
    reference_template: np.ndarray | None
    sigma: tuple[float, float]
    segment_present: np.ndarray | None = None
    reference_present: np.ndarray | None = None

    def __post_init__(self) -> None:
        _freeze(self)

    def __len__(self) -> int:
        return int(self.valid.shape[0])

    @property
    def segment_rms(self) -> np.ndarray:
        """Fit residual of the segment cluster per frame, shape (T,).

        The RMS distance of the cluster's markers (those present) from its rigid
        template fitted onto them, in the units of the markers; NaN where the
        cluster has no pose; 0 at the reference frame (the template itself).
        """
        return np.asarray(self.segment.rms)

    @property
    def reference_rms(self) -> np.ndarray | None:
        """Fit residual of the reference cluster per frame, shape (T,); None for the lab."""
        return None if self.reference is None else np.asarray(self.reference.rms)

    def residual_threshold(self, factor: float = RESIDUAL_FACTOR
                           ) -> tuple[tuple[float, float], tuple[float, float]]:
        """Median fit residual and flag threshold of each cluster.

        Parameters
        ----------
        factor : float
            A frame is flagged where a cluster's residual exceeds ``factor`` × its
            median (over the frames with a pose, the reference frame left out).

        Returns
        -------
        (segment_median, segment_threshold), (reference_median, reference_threshold)
            The threshold is ``factor`` × median, but at least 1e-9 × the RMS radius
            of the cluster's template (so that rounding noise of exact data is not
            flagged); NaN for the reference when it is the lab, or when no frame has
            a pose.

        Examples
        --------
        >>> tpl = np.array([[0.0, 0, 0], [100, 0, 0], [0, 100, 0], [0, 0, 100]])
        >>> pts = tpl + np.random.default_rng(1).normal(0, 0.5, (40, 4, 3))
        >>> (median, threshold), reference = segment_poses(pts).residual_threshold()
        >>> bool(0.5 < median < 1.2), bool(threshold == 5 * median), reference
        (True, True, (nan, nan))
        """
        factor = _tolerance(factor, "factor", "residual_threshold")
        out = []
        for rms, tpl in ((self.segment_rms, self.segment_template),
                         (self.reference_rms, self.reference_template)):
            if rms is None or tpl is None:
                out.append((float("nan"), float("nan")))
                continue
            r = np.array(rms, dtype=np.float64)
            if 0 <= self.reference_frame < r.shape[0]:
                r[self.reference_frame] = np.nan
            r = r[np.isfinite(r)]
            med = float(np.median(r)) if r.size else float("nan")
            centred = tpl - np.nanmean(tpl, axis=0)
            radius = float(np.sqrt(np.nanmean(np.sum(centred**2, axis=-1))))
            out.append((med, max(factor * med, 1e-9 * radius)))
        return out[0], out[1]

    def residual_flag(self, factor: float = RESIDUAL_FACTOR) -> np.ndarray:
        """Frames whose fit residual exceeds ``factor`` × its median, shape (T,) bool.

        True where the segment's or the reference's residual (:attr:`segment_rms`,
        :attr:`reference_rms`) is above its threshold (:meth:`residual_threshold`):
        a marker displaced, swapped or mislabelled in those frames — the pose and
        the axis of the frame are then suspect.  Frames without a pose are not
        flagged (they are not valid anyway).

        Examples
        --------
        >>> tpl = np.array([[0.0, 0, 0], [100, 0, 0], [0, 100, 0], [0, 0, 100]])
        >>> rng = np.random.default_rng(0)
        >>> pts = tpl + rng.normal(0, 0.5, (50, 4, 3))   # 0.5 mm of noise
        >>> pts[20:24, 1] += [47.0, 0, 0]                # one marker displaced by 47 mm
        >>> np.flatnonzero(segment_poses(pts).residual_flag()).tolist()
        [20, 21, 22, 23]
        """
        (_, ts), (_, tr) = self.residual_threshold(factor)
        with np.errstate(invalid="ignore"):
            flag = np.asarray(self.segment_rms > ts)
            if self.reference_rms is not None:
                flag = flag | (self.reference_rms > tr)
        return flag & self.valid


def segment_poses(markers: Any, reference_markers: Any = None, *, reference_frame: int = 0,
                  method: Literal["svd", "lines"] = "svd", min_markers: int = 3,
                  collinear_tol: float = COLLINEAR_TOL) -> RelativePoses:
    """Poses of a marker cluster relative to its reference-frame pose, in a reference segment.

    Parameters
    ----------
    markers : array_like (T, n, 3) or MarkerData
        Trajectories of the segment's n ≥ 3 markers (NaN = missing).
    reference_markers : array_like (T, m, 3) or MarkerData, optional
        Trajectories of the reference segment's markers; None: the laboratory.
    reference_frame : int
        The row k0 (0-based, negative counts from the end; not the file's frame
        number: :meth:`MarkerData.rows_of_frames` converts) whose marker positions
        are the templates.  If some marker of either cluster is missing there, or a
        cluster is collinear or all its markers coincide (zeros written for
        missing markers), the template falls forward: the next frame where all
        markers of both clusters are present and spread is used (or, if there
        is none after k0, the first such frame of the trial); the result
        records the frame used.  Only k0 is checked unless it is unusable.
    method, min_markers, collinear_tol
        As in :func:`~dualkin.fit_displacement`.

    Returns
    -------
    RelativePoses
        ``poses`` (T,): P_rel(t) = P_ref(t)⁻¹ P_seg(t), where P_seg(t) maps the
        segment's k0 markers onto its frame-t markers (least squares) and
        P_ref(t) likewise for the reference cluster; ``valid``; ``gap``.

    Raises
    ------
    ValueError
        Shapes other than (T, n, 3), or different T.
    DegenerateMarkersError
        Fewer than 3 markers, or no frame with all markers present.

    Examples
    --------
    >>> tpl = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])
    >>> R = dk.Displacement.exp(dk.DualVector([[0.0, 0, 0], [0.0, 0, 0.5]], 0.0))
    >>> rel = segment_poses(R[:, None].apply(tpl))
    >>> rel.reference_frame, rel.valid
    (0, array([ True,  True]))
    >>> bool(rel.poses.allclose(R))
    True
    """
    collinear_tol = _tolerance(collinear_tol, "collinear_tol", "segment_poses")
    seg, _ = _as_markers(markers, "markers")
    T = seg.shape[0]
    ref = None
    if reference_markers is not None:
        ref, _ = _as_markers(reference_markers, "reference_markers")
        if ref.shape[0] != T:
            raise ValueError(
                f"segment_poses: markers of shape {seg.shape} and reference_markers of shape "
                f"{ref.shape} have different numbers of frames"
            )
    for name, p in (("markers", seg), ("reference_markers", ref)):
        if p is not None and p.shape[1] < 3:
            raise DegenerateMarkersError(
                f"segment_poses: {name} has {p.shape[1]} markers; a rigid pose needs 3"
            )
    if T == 0:
        raise DegenerateMarkersError("segment_poses: no frames")
    k0 = int(reference_frame)
    if not -T <= k0 < T:
        raise ValueError(f"segment_poses: reference_frame {k0} is out of range for {T} frames")
    k0 = _template_frame(seg, ref, k0 % T, collinear_tol)
    return _relative_poses(seg, ref, k0, method, min_markers, collinear_tol, noise=True)


def _usable(seg: np.ndarray, ref: np.ndarray | None, frames: slice | np.ndarray,
            collinear_tol: float) -> np.ndarray:
    """Which of ``frames`` can be the template: all markers present, clusters not collinear."""
    ok: np.ndarray | None = None
    for p in (seg, ref):
        if p is None:
            continue
        q = p[frames]
        full = np.isfinite(q).all(axis=(1, 2))
        q = np.where(full[:, None, None], q, 0.0)
        x = q - q.mean(axis=1, keepdims=True)
        sv = np.linalg.svd(x, compute_uv=False)
        with np.errstate(invalid="ignore", divide="ignore"):
            # sv[:, 0] > 0: markers that all coincide (e.g. zeros for missing markers) are no
            # template; 0 >= tol * 0 must not pass them
            good = full & (sv[:, 1] >= collinear_tol * sv[:, 0]) & (sv[:, 0] > 0)
        ok = good if ok is None else ok & good
    assert ok is not None
    return ok


def _template_frame(seg: np.ndarray, ref: np.ndarray | None, k0: int,
                    collinear_tol: float) -> int:
    """k0 if it is usable as the template, else the first usable frame after k0, else the first
    usable one before it (searched in growing chunks, so a usable k0 costs one frame)."""
    if _usable(seg, ref, slice(k0, k0 + 1), collinear_tol)[0]:
        return k0
    T = seg.shape[0]
    for lo, hi in ((k0 + 1, T), (0, k0)):
        step = 256
        s = lo
        while s < hi:
            e = min(hi, s + step)
            ok = _usable(seg, ref, slice(s, e), collinear_tol)
            if np.any(ok):
                return s + int(np.argmax(ok))
            s, step = e, min(4 * step, 65536)
    raise DegenerateMarkersError(
        "segment_poses: no frame has all markers of the cluster(s) present (and not "
        "collinear), so there is no reference frame"
    )


def _relative_poses(seg: np.ndarray, ref: np.ndarray | None, k0: int,
                    method: Literal["svd", "lines"], min_markers: int, collinear_tol: float,
                    *, noise: bool, sigma: tuple[float, float] | None = None) -> RelativePoses:
    """The fits and relative poses for a known template frame k0 (with the noise estimate
    when ``noise``, else ``sigma`` or NaN)."""
    seg_present = np.isfinite(seg).all(axis=2)
    gap = ~seg_present.all(axis=1)
    ref_present = None
    if ref is not None:
        ref_present = np.isfinite(ref).all(axis=2)
        gap |= ~ref_present.all(axis=1)
    tpl = seg[k0].copy()
    sfit = fit_displacement(tpl, seg, method=method, min_markers=min_markers,
                            collinear_tol=collinear_tol)
    P = sfit.displacement
    valid = sfit.valid
    rfit = None
    rtpl = None
    if ref is not None:
        rtpl = ref[k0].copy()
        rfit = fit_displacement(rtpl, ref, method=method, min_markers=min_markers,
                                collinear_tol=collinear_tol)
        # P_ref⁻¹ P_seg = (Q_refᵀ Q_seg, Q_refᵀ ρ_seg − Q_refᵀ ρ_ref), Q_refᵀ as a view
        Qi = np.swapaxes(rfit.displacement.rotation, -1, -2)
        ri = -K.matvec(Qi, rfit.displacement.translation)
        Q, rho = _se3.compose(Qi, ri, P.rotation, P.translation)
        del Qi, ri
        valid = valid & rfit.valid
    else:
        Q, rho = np.array(P.rotation), np.array(P.translation)
    # the reference frame is the identity exactly (not a fit of noise to itself)
    Q[k0] = np.eye(3)
    rho[k0] = 0.0
    if noise:
        sigma = (_noise_sigma(seg, method, min_markers),
                 0.0 if ref is None else _noise_sigma(ref, method, min_markers))
    elif sigma is None:
        sigma = (float("nan"), 0.0 if ref is None else float("nan"))
    return RelativePoses(
        poses=Displacement._new(Q, rho), valid=valid, gap=gap, reference_frame=k0,
        segment=sfit, reference=rfit, segment_template=tpl, reference_template=rtpl,
        sigma=sigma, segment_present=seg_present, reference_present=ref_present,
    )


def _noise_sigma(markers: np.ndarray, method: Literal["svd", "lines"],
                 min_markers: int) -> float:
    """Marker noise σ (per coordinate) from rigid fits of consecutive frames.

    Each frame t is fitted onto frame t + 1; with independent noise σ in both,
    E Σ‖r‖² = 2σ²(3n − 6) per pair (n markers used), so the pooled estimate is
    σ² = Σ n rms² / Σ 2(3n − 6).  (Fits to one common template would share its
    noise, which then does not average out.)  Non-rigidity (skin motion)
    counts as noise.
    """
    if markers.shape[0] < 2:
        return float("nan")
    ss = 0.0
    dof = 0.0
    T = markers.shape[0] - 1
    step = 4 * _CHUNK  # in pieces: only n_used and rms are kept
    for s in range(0, T, step):
        e = min(T, s + step)
        fit = fit_displacement(markers[s:e], markers[s + 1:e + 1], method=method,
                               min_markers=min_markers)
        n = fit.n_used[fit.valid].astype(np.float64)
        ss += float((n * fit.rms[fit.valid] ** 2).sum())
        dof += float((2.0 * (3.0 * n - 6.0)).sum())
    if dof == 0.0:
        return float("nan")
    return float(np.sqrt(ss / dof))


def _inputs(segment: Any, reference: Any, reference_frame: int, times: Any, rate: Any,
            method: Literal["svd", "lines"], min_markers: int
            ) -> tuple[RelativePoses | None, Displacement, np.ndarray, np.ndarray, np.ndarray,
                       np.ndarray | None]:
    """(rel or None, poses (T,), valid, gap, times (T,), times given?)."""
    file_times = None
    rel: RelativePoses | None
    if isinstance(segment, RelativePoses):
        if reference is not None:
            raise ValueError("pass reference markers to segment_poses, not with RelativePoses")
        rel = segment
    elif isinstance(segment, Displacement):
        if reference is not None:
            raise ValueError("a reference segment needs marker trajectories, not poses")
        if segment.ndim != 1:
            raise ValueError(f"poses must have batch shape (T,), got {segment.shape}")
        rel = None
    else:
        _, file_times = _as_markers(segment, "segment")
        rel = segment_poses(segment, reference, reference_frame=reference_frame,
                            method=method, min_markers=min_markers)
    if rel is not None:
        poses, valid, gap = rel.poses, rel.valid, rel.gap
    else:
        poses = segment
        valid = np.isfinite(poses.rotation).all(axis=(-2, -1)) & np.isfinite(
            poses.translation).all(axis=-1)
        gap = ~valid
    T = len(valid)
    if times is not None and rate is not None:
        raise ValueError("give times or rate, not both")
    if times is not None:
        t = np.asarray(times, dtype=np.float64)
        if t.shape != (T,):
            raise ValueError(f"times must have shape ({T},), got {t.shape}")
        given: np.ndarray | None = t
    elif rate is not None:
        t = np.arange(T) / float(rate)
        given = t
    elif file_times is not None:
        t = file_times
        given = t
    else:
        t = np.arange(T, dtype=np.float64)
        given = None
    return rel, poses, valid, gap, t, given


