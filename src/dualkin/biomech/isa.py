"""Instantaneous helical axes of a segment from sampled marker trajectories."""

from __future__ import annotations

from typing import Any, Literal

import numpy as np

from ..kinematics.derivatives import derivative_weights, twists_from_displacements
from ..kinematics.motion import instantaneous_screw
from .axes import InstantaneousHelicalAxes
from .error_model import _errors
from .segments import _inputs

__all__ = ["instantaneous_helical_axes"]


def _derivative_kernel(dt: float, smoothing: float | None, T: int) -> tuple[float, int]:
    """(τ_eff, half-support) of the differentiator of :func:`twists_from_displacements`.

    From its weights g at the middle of a uniformly sampled sequence
    (:func:`~dualkin.kinematics.derivative_weights`): a slope estimated from independent
    per-frame noise has variance (per-frame variance)·Σ g²; for a finite difference
    over a span τ that is 2/τ², hence τ_eff = √(2/Σ g²) (= 2h for central
    differences).  The half-support is the farthest frame with abs(g) > 1e-3 max abs(g).
    """
    L = min(T, 129)
    while True:
        c = L // 2
        idx, g = derivative_weights(np.arange(L) * dt, c, smoothing=smoothing)
        big = idx[np.abs(g) > 1e-3 * np.abs(g).max()]
        half = int(max(c - big.min(), big.max() - c)) if big.size else 1
        if (idx.min() > 0 and idx.max() < L - 1) or L >= T:
            return float(np.sqrt(2.0 / np.sum(g * g))), max(half, 1)
        L = min(T, 2 * L + 1)


def instantaneous_helical_axes(segment: Any, reference: Any = None, *, times: Any = None,
                               rate: float | None = None, smoothing: float | None = None,
                               min_speed: float = float(np.radians(30.0)),
                               sigma: float | None = None, reference_frame: int = 0,
                               method: Literal["svd", "lines"] = "svd",
                               min_markers: int = 3) -> InstantaneousHelicalAxes:
    """Instantaneous helical axes (ISA) of a segment relative to a reference segment.

    The relative poses of :func:`segment_poses` are differentiated on the
    group by :func:`~dualkin.kinematics.twists_from_displacements` (spatial twists ω + ε v
    in the reference segment's frame) and turned into axes by
    :func:`~dualkin.kinematics.instantaneous_screw`.

    Parameters
    ----------
    segment : array_like (T, n, 3), MarkerData, RelativePoses or Displacement (T,)
        As in :func:`finite_helical_axes`; T ≥ 3.
    reference : array_like (T, m, 3) or MarkerData, optional
    times : array_like (T,), optional; rate : float, optional
        Frame times or sampling rate (required unless ``segment`` is a
        MarkerData, whose times are used).  Speeds are per unit of time.
    smoothing : float, optional
        Cutoff frequency (Hz for seconds) of the smoother of
        :func:`~dualkin.kinematics.twists_from_displacements`; None: central differences.
    min_speed : float
        Angular speed (rad per time unit; default 30°/s) below which the ISA
        is flagged ``slow`` and not ``valid`` (the axis direction is then
        dominated by noise).
    sigma : float, optional
        Marker noise for the error estimates (default: estimated, see
        :attr:`RelativePoses.sigma`).
    reference_frame, method, min_markers
        As in :func:`segment_poses`.

    Returns
    -------
    InstantaneousHelicalAxes
        One axis per frame.  ``gap`` flags the frames whose differentiation
        window touches a frame with a missing marker; frames next to a missing
        pose are NaN (without smoothing) — nothing is interpolated.

    Notes
    -----
    Errors: a finite difference over a span τ of the per-frame poses has the
    noise of a finite helical axis of angle ‖ω‖τ, so the ISA errors are
    :func:`fha_error` with that angle and τ = τ_eff of the differentiator
    (2Δt for central differences; measured for the smoother by its impulse
    response), for uniform sampling away from the ends of the recording.
    Checked by Monte Carlo for central differences and light smoothing; with
    heavy smoothing (windows over which the body turns by a radian or more)
    the estimate is conservative (≈ 25% high at 3 rad/s with a 2 Hz cutoff).

    Examples
    --------
    >>> tpl = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])
    >>> t = np.linspace(0.0, 1.0, 11)
    >>> xi = dk.DualVector([0.0, 0.0, 2.0], [0.0, -2.0, 0.1])   # axis through (1, 0, 0)
    >>> isa = instantaneous_helical_axes(dk.Displacement.exp(xi * t)[:, None].apply(tpl), times=t)
    >>> bool(np.allclose(isa.point, [1.0, 0, 0]) and np.allclose(isa.angular_speed, 2.0))
    True
    """
    rel, poses, pvalid, pgap, t, given = _inputs(segment, reference, reference_frame, times,
                                                 rate, method, min_markers)
    if given is None:
        raise ValueError(
            "instantaneous_helical_axes: speeds need time; give times= or rate= "
            "(or pass MarkerData)"
        )
    T = len(pvalid)
    if T < 3:
        raise ValueError(f"instantaneous_helical_axes: need at least 3 frames, got {T}")
    twist = twists_from_displacements(poses, t, smoothing=smoothing, frame="spatial")
    screws = instantaneous_screw(twist)
    speed = np.asarray(screws.angular_speed)
    finite = np.isfinite(screws.direction).all(axis=-1) & np.isfinite(speed)
    slow = finite & ~(speed >= float(min_speed))
    valid = finite & ~slow
    dt = float(np.median(np.diff(t)))
    tau, half = _derivative_kernel(dt, smoothing, T)
    # gap: a frame with a missing marker within the differentiator's support
    box = np.ones(2 * half + 1)
    gap = np.convolve(pgap.astype(np.float64), box, mode="same") > 0
    frames = np.arange(T)
    de, pe, sig = _errors(rel, poses, frames, frames, screws, sigma, speed * tau,
                          slide=np.asarray(screws.sliding_speed) * tau)
    return InstantaneousHelicalAxes(
        screws=screws, start=frames, end=frames.copy(), times=t, valid=valid, gap=gap,
        direction_error=de, position_error=pe,
        reference_frame=rel.reference_frame if rel is not None else 0,
        slow=slow, sigma=sig, min_speed=float(min_speed),
    )
