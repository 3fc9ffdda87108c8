"""Interpolation of poses through keyframes along screws: piecewise ScLERP and a cubic SE(3) spline.

Both kinds write the motion on segment k (t_k ≤ t ≤ t_{k+1}, τ = t − t_k) as

    R(t) = R_k exp(p_k(τ)),   p_k(0) = 0,  p_k(h_k) = ψ_k = log(R_k⁻¹ R_{k+1}),

with p_k a polynomial with dual-vector coefficients (the screw vector of the
motion relative to R_k).  "linear": p_k(τ) = ψ_k τ/h_k, ScLERP, a constant twist
on each segment.  "cubic": p_k is the cubic Hermite polynomial with p_k′(0) = ξ_k
and p_k′(h_k) = J_r(ψ_k)⁻¹ ξ_{k+1}, where ξ_k is the body twist at knot k, so the
twist is continuous; the ξ_k of the interior knots make the acceleration
continuous too (C²).  The body twist of R_k exp(p) is J_r(p) ṗ, its derivative
J_r(p) p̈ + N(p, ṗ) (:func:`~dualkin.kinematics.jacobians.body_acceleration_term`),
so C² at knot k reads

    2 J_r(ψ_{k−1})/h_{k−1} ξ_{k−1} + 4 (1/h_{k−1} + 1/h_k) ξ_k + 2 J_r(ψ_k)⁻¹/h_k ξ_{k+1}
        = 6 ψ_{k−1}/h_{k−1}² + 6 ψ_k/h_k² − N(ψ_{k−1}, J_r(ψ_{k−1})⁻¹ ξ_k),

a block-tridiagonal system with dual-tensor blocks.  Its real part is exactly
the system of scipy's ``RotationSpline`` (Sara's attitude spline); the dual part
is linear, with the same matrix (factored once by block cyclic reduction).  N is
handled by fixed-point iteration (as scipy), to 1e-13.  End conditions (as
scipy): the twists at the first and last keyframe are the constant twists of the
first and last segment, so a constant-twist motion is reproduced exactly.
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np

from .._validate import frozen_getstate, frozen_setstate
from ..algebra.tensor import DualTensor
from ..algebra.vector import DualVector
from ..errors import NotConvergedError
from .displacement import Displacement
from .jacobians import (
    acceleration_term_factors,
    body_acceleration_term,
    right_jacobian,
    right_jacobian_inv,
)

__all__ = ["ScrewInterpolator"]

Kind = Literal["linear", "cubic"]
Frame = Literal["spatial", "body"]

#: Convergence of the fixed-point iteration for the knot twists (relative).
_SPLINE_TOL = 1e-13
#: Most fixed-point iterations (uniformly random keyframe rotations need ~35).
_SPLINE_MAX_ITER = 300


def _check_times(times: Any) -> np.ndarray:
    t = np.asarray(times)
    if t.dtype.kind not in "fiu":
        raise ValueError(f"ScrewInterpolator: times must be real numbers, got dtype {t.dtype}")
    t = t.astype(np.float64)
    if t.ndim != 1:
        raise ValueError(f"ScrewInterpolator: times must be 1-D, got shape {t.shape}")
    if t.shape[0] < 2:
        raise ValueError(f"ScrewInterpolator: need at least 2 keyframes, got {t.shape[0]}")
    bad = ~np.isfinite(t)
    if np.any(bad):
        raise ValueError(f"ScrewInterpolator: times must be finite; not finite at index "
                         f"{int(np.flatnonzero(bad)[0])}")
    dt = np.diff(t)
    if np.any(~(dt > 0)):
        i = int(np.flatnonzero(~(dt > 0))[0])
        raise ValueError(
            "ScrewInterpolator: times must be strictly increasing; "
            f"times[{i + 1}] = {float(t[i + 1])!r} <= times[{i}] = {float(t[i])!r}"
        )
    return t


def _dv(real: np.ndarray, dual: np.ndarray) -> DualVector:
    return DualVector._new(real, dual)


class _BlockTridiagonal:
    """A factored block-tridiagonal system L_j x_{j−1} + D_j x_j + U_j x_{j+1} = b_j (3×3 blocks).

    Block cyclic reduction, vectorised over the blocks and over a batch of independent
    systems: each level eliminates the odd-numbered unknowns (batched 3×3 inverses), so there
    are ⌈log₂ m⌉ levels of numpy calls and no per-block Python loop.  The factors are kept, so
    that the real and dual right-hand sides of every iteration reuse them.  It is stable for
    block diagonally dominant systems, which the spline's is (‖J_r‖ ≤ 1, ‖J_r⁻¹‖ ≤ π/2 for
    angles ≤ π, against a diagonal of 4(1/h₋ + 1/h₊)).

    Arrays have shape (nb, m, 3, 3); L[:, 0] and U[:, m − 1] are ignored.
    """

    def __init__(self, L: np.ndarray, D: np.ndarray, U: np.ndarray) -> None:
        L, D, U = np.array(L), np.array(D), np.array(U)
        L[:, 0] = 0.0
        U[:, -1] = 0.0
        self.levels: list[tuple[np.ndarray, ...]] = []
        while D.shape[1] > 1:
            m = D.shape[1]
            ne, no = (m + 1) // 2, m // 2
            Dinv_o = np.linalg.inv(D[:, 1::2])
            Lo, Uo = L[:, 1::2], U[:, 1::2]
            Le, De, Ue = L[:, 0::2], D[:, 0::2], U[:, 0::2]
            # neighbours of even row 2k: odd k − 1 (left) and odd k (right), zero-padded
            z = np.zeros_like(Dinv_o[:, :1])
            Dl = np.concatenate([z, Dinv_o], axis=1)[:, :ne]
            Dr = np.concatenate([Dinv_o, z], axis=1)[:, :ne]
            Ll = np.concatenate([z, Lo], axis=1)[:, :ne]
            Ul = np.concatenate([z, Uo], axis=1)[:, :ne]
            Lr = np.concatenate([Lo, z], axis=1)[:, :ne]
            Ur = np.concatenate([Uo, z], axis=1)[:, :ne]
            alpha = Le @ Dl  # multiplies row 2k − 1
            gamma = Ue @ Dr  # multiplies row 2k + 1
            self.levels.append((Dinv_o, Lo, Uo, alpha, gamma, np.array(ne), np.array(no)))
            D = De - alpha @ Ul - gamma @ Lr
            L = -(alpha @ Ll)
            U = -(gamma @ Ur)
        self.last = np.linalg.inv(D)

    def solve(self, b: np.ndarray) -> np.ndarray:
        """b (nb, m, 3) -> x (nb, m, 3)."""
        saved = []
        for _, _, _, alpha, gamma, ne_, _ in self.levels:
            ne = int(ne_)
            bo = b[:, 1::2]
            z = np.zeros_like(bo[:, :1])
            bl = np.concatenate([z, bo], axis=1)[:, :ne]
            br = np.concatenate([bo, z], axis=1)[:, :ne]
            saved.append(bo)
            b = b[:, 0::2] - np.einsum("bjik,bjk->bji", alpha, bl) \
                - np.einsum("bjik,bjk->bji", gamma, br)
        x = np.einsum("bjik,bjk->bji", self.last, b)
        for (Dinv_o, Lo, Uo, _, _, ne_, no_), bo in zip(reversed(self.levels), reversed(saved),
                                                        strict=True):
            ne, no = int(ne_), int(no_)
            xl = x[:, :no]  # even k, left of odd k
            xr = np.concatenate([x, np.zeros_like(x[:, :1])], axis=1)[:, 1:no + 1]
            xo = np.einsum("bjik,bjk->bji", Dinv_o,
                           bo - np.einsum("bjik,bjk->bji", Lo, xl)
                           - np.einsum("bjik,bjk->bji", Uo, xr))
            full = np.empty((x.shape[0], ne + no, 3), dtype=x.dtype)
            full[:, 0::2] = x
            full[:, 1::2] = xo
            x = full
        return x


class ScrewInterpolator:
    """Interpolate displacements through keyframes along screws (like scipy's Slerp/RotationSpline).

    Parameters
    ----------
    times : array_like, shape (N,)
        Strictly increasing keyframe times (N ≥ 2; uneven spacing allowed).
    poses : Displacement, shape (N, ...)
        The keyframes (axis 0 is time; further axes are a batch of
        independent trajectories).  They must be finite.
    kind : {"linear", "cubic"}
        "linear": piecewise ScLERP, R_k (R_k⁻¹ R_{k+1})^((t − t_k)/h_k), a
        constant twist on each segment (the twist jumps at the keyframes).
        "cubic": an interpolating spline on SE(3) with continuous twist and
        acceleration (C²) at the interior keyframes, whose end twists are the
        constant twists of the end segments; it reproduces a constant-twist
        (screw) motion exactly, and its rotation part is scipy's
        ``RotationSpline``.  See the module notes for the equations.
    extrapolate : bool, default False
        False: times outside [times[0], times[-1]] raise ValueError.  True:
        the end segments' motions are continued (for "linear", the end
        screws; for "cubic", the end polynomials).

    Raises
    ------
    ValueError
        If times are not 1-D, finite and strictly increasing, or do not
        match the poses; if a keyframe is not finite; for an unknown kind.
    NotConvergedError
        If the cubic spline's twists do not converge (not expected for
        keyframe steps below π).

    Notes
    -----
    Consecutive keyframes are joined by the shortest screw (rotation ≤ π), as
    log does; keyframes more than π apart in rotation are aliased.  Calling
    the interpolator gives a Displacement of shape ``t.shape + poses.shape[1:]``;
    :meth:`twist` and :meth:`acceleration` give dual vectors of that shape.

    Examples
    --------
    >>> import dualkin as dk
    >>> xi = dk.DualVector([0.0, 0.0, 1.0], [0.5, 0.0, 0.2])     # a constant twist
    >>> times = np.array([0.0, 0.4, 1.0, 1.3, 2.0])
    >>> keys = dk.Displacement.exp(xi * times)
    >>> spline = dk.ScrewInterpolator(times, keys, kind="cubic")
    >>> spline(0.7).allclose(dk.Displacement.exp(xi * 0.7))       # reproduced exactly
    True
    >>> bool(np.allclose(spline.twist(0.7).real, xi.real))
    True
    >>> spline([0.0, 1.0, 2.0]).shape
    (3,)
    """

    __slots__ = ("_c1", "_c2", "_c3", "_dtype", "_extrapolate", "_h", "_kind", "_poses",
                 "_times")

    _times: np.ndarray
    _h: np.ndarray
    _poses: Displacement
    _kind: str
    _extrapolate: bool
    _c1: DualVector
    _c2: DualVector
    _c3: DualVector
    _dtype: np.dtype[Any]

    def __init__(self, times: Any, poses: Displacement, kind: Kind = "linear",
                 extrapolate: bool = False) -> None:
        if not isinstance(poses, Displacement):
            raise TypeError(f"ScrewInterpolator: poses must be a Displacement, got "
                            f"{type(poses).__name__}")
        if kind not in ("linear", "cubic"):
            raise ValueError(f"ScrewInterpolator: kind must be 'linear' or 'cubic', got {kind!r}")
        t = _check_times(times)
        if poses.ndim < 1 or poses.shape[0] != t.shape[0]:
            raise ValueError(
                f"ScrewInterpolator: times has length {t.shape[0]} but poses has batch shape "
                f"{poses.shape} (need {t.shape[0]} poses along axis 0)"
            )
        Q = poses.rotation.astype(np.float64)
        rho = poses.translation.astype(np.float64)
        bad = ~(np.isfinite(Q).all(axis=(-2, -1)) & np.isfinite(rho).all(axis=-1))
        if np.any(bad):
            k = tuple(int(i) for i in np.argwhere(bad)[0])
            raise ValueError(f"ScrewInterpolator: keyframes must be finite; keyframe {k} is not")
        R = Displacement._new(Q, rho)
        h = np.diff(t)
        hb = h.reshape((-1,) + (1,) * (R.ndim - 1))
        psi = (R[:-1].inv() @ R[1:]).log()  # (N−1, ...)
        chord = psi * (1.0 / hb)
        if kind == "linear" or t.shape[0] == 2:
            c1 = chord
            zero = _dv(np.zeros_like(psi.real), np.zeros_like(psi.dual))
            c2 = c3 = zero
        else:
            xi = _knot_twists(psi, h, chord)
            m0 = xi[:-1]
            m1 = right_jacobian_inv(psi) @ xi[1:]
            c1 = m0
            c2 = psi * (3.0 / hb**2) - (m0 * 2.0 + m1) * (1.0 / hb)
            c3 = (m0 + m1) * (1.0 / hb**2) - psi * (2.0 / hb**3)
        for name, value in (("_times", t), ("_h", h), ("_poses", R), ("_kind", kind),
                            ("_extrapolate", bool(extrapolate)), ("_c1", c1), ("_c2", c2),
                            ("_c3", c3), ("_dtype", poses.dtype)):
            object.__setattr__(self, name, value)
        t.setflags(write=False)

    def __setattr__(self, name: str, value: Any) -> None:
        raise AttributeError("ScrewInterpolator is immutable")

    __getstate__ = frozen_getstate  # pickle and copy
    __setstate__ = frozen_setstate

    # ------------------------------------------------------------ access
    @property
    def times(self) -> np.ndarray:
        """The keyframe times, shape (N,) (read-only)."""
        return self._times

    @property
    def poses(self) -> Displacement:
        """The keyframes, shape (N, ...)."""
        return self._poses

    @property
    def kind(self) -> str:
        """"linear" or "cubic"."""
        return self._kind

    @property
    def extrapolate(self) -> bool:
        """Whether times outside the keyframes' range are allowed."""
        return self._extrapolate

    def __repr__(self) -> str:
        return (f"ScrewInterpolator(kind={self._kind!r}, {self._times.shape[0]} keyframes on "
                f"[{self._times[0]:g}, {self._times[-1]:g}], batch shape "
                f"{self._poses.shape[1:]}, extrapolate={self._extrapolate})")

    # -------------------------------------------------------- evaluation
    def _out(self, x: Any) -> Any:
        return x if self._dtype == np.float64 else x.astype(self._dtype)

    def _locate(self, t: Any, where: str) -> tuple[np.ndarray, np.ndarray, tuple[int, ...]]:
        tt = np.asarray(t)
        if tt.dtype.kind not in "fiu":
            raise ValueError(f"ScrewInterpolator.{where}: times must be real numbers, "
                             f"got dtype {tt.dtype}")
        tt = tt.astype(np.float64)
        if not np.all(np.isfinite(tt)):
            raise ValueError(f"ScrewInterpolator.{where}: times must be finite")
        t0, t1 = self._times[0], self._times[-1]
        if not self._extrapolate:
            out = (tt < t0) | (tt > t1)
            if np.any(out):
                bad = float(tt[out].flat[0])
                raise ValueError(
                    f"ScrewInterpolator.{where}: time {bad!r} is outside the keyframes' range "
                    f"[{float(t0)!r}, {float(t1)!r}] ({int(out.sum())} such times); pass "
                    "extrapolate=True to continue the end segments"
                )
        seg = np.searchsorted(self._times, tt, side="right") - 1
        seg = np.clip(seg, 0, self._times.shape[0] - 2)
        tau = tt - self._times[seg]
        return seg, tau, tt.shape

    def _curve(self, t: Any, where: str, order: int) -> tuple[Any, ...]:
        """(seg, p, ṗ, p̈) at the times (dual vectors of shape t.shape + batch)."""
        seg, tau, _ = self._locate(t, where)
        extra = (1,) * (self._poses.ndim - 1)
        tb = tau.reshape(tau.shape + extra)
        c1, c2, c3 = self._c1[seg], self._c2[seg], self._c3[seg]
        p = (c1 + (c2 + c3 * tb) * tb) * tb
        if order == 0:
            return seg, p
        pd = c1 + (c2 * 2.0 + c3 * (3.0 * tb)) * tb
        if order == 1:
            return seg, p, pd
        pdd = c2 * 2.0 + c3 * (6.0 * tb)
        return seg, p, pd, pdd

    def __call__(self, t: Any) -> Displacement:
        """The interpolated poses at times ``t`` (scalar or array): shape t.shape + batch.

        Keyframes are returned at their times to rounding (the start of each
        segment exactly).
        """
        seg, p = self._curve(t, "__call__", 0)
        return self._out(self._poses[seg] @ Displacement.exp(p))

    def twist(self, t: Any, frame: Frame = "spatial") -> DualVector:
        """The twist at times ``t``: spatial (default, dualkin's convention) or body.

        Spatial: ω + ε v of Ṙ R⁻¹ (v the velocity of the body point at the
        origin); body: R⁻¹ @ spatial.  For "linear" the twist is constant on
        each segment; at an interior keyframe the next segment's is returned.

        Examples
        --------
        >>> xi = dk.DualVector([0.0, 0.0, 2.0], [0.0, 1.0, 0.0])
        >>> times = np.array([0.0, 0.5, 1.0, 2.0])
        >>> spline = dk.ScrewInterpolator(times, dk.Displacement.exp(xi * times), kind="cubic")
        >>> tw = spline.twist([0.25, 1.5])
        >>> bool(np.allclose(tw.real, xi.real) and np.allclose(tw.dual, xi.dual))
        True
        """
        if frame not in ("spatial", "body"):
            raise ValueError(f"twist: frame must be 'spatial' or 'body', got {frame!r}")
        seg, p, pd = self._curve(t, "twist", 1)
        # linear: ṗ ∥ p, so J_r(p) ṗ = ṗ exactly
        body = pd if self._kind == "linear" else right_jacobian(p) @ pd
        if frame == "body":
            return self._out(body)
        return self._out((self._poses[seg] @ Displacement.exp(p)) @ body)

    def acceleration(self, t: Any, frame: Frame = "spatial") -> DualVector:
        """The time derivative of the twist at times ``t`` (α + ε v̇), spatial or body.

        The derivative of the spatial twist is the spatial image of the
        derivative of the body twist (R @ ·), and equals vect(R̈ R⁻¹) (see
        ``docs/conventions.md``).  "cubic": continuous at the interior
        keyframes.  "linear": zero inside the segments (the twist jumps at the
        keyframes, where the acceleration is not defined; 0 is returned there
        too).

        Examples
        --------
        >>> xi = dk.DualVector([0.0, 0.0, 2.0], [0.0, 1.0, 0.0])   # constant twist: no acceleration
        >>> times = np.array([0.0, 0.5, 1.0, 2.0])
        >>> spline = dk.ScrewInterpolator(times, dk.Displacement.exp(xi * times), kind="cubic")
        >>> acc = spline.acceleration(0.75)
        >>> bool(np.allclose(acc.real, 0.0, atol=1e-9) and np.allclose(acc.dual, 0.0, atol=1e-9))
        True
        """
        if frame not in ("spatial", "body"):
            raise ValueError(f"acceleration: frame must be 'spatial' or 'body', got {frame!r}")
        seg, p, pd, pdd = self._curve(t, "acceleration", 2)
        if self._kind == "linear":  # p̈ = 0 and ṗ ∥ p: exactly zero
            return self._out(pdd)
        body = right_jacobian(p) @ pdd + body_acceleration_term(p, pd)
        if frame == "body":
            return self._out(body)
        return self._out((self._poses[seg] @ Displacement.exp(p)) @ body)


