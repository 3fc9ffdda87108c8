"""Helical axes of one segment relative to another, from marker trajectories.

The chain is: marker clusters → cluster poses (:func:`~dualkin.fit_displacement`)
→ the relative pose of the segment in the reference segment's frame
(:func:`segment_poses`) → finite helical axes between frames
(:func:`finite_helical_axes`) or instantaneous helical axes from the twist
(:func:`instantaneous_helical_axes`) → the mean axis of a trial and its
dispersion (:func:`mean_axis`).  :func:`fha_error` gives the first-order
(Woltring-type) error of a finite helical axis from marker noise.

Coordinates.  Every axis is expressed in the coordinates of the *reference
segment's moving frame*, chosen to coincide with the laboratory frame at the
reference frame k0: a point fixed to the reference segment keeps the
coordinates it had in the laboratory at k0.  Without a reference segment
this is simply the laboratory frame.
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np

from ..kinematics.displacement import Displacement
from .axes import HelicalAxes
from .error_model import _errors
from .segments import _inputs

__all__ = ["MIN_ANGLE", "finite_helical_axes"]

#: Default smallest rotation of a finite helical axis (5°): below it the axis
#: is dominated by marker noise (its error grows as 1/angle, see :func:`fha_error`).
MIN_ANGLE = float(np.radians(5.0))

#: Rows of the frame-pair angle table computed at once by the step search.
_BLOCK = 512


def _step_partners(Q: np.ndarray, valid: np.ndarray, min_angle: float,
                   max_step: int | None) -> np.ndarray:
    """For each frame k, the first later valid frame j whose rotation from k is ≥ min_angle.

    trace(Q_kᵀ Q_j) = 1 + 2 cos(angle), so the test is a comparison of traces,
    computed block-wise as a (rows × columns) matrix product of the flattened
    rotations (columns limited to k + max_step).  Returns j (−1 where there is none).
    """
    T = Q.shape[0]
    F = np.where(valid[:, None], Q.reshape(T, 9), 0.0)
    thr = 1.0 + 2.0 * np.cos(min_angle)
    out = np.full(T, -1, dtype=np.int64)
    for lo in range(0, T, _BLOCK):
        hi = min(lo + _BLOCK, T)
        c_hi = T if max_step is None else min(T, hi + max_step)
        cols = np.arange(lo, c_hi)
        rows = np.arange(lo, hi)
        tr = F[lo:hi] @ F[lo:c_hi].T
        ahead = cols[None, :] - rows[:, None]
        cand = (tr <= thr) & valid[None, lo:c_hi] & (ahead > 0)
        if max_step is not None:
            cand &= ahead <= max_step
        has = cand.any(axis=1) & valid[lo:hi]
        out[lo:hi] = np.where(has, lo + np.argmax(cand, axis=1), -1)
    return out


def finite_helical_axes(segment: Any, reference: Any = None, *,
                        mode: Literal["reference", "step"] = "reference",
                        min_angle: float = MIN_ANGLE, step: int | None = None,
                        max_step: int | None = None, times: Any = None, rate: float | None = None,
                        sigma: float | None = None, reference_frame: int = 0,
                        method: Literal["svd", "lines"] = "svd",
                        min_markers: int = 3) -> HelicalAxes:
    """Finite helical axes of a segment relative to a reference segment.

    Parameters
    ----------
    segment : array_like (T, n, 3), MarkerData, RelativePoses or Displacement (T,)
        The segment's marker trajectories, or poses already relative (from
        :func:`segment_poses`, or any displacements P(t); then the errors are NaN).
    reference : array_like (T, m, 3) or MarkerData, optional
        The reference segment's markers (None: the laboratory).
    mode : {"reference", "step"}
        ``"reference"``: the screw of P_rel(t), the displacement from the
        reference frame k0 to each frame t (start = k0, end = t).
        ``"step"``: for each frame k, the screw of P_rel(j) P_rel(k)⁻¹ with j
        the first later frame (with a pose) whose rotation from k is ≥
        ``min_angle`` (a vectorised search over all pairs, block by block), or
        j = k + ``step`` when ``step`` is given.
    min_angle : float
        Smallest meaningful rotation, radians (default 5°).  Smaller rotations
        are flagged ``small_angle`` and not ``valid``; their axes are still
        reported (their error, ∝ 1/angle, is in ``direction_error``).
    step : int, optional
        Fixed frame step for mode "step" (no angle search).
    max_step : int, optional
        Mode "step": search at most this many frames ahead (default: to the
        end), so that a step never bridges a long stretch of missing data.
    times : array_like (T,), optional; rate : float, optional
        Frame times (seconds) or the sampling rate; default: the MarkerData's
        times, else frame numbers.
    sigma : float, optional
        Marker noise (per coordinate) for the error estimates; default:
        each cluster's :attr:`RelativePoses.sigma` (from the residuals of
        rigid fits of consecutive frames).
    reference_frame, method, min_markers
        As in :func:`segment_poses`.

    Returns
    -------
    HelicalAxes
        K = T axes (one per end frame in mode "reference", one per start frame
        in mode "step"), in the reference segment's frame.

    Examples
    --------
    >>> tpl = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])
    >>> angles = np.radians([0.0, 2.0, 20.0, 40.0])
    >>> R = dk.Displacement.exp(dk.DualVector(angles[:, None] * [0, 0, 1.0], 0.0))
    >>> fha = finite_helical_axes(R[:, None].apply(tpl))
    >>> fha.valid, fha.small_angle
    (array([False, False,  True,  True]), array([ True,  True, False, False]))
    >>> print(np.array2string(np.degrees(fha.angle), precision=6, suppress_small=True))
    [ 0.  2. 20. 40.]
    >>> bool(np.allclose(fha.direction[2], [0.0, 0.0, 1.0]))  # about z
    True
    """
    if mode not in ("reference", "step"):
        raise ValueError(f"finite_helical_axes: mode must be 'reference' or 'step', got {mode!r}")
    rel, poses, pvalid, pgap, t, _ = _inputs(segment, reference, reference_frame, times, rate,
                                            method, min_markers)
    T = len(pvalid)
    frames = np.arange(T)
    if mode == "reference":
        k0 = rel.reference_frame if rel is not None else int(reference_frame) % T
        start = np.full(T, k0, dtype=np.int64)
        end = frames.copy()
        D = poses if rel is not None else poses[np.full(T, k0)].inv() @ poses
    else:
        start = frames.copy()
        if step is not None:
            if int(step) < 1:
                raise ValueError(f"finite_helical_axes: step must be >= 1, got {step}")
            end = np.where(frames + int(step) < T, frames + int(step), -1)
        else:
            if max_step is not None and int(max_step) < 1:
                raise ValueError(f"finite_helical_axes: max_step must be >= 1, got {max_step}")
            end = _step_partners(np.asarray(poses.rotation), pvalid, float(min_angle),
                                 None if max_step is None else int(max_step))
        se = np.clip(end, 0, None)
        D = poses[se] @ poses[start].inv()
        nope = end < 0
        if np.any(nope):
            Q = np.where(nope[:, None, None], np.nan, D.rotation)
            rho = np.where(nope[:, None], np.nan, D.translation)
            D = Displacement._new(Q, rho)
    se = np.clip(end, 0, None)
    pair_ok = (end >= 0) & pvalid[start] & pvalid[se]
    screws = D.screw()
    angle = np.asarray(screws.angle)
    small = (end < 0) | (pair_ok & ~(angle >= float(min_angle)))
    valid = pair_ok & ~small & np.isfinite(screws.direction).all(axis=-1)
    if mode == "reference":
        gap = pgap[start] | pgap[se]
    else:  # any frame with a missing marker from start to end (the step bridged it)
        cum = np.concatenate([[0], np.cumsum(pgap)])
        gap = np.where(end >= 0, cum[se + 1] - cum[start] > 0, pgap[start])
    tt = t[se] if mode == "reference" else np.where(end >= 0, 0.5 * (t[start] + t[se]), np.nan)
    de, pe, sig = _errors(rel, poses, start, end, screws, sigma, angle,
                          np.asarray(screws.slide))
    return HelicalAxes(
        screws=screws, start=start, end=end, times=tt, valid=valid, gap=gap,
        direction_error=de, position_error=pe,
        reference_frame=start[0] if mode == "reference" else (
            rel.reference_frame if rel is not None else 0),
        small_angle=small, sigma=sig, mode=mode, min_angle=float(min_angle),
    )


