"""Time alignment of two pose streams from different clocks (hand-eye recordings).

A robot and a camera report the poses of one rigid body (the hand and the camera
fixed to it, or a target held by the hand) on clocks that disagree by a constant
offset, at different rates.  Whatever frames the two streams use, the body's
*angular speed* is the same in both (it is invariant to the fixed frames on
either side and to inverting the poses), so the offset is where the two
angular-speed signals agree best: a normalised cross-correlation on a common
uniform grid, refined to sub-sample precision by minimising the squared
difference of the two speed signals with the offset as a continuous variable.

Imports only :mod:`dualkin.algebra`, :mod:`dualkin.kinematics` and the root helpers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import _so3
from .._hints import Hint, Hinted
from .._validate import freeze
from ..kinematics.displacement import Displacement, sclerp

__all__ = ["AlignedStreams", "align_streams"]

#: The name of the function in its messages, as a hint (the command line says "time alignment").
_WHERE = Hint("align_streams", "align_streams", form="where")


def _named(name: str) -> Hint:
    """A parameter (``"max_offset"``) or a stream (``"stream a"``: ``t_a, poses_a``) named in a
    message, as a hint."""
    if name.startswith("stream "):
        return Hint(name[-1], name, form="stream")
    return Hint(name, name, form="name")


@dataclass(frozen=True, eq=False)
class AlignedStreams:
    """The result of :func:`align_streams`.

    Attributes
    ----------
    offset : float
        The clock offset (s): a sample of stream b stamped t_b happened at
        t_b + offset on stream a's clock (exactly 0 with ``max_offset=0``).
    times : ndarray, shape (M,)
        Common times on a's clock, inside both streams' ranges and away from gaps
        (by default the samples of the slower stream).
    a, b : Displacement, batch shape (M,)
        The two streams interpolated (ScLERP) at ``times`` (b at ``times − offset``
        on its own clock).
    correlation : float
        Normalised cross-correlation of the two angular-speed signals at the
        offset (1 = identical shapes); NaN with ``max_offset=0`` when the speeds
        cannot be compared (a stream shorter than the window, or not rotating).
    offset_std : float
        A first-order standard error of the offset (s) from the misfit of the speed
        signals and the curvature of the misfit at the minimum (inf when the misfit
        has no curvature there; 0 with ``max_offset=0``: the offset is given).
    dropped : tuple of int
        Samples left out of (a, b): repeated time stamps.

    Examples
    --------
    >>> import dualkin as dk
    >>> t = np.arange(0.0, 20.0, 0.02)
    >>> w = np.stack([np.sin(0.7 * t), np.cos(1.3 * t), 0.5 * np.sin(0.4 * t + 1)], axis=1)
    >>> a = dk.Displacement.exp(dk.DualVector(w, 0.1 * w))
    >>> al = dk.align_streams(t, a, t[::3] - 0.25, a[::3])   # b's stamps 0.25 s early
    >>> round(al.offset, 6), al.a.shape == al.b.shape == al.times.shape
    (0.25, True)
    """

    offset: float
    times: np.ndarray
    a: Displacement
    b: Displacement
    correlation: float
    offset_std: float
    dropped: tuple[int, int] = (0, 0)

    def __post_init__(self) -> None:
        freeze(self)

    def __repr__(self) -> str:
        return (f"AlignedStreams(offset={self.offset:.6f} s, samples={self.times.size}, "
                f"correlation={self.correlation:.3f})")


def _stream(t: Any, poses: Any, name: str) -> tuple[np.ndarray, Displacement, int]:
    """Times (strictly increasing, repeats dropped) and poses of one stream."""
    t = np.asarray(t, dtype=np.float64)
    if isinstance(poses, Displacement):
        P = poses
    else:
        arr = np.asarray(poses, dtype=np.float64)
        if arr.ndim != 3 or arr.shape[1:] != (4, 4):
            raise ValueError(Hinted(_WHERE, ": ", _named(name),
                f" poses must be a Displacement batch (N,) "
                             f"or an (N, 4, 4) array, got shape {arr.shape}"))
        P = Displacement.from_matrix(arr)
    if P.ndim != 1 or t.ndim != 1 or len(t) != len(P):
        raise ValueError(Hinted(_WHERE, ": ", _named(name),
            f" has {t.size} times for poses of shape "
                         f"{P.shape}; expected one time per pose"))
    if len(t) < 4:
        raise ValueError(Hinted(_WHERE, ": ", _named(name),
            f" needs at least 4 samples, got {len(t)}"))
    if not np.all(np.isfinite(t)):
        raise ValueError(Hinted(_WHERE, ": ", _named(name), " times hold NaN or inf"))
    ok = np.isfinite(np.asarray(P.rotation)).all(axis=(1, 2)) & \
        np.isfinite(np.asarray(P.translation)).all(axis=1)
    if not ok.all():
        raise ValueError(Hinted(_WHERE, ": ", _named(name),
            f" holds {int((~ok).sum())} NaN poses; drop them "
                         "first"))
    dt = np.diff(t)
    if np.any(dt < 0):
        k = int(np.flatnonzero(dt < 0)[0])
        raise ValueError(Hinted(_WHERE, ": ", _named(name),
            f" times decrease at sample {k + 1} (0-based: "
                         f"{float(t[k]):.9g} then {float(t[k + 1]):.9g}); sort the stream "
                         "first"))
    keep = np.concatenate([[True], dt > 0])
    dropped = int((~keep).sum())
    if dropped:
        t, P = t[keep], P[keep]
    if len(t) == 1:
        raise ValueError(Hinted(_WHERE, ": ", _named(name),
            f" times do not increase: all {dropped + 1} "
                         f"samples are stamped {float(t[0]):.9g}"))
    if len(t) < 4:
        raise ValueError(Hinted(_WHERE, ": ", _named(name),
            f" needs at least 4 distinct time stamps, got "
                         f"{len(t)} (of {len(t) + dropped} samples)"))
    return t, P, dropped


def _parameter(value: Any, name: str, *, zero: bool, inf: bool) -> float | None:
    """A time parameter (s): None, or a number > 0 (≥ 0 when ``zero``), inf allowed when ``inf``."""
    if value is None:
        return None
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(Hinted(_WHERE, ": ", _named(name), f" must be a number of seconds, got "
                         f"{value!r}")) from None
    ok = (v >= 0.0 if zero else v > 0.0) and (inf or math.isfinite(v))
    if not ok:
        need = ">= 0" if zero else "> 0"
        raise ValueError(Hinted(_WHERE, ": ", _named(name),
            f" must be a{'' if inf else ' finite'} number "
                         f"{need} (seconds), got {v:g}"))
    return v


def _grid_speed(t: np.ndarray, P: Displacement, h: float, window: float, max_gap: float
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Angular speed averaged over ``window`` on a uniform grid of step h.

    The rotations are interpolated (SLERP of the rotation part) at the grid times
    g_i = t_0 + i h; the speed at (g_i + g_{i+M})/2 is ‖log(R_{i+M} R_iᵀ)‖ / (M h),
    M = round(window / h).  A window that spans a sampling gap is invalid.
    Returns (times, speeds, valid).
    """
    g = np.arange(t[0], t[-1], h)
    k = np.clip(np.searchsorted(t, g, side="right") - 1, 0, len(t) - 2)
    span = t[k + 1] - t[k]
    frac = np.clip((g - t[k]) / span, 0.0, 1.0)
    R = np.asarray(P.rotation)
    d = R[k + 1] @ np.swapaxes(R[k], -1, -2)
    w = _so3.log_rotation(d)[2] * frac[:, None]
    Rg = _so3.exp_rotation(w)[0] @ R[k]
    bad = span > max_gap
    M = max(round(window / h), 1)
    if len(g) <= M + 1:
        raise ValueError(Hinted(_WHERE, ": ", "a stream is shorter than the speed window"))
    inc = Rg[M:] @ np.swapaxes(Rg[:-M], -1, -2)
    speed = _so3.log_rotation(inc)[1] / (M * h)
    # valid when no gap lies inside the window
    cb = np.concatenate([[0], np.cumsum(bad)])
    valid = (cb[M + 1:] - cb[: -M - 1]) == 0
    return g[:-M] + 0.5 * M * h, speed, valid


