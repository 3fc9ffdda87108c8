"""Twists of a sampled motion: differentiation on the group, with optional smoothing.

:func:`twists_from_displacements` differentiates a sequence of poses at given
times (uneven spacing and gaps allowed) through relative logarithms and the
SE(3) left Jacobian, optionally with a zero-lag Gaussian-weighted local
polynomial smoother."""

from __future__ import annotations

from math import factorial
from typing import Any, Literal, overload

import numpy as np

from .. import _kernels as K
from ..algebra.vector import DualVector
from .displacement import Displacement
from .jacobians import left_jacobian
from .motion import Frame, _as_displacement, spatial_to_body

__all__ = ["derivative_weights", "twists_from_displacements"]


# ----------------------------------------------------- sampled motion
#: σ · f_c of the Gaussian-weighted local quartic (gain 1/√2 at f_c):
#: x = 2π f_c σ solves (1 + x²/2) exp(−x²/2) = 1/√2.
_SIGMA_TIMES_CUTOFF = 0.23368807064525648
#: Half-width of the smoothing window in σ (weight e^-8 ≈ 3e-4 at its edge).
_WINDOW_SIGMAS = 4.0
#: Degree of the local polynomial (its slope at the centre is the twist).
_DEGREE = 4
#: Fewest valid samples in a window; fewer gives NaN (a time grid with fewer raises).
_MIN_SAMPLES = _DEGREE + 2
#: Largest relative rotation allowed inside a smoothing window (log must not wrap at π).
_MAX_WINDOW_ANGLE = 0.9 * np.pi
#: Target number of relative logs per chunk of the smoothing (bounds memory).
_CHUNK = 1 << 17


def _check_times(times: Any, n: int) -> np.ndarray:
    t = np.asarray(times)
    if t.dtype.kind not in "fiu":
        raise ValueError(f"twists_from_displacements: times must be real numbers, got {t.dtype}")
    t = t.astype(np.float64)
    if t.ndim != 1:
        raise ValueError(f"twists_from_displacements: times must be 1-D, got shape {t.shape}")
    if t.shape[0] != n:
        raise ValueError(
            f"twists_from_displacements: times has length {t.shape[0]} but R has {n} samples "
            "along axis 0"
        )
    bad = ~np.isfinite(t)
    if np.any(bad):
        raise ValueError(
            f"twists_from_displacements: times must be finite; not finite at index "
            f"{', '.join(str(int(i)) for i in np.flatnonzero(bad)[:5])}"
        )
    dt = np.diff(t)
    bad = ~(dt > 0)
    if np.any(bad):
        i = int(np.flatnonzero(bad)[0])
        raise ValueError(
            "twists_from_displacements: times must be strictly increasing; "
            f"times[{i + 1}] = {float(t[i + 1])!r} <= times[{i}] = {float(t[i])!r}"
            + (f" ({int(bad.sum())} such steps)" if bad.sum() > 1 else "")
        )
    return t


def _concat(parts: list[Displacement]) -> Displacement:
    return Displacement._new(np.concatenate([p.rotation for p in parts]),
                                 np.concatenate([p.translation for p in parts]))


def _bad_poses(R: Displacement) -> np.ndarray:
    """True where a pose has a non-finite entry, shape R.shape."""
    return ~(np.isfinite(R.rotation).all(axis=(-2, -1)) & np.isfinite(R.translation).all(axis=-1))


def _logs(X: Displacement) -> tuple[np.ndarray, np.ndarray]:
    with np.errstate(invalid="ignore", divide="ignore"):
        psi = X.log()
    return psi.real, psi.dual