def _knot_twists(psi: DualVector, h: np.ndarray, chord: DualVector) -> DualVector:
    """Body twists ξ_k at the N knots of the C² spline (N ≥ 3), shape (N, ...)."""
    n = psi.shape[0] + 1
    batch = psi.shape[1:]
    nb = int(np.prod(batch, dtype=np.int64))
    m = n - 2

    def flat(x: DualVector) -> DualVector:  # (k, ...) -> (nb, k)
        return _dv(np.moveaxis(x.real.reshape(x.shape[0], nb, 3), 0, 1),
                   np.moveaxis(x.dual.reshape(x.shape[0], nb, 3), 0, 1))

    P = flat(psi)  # (nb, N−1)
    Jr = right_jacobian(P)  # (nb, N−1)
    Jri = right_jacobian_inv(P)
    hh = h[None, :]
    # blocks of the equations at interior knots k = 1..N−2 (index j = k − 1)
    lower = DualTensor._new(Jr.real[:, 1:-1] * (2.0 / hh[:, 1:-1, None, None]),
                            Jr.dual[:, 1:-1] * (2.0 / hh[:, 1:-1, None, None]))
    upper = DualTensor._new(Jri.real[:, 1:-1] * (2.0 / hh[:, 1:-1, None, None]),
                            Jri.dual[:, 1:-1] * (2.0 / hh[:, 1:-1, None, None]))
    diag = np.broadcast_to((4.0 * (1.0 / h[:-1] + 1.0 / h[1:]))[:, None, None] * np.eye(3),
                           (nb, m, 3, 3))
    first = flat(chord)[:, 0]
    last = flat(chord)[:, -1]
    b0 = P[:, :-1] * (6.0 / hh[:, :-1] ** 2) + P[:, 1:] * (6.0 / hh[:, 1:] ** 2)
    b0r, b0d = np.array(b0.real), np.array(b0.dual)
    e0 = (Jr[:, 0] @ first) * (2.0 / h[0])
    e1 = (Jri[:, -1] @ last) * (2.0 / h[-1])
    b0r[:, 0] -= e0.real
    b0d[:, 0] -= e0.dual
    b0r[:, -1] -= e1.real
    b0d[:, -1] -= e1.dual
    # block rows j = 0..m−1: L_j couples ξ_j (unknown j − 1), U_j couples unknown j + 1
    z = np.zeros((nb, 1, 3, 3))
    lu = _BlockTridiagonal(np.concatenate([z, lower.real], axis=1), diag,
                           np.concatenate([upper.real, z], axis=1))

    def dual_part_of_matrix(x: np.ndarray) -> np.ndarray:
        """(dual blocks) @ x for the unknowns x (nb, m, 3)."""
        out = np.zeros_like(x)
        if m > 1:
            out[:, 1:] += np.einsum("bjik,bjk->bji", lower.dual, x[:, :-1])
            out[:, :-1] += np.einsum("bjik,bjk->bji", upper.dual, x[:, 1:])
        return out

    xr = np.array(flat(chord).real[:, :-1])  # initial guess: chord twists
    xd = np.array(flat(chord).dual[:, :-1])
    scale_r = 1.0 + float(np.max(np.abs(flat(chord).real)))
    scale_d = max(float(np.max(np.abs(flat(chord).dual))), np.finfo(np.float64).tiny)
    P0 = P[:, :-1]
    Jri0 = Jri[:, :-1]
    factors = acceleration_term_factors(P0)  # the same p = ψ_{k−1} at every iteration
    for _ in range(_SPLINE_MAX_ITER):
        end_rate = Jri0 @ _dv(xr, xd)  # ṗ_{k−1}(h) = J_r(ψ_{k−1})⁻¹ ξ_k
        nl = body_acceleration_term(P0, end_rate, factors)
        rr = lu.solve(b0r - nl.real)
        rd = lu.solve(b0d - nl.dual - dual_part_of_matrix(rr))
        dr = float(np.max(np.abs(rr - xr)))
        dd = float(np.max(np.abs(rd - xd)))
        xr, xd = rr, rd
        if dr <= _SPLINE_TOL * scale_r and dd <= _SPLINE_TOL * scale_d:
            break
    else:
        raise NotConvergedError(
            f"ScrewInterpolator: the cubic spline's twists did not converge in "
            f"{_SPLINE_MAX_ITER} iterations (last change {dr:.3g}, {dd:.3g}); keyframes are "
            "probably too far apart in rotation"
        )
    xi_r = np.concatenate([first.real[:, None], xr, last.real[:, None]], axis=1)
    xi_d = np.concatenate([first.dual[:, None], xd, last.dual[:, None]], axis=1)
    shape = (n, *batch, 3)
    return _dv(np.moveaxis(xi_r, 1, 0).reshape(shape), np.moveaxis(xi_d, 1, 0).reshape(shape))