def _xcorr(a: np.ndarray, ma: np.ndarray, b: np.ndarray, mb: np.ndarray
           ) -> tuple[np.ndarray, np.ndarray]:
    """Pearson correlation of a[i + k] with b[i] over the valid overlap, for every lag k."""
    n = len(a) + len(b)
    size = 1 << int(np.ceil(np.log2(n)))

    def cc(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        # c[k] = Σ_i x[i + k] y[i], k from −(len(y) − 1) to len(x) − 1
        fx = np.fft.rfft(x, size)
        fy = np.fft.rfft(y[::-1], size)
        return np.fft.irfft(fx * fy, size)[: len(x) + len(y) - 1]

    fa, fb = ma.astype(float), mb.astype(float)
    a, b = a * fa, b * fb
    n_ov = cc(fa, fb)
    sa, sb = cc(a, fb), cc(fa, b)
    saa, sbb = cc(a * a, fb), cc(fa, b * b)
    sab = cc(a, b)
    with np.errstate(invalid="ignore", divide="ignore"):
        cov = sab - sa * sb / n_ov
        va = saa - sa * sa / n_ov
        vb = sbb - sb * sb / n_ov
        r = cov / np.sqrt(va * vb)
    lags = np.arange(-(len(b) - 1), len(a))
    return np.where(np.isfinite(r), r, -np.inf), np.column_stack([lags, n_ov])


def align_streams(t_a: Any, poses_a: Any, t_b: Any, poses_b: Any, *,
                  max_offset: float | None = None, times: Any = None,
                  max_gap: float | None = None, window: float | None = None
                  ) -> AlignedStreams:
    """The clock offset between two pose streams of one moving body, and both streams
    interpolated at common times.

    Parameters
    ----------
    t_a, t_b : array_like, shape (Na,), (Nb,)
        Time stamps (s), non-decreasing (repeated stamps are dropped, the first kept).
    poses_a, poses_b : Displacement, batch shape (Na,), (Nb,), or arrays (N, 4, 4)
        The poses.  The frames do not matter (hand in base and camera in target,
        target in camera …): only the body's angular speed is compared.
    max_offset : float, optional
        Largest absolute offset searched (s, ≥ 0): the search and its sub-sample
        refinement stay inside [−max_offset, max_offset], and an offset found *at* the
        bound is an error (the true offset is then probably outside).  ``0`` means the
        clocks agree: the offset is exactly 0, nothing is searched (``offset_std`` is
        0).  Default: offsets that keep at least half of the shorter stream
        overlapping.
    times : array_like, optional
        Common times (on a's clock) to interpolate at; default the samples of the
        slower stream (mapped to a's clock) inside both ranges.
    max_gap : float, optional
        Sampling intervals longer than this (s, > 0; inf: no gaps) are gaps: no
        interpolation across them.  Default 3 × each stream's median interval.
    window : float, optional
        The angular speed is measured over this time window (s, finite, > 0), which
        keeps pose jitter from dominating it; default 10 × the slower stream's median
        interval.

    Returns
    -------
    AlignedStreams
        ``offset`` (b's stamp + offset = a's clock), ``times``, ``a``, ``b``.

    Raises
    ------
    ValueError
        Bad shapes, unsorted, constant or NaN times, too few samples, a negative or
        NaN ``max_offset``, ``max_gap`` or ``window``; streams that do not overlap for
        any admissible offset, or that do not rotate (no angular speed to compare);
        a best offset at the bound of the search (the message says which bound, and
        suggests a larger ``max_offset``).

    Notes
    -----
    Each stream's rotations are interpolated on a uniform grid (step h = half the
    shorter median interval) and its angular speed measured over a window w,
    ‖log(R(t + w/2) R(t − w/2)ᵀ)‖ / w (the same window for both streams, so the two
    signals are smoothed alike and the offset is not biased).  The normalised
    cross-correlation over the overlap is maximised over the lags (FFT), the peak
    refined by a parabola and then by maximising the correlation of ω_b(gᵢ) with
    ω_a(gᵢ + δ) over a continuous δ (golden-section search, linear interpolation of
    ω_a).  The poses at the common times are ScLERP between the neighbouring samples.

    Examples
    --------
    >>> import dualkin as dk
    >>> t = np.linspace(0.0, 30.0, 1501)
    >>> psi = dk.DualVector(np.stack([np.sin(t), np.sin(0.6 * t), 0.3 * t], axis=1),
    ...                     np.zeros((1501, 3)))
    >>> a = dk.Displacement.exp(psi)
    >>> shift = 0.4                                 # b is stamped 0.4 s early
    >>> tb = t[::2] - shift
    >>> al = dk.align_streams(t, a, tb, a[::2])
    >>> round(al.offset, 3), al.times.shape == al.a.shape == al.b.shape
    (0.4, True)
    """
    max_off = _parameter(max_offset, "max_offset", zero=True, inf=True)
    max_gap_v = _parameter(max_gap, "max_gap", zero=False, inf=True)
    window_v = _parameter(window, "window", zero=False, inf=False)
    ta, A, da = _stream(t_a, poses_a, "stream a")
    tb, B, db = _stream(t_b, poses_b, "stream b")
    med_a, med_b = float(np.median(np.diff(ta))), float(np.median(np.diff(tb)))
    gap_a = 3.0 * med_a if max_gap_v is None else max_gap_v
    gap_b = 3.0 * med_b if max_gap_v is None else max_gap_v
    h = 0.5 * min(med_a, med_b)
    win = 10.0 * max(med_a, med_b) if window_v is None else window_v
    if max_off == 0.0:  # the clocks agree: nothing to search
        offset, offset_std = 0.0, 0.0
        peak = _correlation_at_zero(ta, A, tb, B, h, win, gap_a, gap_b)
    else:
        offset, offset_std, peak = _search(ta, A, tb, B, h, win, gap_a, gap_b, max_off)
    # common times
    if times is None:
        slow_is_b = med_b >= med_a
        cand = tb + offset if slow_is_b else ta.copy()
    else:
        cand = np.asarray(times, dtype=np.float64).reshape(-1)
    keep = (cand >= max(ta[0], tb[0] + offset)) & (cand <= min(ta[-1], tb[-1] + offset))
    cand = cand[keep]
    Ai, oka = _interp(ta, A, cand, gap_a)
    Bi, okb = _interp(tb, B, cand - offset, gap_b)
    ok = oka & okb
    if not ok.any():
        raise ValueError(Hinted(_WHERE, ": ", "no common time lies inside both streams (away from "
                         "gaps)"))
    return AlignedStreams(offset=float(offset), times=cand[ok], a=Ai[ok], b=Bi[ok],
                          correlation=peak, offset_std=offset_std, dropped=(da, db))


def _speeds(ta: np.ndarray, A: Displacement, tb: np.ndarray, B: Displacement, h: float,
            win: float, gap_a: float, gap_b: float) -> tuple[np.ndarray, ...]:
    """Both streams' angular speeds on grids of step h; refuses streams that do not rotate."""
    ga, sa, va = _grid_speed(ta, A, h, win, gap_a)
    gb, sb, vb = _grid_speed(tb, B, h, win, gap_b)
    if not (np.std(sa[va]) > 0 and np.std(sb[vb]) > 0):
        raise ValueError(Hinted(_WHERE, ": ", "a stream does not rotate (constant angular speed); "
                         "the clocks cannot be aligned by angular speed"))
    return ga, sa, va, gb, sb, vb


def _misfit(delta: float, ga: np.ndarray, sa: np.ndarray, va: np.ndarray, gb: np.ndarray,
            sb: np.ndarray, vb: np.ndarray) -> tuple[float, int]:
    """1 − r² (r > 0) of ω_b(gᵢ) against ω_a(gᵢ + δ) over the valid overlap, and its size."""
    tt = gb + delta
    inside = vb & (tt >= ga[0]) & (tt <= ga[-1])
    ka = np.clip(np.searchsorted(ga, tt) - 1, 0, len(ga) - 2)
    inside &= va[ka] & va[ka + 1]
    x = np.interp(tt[inside], ga, sa)
    y = sb[inside]
    if y.size < 3:
        return np.inf, 0
    x = x - x.mean()
    y = y - y.mean()
    den = float(np.sqrt((x @ x) * (y @ y)))
    rr = float(x @ y) / den if den > 0 else 0.0
    return 1.0 - rr * rr if rr > 0 else 1.0 + rr * rr, int(y.size)


def _correlation_at_zero(ta: np.ndarray, A: Displacement, tb: np.ndarray, B: Displacement,
                         h: float, win: float, gap_a: float, gap_b: float) -> float:
    """The speed correlation at offset 0 (NaN when the speeds cannot be compared)."""
    try:
        sp = _speeds(ta, A, tb, B, h, win, gap_a, gap_b)
    except ValueError:  # too short for the window, or no rotation: nothing to compare
        return float("nan")
    f0 = _misfit(0.0, *sp)[0]
    return float(np.sqrt(1.0 - f0)) if f0 <= 1 else float("nan")


def _search(ta: np.ndarray, A: Displacement, tb: np.ndarray, B: Displacement, h: float,
            win: float, gap_a: float, gap_b: float, max_off: float | None
            ) -> tuple[float, float, float]:
    """(offset, its standard error, correlation): the cross-correlation peak within the
    admissible offsets, refined continuously without leaving them."""
    ga, sa, va, gb, sb, vb = _speeds(ta, A, tb, B, h, win, gap_a, gap_b)
    dur_a, dur_b = ta[-1] - ta[0], tb[-1] - tb[0]
    if max_off is None:
        lo = ta[0] - tb[-1] + 0.5 * min(dur_a, dur_b)
        hi = ta[-1] - tb[0] - 0.5 * min(dur_a, dur_b)
        if lo > hi:
            raise ValueError(Hinted(_WHERE, ": the streams cannot overlap by half the shorter "
                                    "one for any offset; give ", _named("max_offset")))
    else:
        lo, hi = -max_off, max_off
    r, info = _xcorr(np.where(va, sa, 0.0), va, np.where(vb, sb, 0.0), vb)
    lags = info[:, 0]
    off = ga[0] - gb[0] + lags * h     # a[i + k] ↔ b[i]: b's time + offset = a's time
    enough = (info[:, 1] >= 0.25 * min(len(ga), len(gb))) & np.isfinite(r)
    # the lags bracketing [lo, hi] (one step beyond each bound) serve the refinement
    near = enough & (off >= lo - h) & (off <= hi + h)
    if not np.any(near):
        within = () if max_off is None else (f" within ±{max_off:g} s (", _named("max_offset"),
                                             ")")
        raise ValueError(Hinted(_WHERE, ": no offset", *within, " overlaps the streams enough "
                                "(a quarter of the shorter one)"))
    # the continuous search stays inside the bound and inside the overlapping offsets
    lo_e = max(lo, float(off[enough].min()))
    hi_e = min(hi, float(off[enough].max()))
    if lo_e > hi_e:  # pragma: no cover - `near` is then empty
        raise ValueError(Hinted(_WHERE, ": no admissible offset overlaps the streams enough"))
    r = np.where(near, r, -np.inf)
    k = int(np.argmax(r))
    peak = float(r[k])
    est = float(off[k])
    if 0 < k < len(r) - 1 and np.isfinite(r[k - 1]) and np.isfinite(r[k + 1]):
        den = r[k - 1] - 2 * r[k] + r[k + 1]
        if den < 0:
            est += float(0.5 * (r[k - 1] - r[k + 1]) / den) * h
    est = min(max(est, lo_e), hi_e)

    def f(delta: float) -> float:
        return _misfit(delta, ga, sa, va, gb, sb, vb)[0]

    lo_s, hi_s = max(est - 2 * h, lo_e), min(est + 2 * h, hi_e)
    g = 0.5 * (np.sqrt(5.0) - 1.0)
    x1, x2 = hi_s - g * (hi_s - lo_s), lo_s + g * (hi_s - lo_s)
    f1, f2 = f(x1), f(x2)
    for _ in range(80):
        if hi_s - lo_s < 1e-8 * max(h, 1e-12):
            break
        if f1 < f2:
            hi_s, x2, f2 = x2, x1, f1
            x1 = hi_s - g * (hi_s - lo_s)
            f1 = f(x1)
        else:
            lo_s, x1, f1 = x1, x2, f2
            x2 = lo_s + g * (hi_s - lo_s)
            f2 = f(x2)
    offset = 0.5 * (lo_s + hi_s)
    tol = 1e-3 * h
    for bound, edge in ((lo, lo_e), (hi, hi_e)):
        if abs(offset - edge) > tol:
            continue
        if max_off is not None and edge == bound:
            raise ValueError(Hinted(
                _WHERE, f": the best clock offset lies at the bound of the search ({offset:+.6g} "
                "s, ", Hint("max_offset", f"max_offset = {max_off:g} s", value=f"{max_off:g} s"),
                f"): the true offset is probably outside [{-max_off:g}, {max_off:g}] s; give a "
                "larger ", _named("max_offset"), " (or none)"))
        raise ValueError(Hinted(
            _WHERE, f": the best clock offset lies at the edge of the offsets searched "
            f"({offset:+.6g} s; the offsets in [{lo_e:.6g}, {hi_e:.6g}] s keep the streams "
            "overlapping): the streams may not record the same motion, or overlap too little"))
    # standard error: independent samples per window; misfit / curvature
    f0, m = _misfit(offset, ga, sa, va, gb, sb, vb)
    eps = 0.5 * h
    curv = (f(offset + eps) - 2 * f0 + f(offset - eps)) / (eps * eps)
    m_eff = m * h / win
    offset_std = float(np.sqrt(2.0 * f0 / (m_eff * curv))) if curv > 0 and m_eff > 0 else np.inf
    peak = float(np.sqrt(max(1.0 - f0, 0.0))) if f0 <= 1 else peak
    return float(offset), offset_std, peak


def _interp(t: np.ndarray, P: Displacement, tq: np.ndarray, max_gap: float
            ) -> tuple[Displacement, np.ndarray]:
    """ScLERP of the stream at tq (inside its range); False where a gap is spanned."""
    k = np.clip(np.searchsorted(t, tq, side="right") - 1, 0, len(t) - 2)
    span = t[k + 1] - t[k]
    s = np.clip((tq - t[k]) / span, 0.0, 1.0)
    ok = (span <= max_gap) | (s == 0.0) | (s == 1.0)
    return sclerp(P[k], P[k + 1], s), ok