def _difference_coefficients(h: np.ndarray) -> tuple[np.ndarray, np.ndarray,
                                                     tuple[float, float], tuple[float, float]]:
    """Coefficients of the second-order (non-uniform) differences, from the steps h = diff(t).

    Interior k: slope = a₊ (x_{k+1} − x_k) + a₋ (x_k − x_{k−1}); first sample:
    a0 (x1 − x0) + b0 (x2 − x0); last: a1 (x_{n−1} − x_{n−2}) − b1 (x_{n−3} − x_{n−1}).
    Returns (a₊ (n−2,), a₋ (n−2,), (a0, b0), (a1, b1)).
    """
    hm, hp = h[:-1], h[1:]  # interior k = 1 … n−2: h₋ = t_k − t_{k−1}, h₊ = t_{k+1} − t_k
    a_plus = hm / (hp * (hp + hm))
    a_minus = hp / (hm * (hp + hm))
    h1, h2 = h[0], h[1]
    g1, g2 = h[-1], h[-2]
    return (a_plus, a_minus, ((h1 + h2) / (h1 * h2), -h1 / ((h1 + h2) * h2)),
            ((g1 + g2) / (g1 * g2), -g1 / ((g1 + g2) * g2)))


def _finite_difference(R: Displacement, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Second-order group differences; returns spatial (ω, v), each shape R.shape + (3,)."""
    n = t.shape[0]
    h = np.diff(t)
    Rinv = R.inv()
    X = _concat([R[1:] @ Rinv[:-1], R[2:3] @ Rinv[0:1], R[n - 3 : n - 2] @ Rinv[n - 1 :]])
    lr, ld = _logs(X)
    L = (lr[: n - 1], ld[: n - 1])  # log(R_{k+1} R_k⁻¹), k = 0 … n−2
    L02 = (lr[n - 1], ld[n - 1])  # log(R_2 R_0⁻¹)
    Lend = (lr[n], ld[n])  # log(R_{n−3} R_{n−1}⁻¹)
    extra = (1,) * (R.ndim - 1) + (1,)
    a_plus, a_minus, (a0, b0), (a1, b1) = _difference_coefficients(h)
    a_plus = a_plus.reshape((-1,) + extra)
    a_minus = a_minus.reshape((-1,) + extra)
    out = []
    for part in (0, 1):
        Lp = L[part]
        inner = a_plus * Lp[1:] + a_minus * Lp[:-1]
        first = a0 * Lp[0] + b0 * L02[part]
        last = a1 * Lp[-1] - b1 * Lend[part]
        out.append(np.concatenate([first[None], inner, last[None]]))
    bad = _bad_poses(R)
    if np.any(bad):
        hit = bad.copy()
        hit[1:-1] |= bad[:-2] | bad[2:]
        hit[0] |= bad[1] | bad[2]
        hit[-1] |= bad[-2] | bad[-3]
        out = [np.where(hit[..., None], np.nan, o) for o in out]
    return out[0], out[1]


def _left_jacobian(pr: np.ndarray, pd: np.ndarray, xr: np.ndarray,
                   xd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """J_l(ψ) x with ψ = pr + ε pd, x = xr + ε xd (:func:`~dualkin.left_jacobian`).

    (d/ds exp(c(s))) exp(c(s))⁻¹ = J_l(c) c′: the spatial twist of a curve
    written in exponential coordinates.
    """
    y = left_jacobian(DualVector._new(pr, pd)) @ DualVector._new(xr, xd)
    return y.real, y.dual


def _smoothed(R: Displacement, t: np.ndarray, cutoff: float, order: int = 1
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray | None]:
    """Local Gaussian-weighted quartic fits.

    Returns spatial (ω, v), the fit offsets c0 and, for ``order`` ≥ 2, the Taylor
    coefficients of each local fit c(s) in s = t − t_k, shape R.shape + (5, 6)
    (None for order 1).
    """
    n = t.shape[0]
    sigma = _SIGMA_TIMES_CUTOFF / cutoff
    half = _WINDOW_SIGMAS * sigma
    lo = np.searchsorted(t, t - half, side="left")
    hi = np.searchsorted(t, t + half, side="right") - 1
    count = hi - lo + 1
    few = count < _MIN_SAMPLES
    if np.any(few):
        k = int(np.flatnonzero(few)[0])
        limit = _SIGMA_TIMES_CUTOFF * _WINDOW_SIGMAS / ((_MIN_SAMPLES - 1) * np.max(np.diff(t)))
        raise ValueError(
            f"twists_from_displacements: smoothing cutoff {cutoff:g} is too high for the "
            f"sampling: the window ±{half:.4g} (±{_WINDOW_SIGMAS:g}σ, σ = "
            f"{_SIGMA_TIMES_CUTOFF:.4f}/cutoff) around sample {k} holds {int(count[k])} "
            f"samples, at least {_MIN_SAMPLES} are needed; lower the cutoff (to about "
            f"{limit:.3g} or less)"
        )
    idx = np.arange(n)
    M = int(max(np.max(idx - lo), np.max(hi - idx)))
    offsets = np.arange(-M, M + 1)
    W = offsets.size
    batch = R.shape[1:]
    nb = int(np.prod(batch, dtype=np.int64))
    bad_pose = _bad_poses(R).reshape(n, nb)
    Rinv = R.inv()
    powers = np.arange(_DEGREE + 1)
    omega = np.empty((n, nb, 3))
    vel = np.empty((n, nb, 3))
    c0r = np.empty((n, nb, 3))
    c0d = np.empty((n, nb, 3))
    coef = np.empty((n, nb, _DEGREE + 1, 6)) if order > 1 else None
    taylor_scale = sigma ** -powers.astype(float)
    chunk = max(1, _CHUNK // (W * nb))
    for k0 in range(0, n, chunk):
        kk = idx[k0 : k0 + chunk]
        j = kk[:, None] + offsets[None, :]  # (Kc, W)
        inwin = (j >= lo[kk, None]) & (j <= hi[kk, None])
        jc = np.clip(j, 0, n - 1)
        z = (t[jc] - t[kk, None]) / sigma
        w = np.where(inwin, np.exp(-0.5 * z * z), 0.0)
        valid = inwin[..., None] & ~bad_pose[jc] & ~bad_pose[kk][:, None, :]  # (Kc, W, nb)
        wb = np.where(valid, w[..., None], 0.0)
        X = R[jc] @ Rinv[kk[:, None]]
        lr, ld = _logs(X)
        y = np.concatenate([lr.reshape(lr.shape[:2] + (nb, 3)),
                            ld.reshape(ld.shape[:2] + (nb, 3))], axis=-1)
        y = np.where(valid[..., None], y, 0.0)  # (Kc, W, nb, 6)
        ang = np.where(valid, K.norm(y[..., :3]), 0.0)
        wide = ang > _MAX_WINDOW_ANGLE
        if np.any(wide):
            kbad = int(kk[np.argwhere(wide)[0][0]])
            raise ValueError(
                "twists_from_displacements: the body turns by up to "
                f"{float(ang.max()):.3g} rad within the smoothing window around sample {kbad} "
                f"(must stay below 0.9π so that the logarithms do not wrap); raise the cutoff "
                "frequency"
            )
        V = z[..., None] ** powers  # (Kc, W, p+1)
        WV = wb[..., None] * V[:, :, None, :]  # (Kc, W, nb, p+1)
        G = np.einsum("kwna,kwb->knab", WV, V)
        rhs = np.einsum("kwna,kwnc->knac", WV, y)
        ok = valid.sum(axis=1) >= _MIN_SAMPLES  # (Kc, nb)
        G = np.where(ok[..., None, None], G, np.eye(_DEGREE + 1))
        c = np.linalg.solve(G, rhs)  # (Kc, nb, p+1, 6)
        c0 = np.where(ok[..., None], c[..., 0, :], np.nan)
        c1 = np.where(ok[..., None], c[..., 1, :], np.nan) / sigma
        sr, sd = _left_jacobian(c0[..., :3], c0[..., 3:], c1[..., :3], c1[..., 3:])
        omega[kk], vel[kk], c0r[kk], c0d[kk] = sr, sd, c0[..., :3], c0[..., 3:]
        if coef is not None:
            cc = c * taylor_scale[:, None]
            coef[kk] = np.where(ok[..., None, None], cc, np.nan)
    shape = (n, *batch, 3)
    full = None if coef is None else coef.reshape((n, *batch, _DEGREE + 1, 6))
    return (omega.reshape(shape), vel.reshape(shape), c0r.reshape(shape), c0d.reshape(shape),
            full)


def _series_cross(a: list[np.ndarray], b: list[np.ndarray], degree: int) -> list[np.ndarray]:
    """Truncated series product a(s) × b(s) of dual vectors stored as (..., 6) (ω | v)."""
    out = []
    for d in range(degree + 1):
        acc = np.zeros(np.broadcast_shapes(a[0].shape, b[0].shape))
        for i in range(min(d, len(a) - 1) + 1):
            j = d - i
            if j >= len(b):
                continue
            ar, ad, br, bd = a[i][..., :3], a[i][..., 3:], b[j][..., :3], b[j][..., 3:]
            acc[..., :3] += K.cross(ar, br)
            acc[..., 3:] += K.cross(ar, bd) + K.cross(ad, br)
        out.append(acc)
    return out


#: Most terms of the series J_l(c) c′ = Σₘ ad_cᵐ c′/(m + 1)! (it stops earlier once the
#: terms fall below 1e-17 of the sum; c(0) is the small fit offset, so a few suffice).
_MAX_BRACKETS = 60


def _twist_series(C: np.ndarray, count: int) -> list[np.ndarray]:
    """Taylor coefficients [sʲ] of ξ(s) = J_l(c(s)) c′(s), j < count, from c's coefficients.

    C has shape (..., 5, 6): the local fit c(s) = Σ C_d s^d.  With ad_c x = c × x
    (the dual cross product), J_l(c) = Σₘ ad_cᵐ/(m + 1)!, evaluated on truncated
    power series in s (exact to rounding: no finite difference).
    """
    deg = count - 1
    c = [C[..., d, :] for d in range(min(deg, _DEGREE) + 1)]
    dc = [(d + 1) * C[..., d + 1, :] if d + 1 <= _DEGREE else np.zeros_like(C[..., 0, :])
          for d in range(deg + 1)]
    total = [x.copy() for x in dc]
    X = dc
    with np.errstate(invalid="ignore", over="ignore"):
        ref = max(float(np.nanmax(np.abs(x), initial=0.0)) for x in total)
        fact = 1.0
        for m in range(1, _MAX_BRACKETS):
            X = _series_cross(c, X, deg)
            fact *= m + 1
            size = max(float(np.nanmax(np.abs(x), initial=0.0)) for x in X) / fact
            for d in range(deg + 1):
                total[d] = total[d] + X[d] / fact
            if not size > 1e-17 * max(ref, np.finfo(float).tiny):
                break
    return total


def _body_series(xi: list[np.ndarray], count: int) -> list[np.ndarray]:
    """Y_j(0), j < count: Y_0 = ξ, Y_{j+1} = Y_j′ − ξ × Y_j (series), so that the body
    twist's j-th derivative is Ad_{R⁻¹} Y_j (d/dt Ad_{R⁻¹} x = Ad_{R⁻¹}(ẋ − ξ × x))."""
    deg = count - 1
    Y = list(xi)
    out = [Y[0]]
    for j in range(1, count):
        dY = [(d + 1) * Y[d + 1] for d in range(len(Y) - 1)]
        br = _series_cross(xi, Y, deg - j)
        Y = [dY[d] - br[d] for d in range(deg - j + 1)]
        out.append(Y[0])
    return out


def derivative_weights(times: Any, index: int, *, smoothing: float | None = None,
                       order: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """The linear weights of the differentiator of :func:`twists_from_displacements` at a sample.

    To first order in the motion, the twist at sample ``index`` is Σ_j g_j x_j, where x_j are
    the (small) exponential coordinates of the samples j about the pose at ``index``: these g
    are the differentiator's impulse response.  Without smoothing they are the second-order
    (non-uniform) central difference (one-sided at the ends); with a ``smoothing`` cutoff
    (Hz) they are the slope row of the Gaussian-weighted local quartic least-squares fit.
    A slope estimated from independent per-sample noise of variance s² has variance s² Σ g².

    Parameters
    ----------
    times : array_like, shape (n,)
        Strictly increasing sample times (n ≥ 3).
    index : int
        The sample at which the derivative is taken.
    smoothing : float, optional
        Cutoff frequency (Hz) of the smoother, as in :func:`twists_from_displacements`.
    order : int, keyword-only
        The derivative of the exponential coordinates the weights give: 1 (default)
        the slope, i.e. the twist; k ≥ 2 the k-th derivative, i.e. to first order the
        (k − 1)-th time derivative of the twist, as returned by
        ``twists_from_displacements(..., order=k)[k - 1]`` (1 … 4; k ≥ 2 needs
        ``smoothing``): k! times row k of the local quartic fit.

    Returns
    -------
    indices : ndarray of int, shape (m,)
        The samples with a weight.
    weights : ndarray, shape (m,)
        Their weights (units 1/timeᵏ); they sum to 0 (a constant has no derivative).

    Examples
    --------
    >>> idx, g = derivative_weights(np.arange(5) * 0.1, 2)
    >>> idx.tolist(), np.round(g, 12).tolist()
    ([1, 2, 3], [-5.0, 0.0, 5.0])
    """
    t = _check_times(times, np.asarray(times).shape[0] if np.ndim(times) == 1 else -1)
    n = t.shape[0]
    if n < 3:
        raise ValueError(f"derivative_weights: at least 3 samples are needed, got {n}")
    k = int(index)
    if not -n <= k < n:
        raise IndexError(f"derivative_weights: index {index} is out of range for {n} samples")
    k %= n
    order = _check_order(order, smoothing, "derivative_weights")
    if smoothing is None or smoothing == 0:
        a_plus, a_minus, (a0, b0), (a1, b1) = _difference_coefficients(np.diff(t))
        if k == 0:
            return np.array([0, 1, 2]), np.array([-(a0 + b0), a0, b0])
        if k == n - 1:
            return np.array([n - 3, n - 2, n - 1]), np.array([-b1, -a1, a1 + b1])
        ap, am = a_plus[k - 1], a_minus[k - 1]
        return np.array([k - 1, k, k + 1]), np.array([-am, am - ap, ap])
    fc = float(smoothing)
    if not (np.isfinite(fc) and fc > 0):
        raise ValueError(f"derivative_weights: smoothing must be a positive cutoff, got {fc!r}")
    sigma = _SIGMA_TIMES_CUTOFF / fc
    half = _WINDOW_SIGMAS * sigma
    lo = int(np.searchsorted(t, t[k] - half, side="left"))
    hi = int(np.searchsorted(t, t[k] + half, side="right")) - 1
    if hi - lo + 1 < _MIN_SAMPLES:
        raise ValueError(f"derivative_weights: the smoothing window around sample {k} holds "
                         f"{hi - lo + 1} samples, at least {_MIN_SAMPLES} are needed")
    j = np.arange(lo, hi + 1)
    z = (t[j] - t[k]) / sigma
    w = np.exp(-0.5 * z * z)
    V = z[:, None] ** np.arange(_DEGREE + 1)
    G = (V * w[:, None]).T @ V
    # the order-th derivative of the local polynomial at its centre
    row = np.linalg.solve(G, (V * w[:, None]).T)[order] * (factorial(order) / sigma**order)
    return j, row


def _check_order(order: Any, smoothing: Any, where: str) -> int:
    if isinstance(order, bool) or not isinstance(order, (int, np.integer)):
        raise TypeError(f"{where}: order must be an integer, got {type(order).__name__}")
    k = int(order)
    if not 1 <= k <= _DEGREE:
        raise ValueError(f"{where}: order must be 1 … {_DEGREE} (the local fit is a quartic), "
                         f"got {k}")
    if k > 1 and (smoothing is None or smoothing == 0):
        raise ValueError(f"{where}: order={k} needs smoothing (a cutoff frequency): twist "
                         "derivatives come from the local polynomial fits")
    return k


@overload
def twists_from_displacements(R: Displacement, times: Any, *, smoothing: float | None = None,
                              frame: Frame = "spatial", order: Literal[1] = 1) -> DualVector:
    ...


@overload
def twists_from_displacements(R: Displacement, times: Any, *, smoothing: float | None = None,
                              frame: Frame = "spatial", order: int) -> Any:
    ...


def twists_from_displacements(R: Displacement, times: Any, *, smoothing: float | None = None,
                              frame: Frame = "spatial", order: int = 1
                              ) -> DualVector | list[DualVector]:
    """Twists of a sampled motion, differentiated on the group.

    Parameters
    ----------
    R : Displacement, shape (T, ...)
        Poses at ``times`` along axis 0 (T ≥ 3); further axes are a batch
        (e.g. several bodies).
    times : array_like, shape (T,)
        Strictly increasing sample times; uneven spacing is allowed.  Twists
        are per unit of these times (rad/s and length/s for seconds).
    smoothing : float or None, keyword-only
        None (default): no smoothing, second-order group finite differences.
        A float: the cutoff frequency f_c, in cycles per unit of ``times``
        (Hz for seconds), of a low-pass smoother, the way a Butterworth
        cutoff is chosen for marker data (4–10 Hz is usual for human
        movement).  See Notes.
    frame : {"spatial", "body"}, keyword-only
        "spatial" (default): ω + ε v in the fixed frame, v the velocity of
        the body point at the world origin.  "body": R⁻¹ @ (spatial twist),
        the body twist (see :func:`body_twist`).
    order : int, keyword-only
        1 (default): the twist.  k = 2 … 4: the twist and its first k − 1 time
        derivatives, from the same local fits (needs ``smoothing``).

    Returns
    -------
    DualVector, shape (T, ...)
        For ``order=1``.
    list of DualVector, each shape (T, ...)
        For ``order=k`` ≥ 2: [ξ, ξ̇, …, ξ⁽ᵏ⁻¹⁾] (in the body frame: the derivatives
        of the body twist), ready for :meth:`~dualkin.MotionJet.from_twists`.

    Raises
    ------
    ValueError
        If T < 3; if ``times`` is not 1-D, has the wrong length, is not
        finite or not strictly increasing (the message names the index); if
        ``frame`` is unknown; if ``smoothing`` is not a positive finite
        number, is too high for the sampling (a window with fewer than 6
        samples), or the body turns by more than 0.9π within a window.

    Notes
    -----
    **No smoothing.**  With L_k = log(R_{k+1} R_k⁻¹) (all T + 1 relative
    logarithms in one call), h₋ = t_k − t_{k−1} and h₊ = t_{k+1} − t_k, the
    interior twist is the non-uniform central difference of ψ₊ = L_k and
    ψ₋ = log(R_{k−1} R_k⁻¹) = −L_{k−1}::

        ξ_k = h₋/(h₊(h₊ + h₋)) L_k + h₊/(h₋(h₊ + h₋)) L_{k−1},

    and at the ends the one-sided second-order formula on log(R_1 R_0⁻¹),
    log(R_2 R_0⁻¹) (and its mirror image on R_{T−2}, R_{T−3}).  Each is the
    derivative at s = 0 of the curve f(s) = log(R(t_k + s) R_k⁻¹), whose
    slope there is the spatial twist.  It is **exact for constant-twist
    (screw) motion** at any spacing (then ψ± = ±h± ξ), and **second-order
    accurate** otherwise: the error is (h₋h₊/6) f‴ in the interior and
    −h₁(h₁ + h₂)/6 f‴ at the ends.  The rotation between consecutive samples
    must stay below π/2 (the end formulas span two steps): faster rotation
    aliases and cannot be detected.  A non-finite pose at sample j makes the
    twists NaN at j − 1, j and j + 1 (and at 0 if j ≤ 2, at T − 1 if
    j ≥ T − 3), and nowhere else.

    **Smoothing** (``smoothing = f_c``).  At each sample k the logarithms
    log(R_j R_k⁻¹) of its neighbours relative to R_k itself (so the angles
    stay small and never wrap) are fitted by a quartic in t_j − t_k, by
    least squares with Gaussian weights exp(−(t_j − t_k)²/(2σ²)),
    σ = 0.2337/f_c, over abs(t_j − t_k) ≤ 4σ.  The twist is that of the fitted
    curve c(s) at s = 0, J_l(c(0)) c′(0) (J_l the SE(3) left Jacobian), so
    the result does not depend on the noise of R_k to first order (with
    ``frame="body"`` it is moved to the body by the fitted pose
    exp(c(0)) R_k, not by the noisy R_k).  On uniformly sampled sinusoidal
    motion of frequency f the gain is (1 + x²/2) exp(−x²/2), x = 2πfσ:
    0.998 at f_c/4, 0.970 at f_c/2, 1/√2 at f_c, 0.071 at 2 f_c, 7e-4 at
    3 f_c (comparable to a 4th-order Butterworth filter, without phase lag).
    Constant-twist motion is still recovered exactly (the fit reproduces
    polynomials).  The first and last
    4σ of a recording use one-sided fits and are noisier.  Non-finite poses
    are left out of their neighbours' fits (gaps are bridged): the twist is
    NaN only at those samples and where fewer than 6 valid samples remain
    in the window.  Cost O(T·window) logarithms, computed in chunks.

    **Derivatives of the twist** (``order=k``).  The fitted curve's twist is
    ξ(s) = J_l(c(s)) c′(s); its time derivatives at s = 0 are computed exactly
    from the quartic's coefficients by power-series arithmetic on the bracket
    series J_l(c) = Σₘ ad_cᵐ/(m + 1)! (ad_c x = c × x, the dual cross product).
    When the local fits reproduce the motion (e.g. a motion about a fixed
    screw axis whose angle and slide are polynomials of degree ≤ 4) they are
    exact; with noise, to first order, the (k − 1)-th derivative is Σ_j g_j x_j
    with g = :func:`derivative_weights` ``(…, order=k)``.  Body-frame
    derivatives use d/dt (R⁻¹ x) = R⁻¹ (ẋ − ξ × x).

    Examples
    --------
    A constant screw motion, unevenly sampled, is recovered exactly:

    >>> xi = DualVector([0.0, 0.0, 2.0], [0.3, 0.0, 0.5])
    >>> t = np.array([0.0, 0.01, 0.03, 0.04, 0.07])
    >>> R = Displacement.exp(xi * t)             # batch shape (5,)
    >>> tw = twists_from_displacements(R, t)
    >>> bool(np.allclose(tw.real, xi.real) and np.allclose(tw.dual, xi.dual))
    True
    """
    R = _as_displacement(R)
    if R.ndim < 1:
        raise ValueError("twists_from_displacements: R must have a time axis, shape (T, ...)")
    n = R.shape[0]
    if n < 3:
        raise ValueError(f"twists_from_displacements: need at least 3 samples, got {n}")
    if frame not in ("spatial", "body"):
        raise ValueError(f"twists_from_displacements: frame must be 'spatial' or 'body', "
                         f"got {frame!r}")
    t = _check_times(times, n)
    order = _check_order(order, smoothing, "twists_from_displacements")
    dt = R.dtype
    if smoothing is None:
        w, v = _finite_difference(R, t)
        twist = DualVector._new(w.astype(dt), v.astype(dt))
        return spatial_to_body(R, twist) if frame == "body" else twist
    fc = float(smoothing)
    if not (np.isfinite(fc) and fc > 0):
        raise ValueError(
            f"twists_from_displacements: smoothing must be a positive cutoff frequency, got "
            f"{smoothing!r}"
        )
    w, v, c0r, c0d, coef = _smoothed(R, t, fc, order)
    twist = DualVector._new(w.astype(dt), v.astype(dt))
    if order == 1 and frame == "spatial":
        return twist
    out = [np.concatenate([w, v], axis=-1)]
    if order > 1:
        assert coef is not None
        series = _twist_series(coef, order)
        series[0] = out[0]  # the closed form J_l(c0) c1 (the series agrees to rounding)
        facts = [float(factorial(j)) for j in range(order)]
        out = [series[j] * facts[j] for j in range(order)]
        if frame == "body":  # Y_j(0) are the derivatives themselves (values, not coefficients)
            out = _body_series(series, order)
    if frame == "spatial":
        return [DualVector._new(x[..., :3].astype(dt), x[..., 3:].astype(dt)) for x in out]
    # body twist of the fitted curve: its pose at t_k is exp(c0) R_k
    with np.errstate(invalid="ignore"):
        fitted = Displacement.exp(DualVector._new(c0r, c0d)) @ R
        body = [spatial_to_body(fitted, DualVector._new(x[..., :3], x[..., 3:])) for x in out]
    res = [DualVector._new(b.real.astype(dt), b.dual.astype(dt)) for b in body]
    return res[0] if order == 1 else res

