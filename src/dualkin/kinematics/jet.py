"""Jets of rigid motion: acceleration dual tensors of any order, poles, Taylor prediction.

A motion R(t) = Q(t) + ε ρ̃(t) Q(t) has, at an instant, the derivatives
R⁽ᵏ⁾ (dual tensors).  Its **n-th order acceleration dual tensor** is

    Φₖ = R⁽ᵏ⁾ Rᵀ,    so that R⁽ᵏ⁾ = Φₖ R,

with Φ₁ = Φ the velocity dual tensor (skew, Φ = ξ̃ for the spatial twist
ξ = ω + ε v) and Φ₂ = Ψ the acceleration dual tensor.  Differentiating
R⁽ᵏ⁾ = Φₖ R gives the recursion Φₖ₊₁ = Φ̇ₖ + Φₖ Φ; differentiating
R⁽ᵏ⁾ = (Φ R)⁽ᵏ⁻¹⁾ by Leibniz' rule gives the form used here, which needs only
the twist and its time derivatives ξ⁽ʲ⁾:

    Φₖ = Σ_{j=0}^{k-1} C(k-1, j) ξ̃⁽ʲ⁾ Φ_{k-1-j},      Φ₀ = I.

A :class:`MotionJet` holds R and ξ, ξ̇, …, ξ⁽ⁿ⁻¹⁾ (an n-jet of the motion)
and derives everything else from them, batched over leading axes.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from math import comb, factorial
from typing import Any

import numpy as np

from .. import _kernels as K
from .._base import as_float_array, result_dtype
from .._so3 import nearest_rotation
from .._validate import freeze, frozen_getstate, frozen_setstate
from ..algebra.number import DualNumber
from ..algebra.tensor import DualTensor
from ..algebra.vector import DualVector
from ._leibniz import leibniz_tensors
from .displacement import Displacement
from .motion import _as_displacement

__all__ = ["IsaMotion", "MotionJet"]

#: Relative smallest singular value of Aₖ = Re Φₖ below which the point whose
#: k-th derivative vanishes is not unique (the linear system Aₖ x = −bₖ is
#: singular to working precision): σ_min(Aₖ) ≤ POLE_RCOND · σ_max(Aₖ).
POLE_RCOND = 1e-10

#: Batch elements per chunk of the tensors' evaluation (its temporaries stay in the caches).
_CHUNK = 4096

#: Relative size of the symmetric part of Φₖ − Σ(…) in :meth:`MotionJet.from_derivatives`
#: above which the given tensors are not derivatives of a displacement.
DERIVATIVE_TOL = 1e-8


def _skew_mul(w: np.ndarray, M: np.ndarray) -> np.ndarray:
    """w̃ M for w (..., 3) and M (..., 3, 3): the cross product of w with each column of M."""
    cols = np.swapaxes(M, -1, -2)  # (..., column, 3)
    return np.swapaxes(K.cross(w[..., None, :], cols), -1, -2)


def _cross_dual(ar: np.ndarray, ad: np.ndarray, br: np.ndarray,
                bd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(a × b) for dual vectors: a_r × b_r + ε (a_r × b_d + a_d × b_r)."""
    return K.cross(ar, br), K.cross(ar, bd) + K.cross(ad, br)


def _check_order(k: Any, lo: int, hi: int, what: str) -> int:
    if isinstance(k, bool) or not isinstance(k, (int, np.integer)):
        raise TypeError(f"MotionJet.{what}: k must be an integer, got {type(k).__name__}")
    k = int(k)
    if not lo <= k <= hi:
        raise ValueError(f"MotionJet.{what}: k must be in {lo}..{hi} for a jet of order "
                         f"{hi if what != 'twist' else hi + 1}, got {k}")
    return k


class MotionJet:
    """The n-jet of a rigid motion at an instant: R and its first n time derivatives.

    Build one with :meth:`from_twists` (the spatial twist ξ = ω + ε v and its
    first n − 1 time derivatives) or :meth:`from_derivatives` (R⁽¹⁾ … R⁽ⁿ⁾).
    Everything is batched: R and the derivatives broadcast to one batch shape.

    Examples
    --------
    A constant twist: Φ₃ = −(ω·ω) ξ̃ (dual arithmetic; here ω·ω = 4):

    >>> xi = DualVector([0.0, 0.0, 2.0], [0.5, 0.0, 0.1])
    >>> jet = MotionJet.from_twists(Displacement.identity(), [xi, 0 * xi, 0 * xi])
    >>> jet.order
    3
    >>> bool(np.allclose(jet.tensor(3).real, -4 * jet.tensor(1).real))
    True
    >>> jet.point_derivative([1.0, 0.0, 0.0], 2)     # centripetal acceleration
    array([-4.,  1.,  0.])
    """

    __slots__ = ("_R", "_b", "_cache", "_v", "_vc", "_w", "_wc")

    _R: Displacement
    _w: tuple[np.ndarray, ...]
    _v: tuple[np.ndarray, ...]
    _wc: tuple[np.ndarray, ...]  # component-first copies (3, ...): fast elementwise kernels
    _vc: tuple[np.ndarray, ...]
    _cache: dict[int, tuple[np.ndarray, np.ndarray]]  # Φₖ, (..., 3, 3)
    _b: dict[int, np.ndarray]  # bₖ component-first, (3, ...)

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        raise TypeError("build a MotionJet with MotionJet.from_twists(R, twists) or "
                        "MotionJet.from_derivatives(R, derivatives)")

    # ----------------------------------------------------------- constructors
    @classmethod
    def _make(cls, R: Displacement, w: Sequence[np.ndarray], v: Sequence[np.ndarray],
              cache: dict[int, tuple[np.ndarray, np.ndarray]] | None = None) -> MotionJet:
        obj = object.__new__(cls)
        shapes = [R.shape] + [a.shape[:-1] for a in w] + [a.shape[:-1] for a in v]
        try:
            batch = np.broadcast_shapes(*shapes)
        except ValueError:
            raise ValueError("MotionJet: R and the derivatives do not broadcast: batch shapes "
                             + ", ".join(str(s) for s in shapes)) from None
        dt = result_dtype(R.rotation, *w, *v)
        if R.shape != batch:
            R = R.broadcast_to(batch)
        ws = tuple(_frozen(np.broadcast_to(a.astype(dt, copy=False), batch + (3,))) for a in w)
        vs = tuple(_frozen(np.broadcast_to(a.astype(dt, copy=False), batch + (3,))) for a in v)
        object.__setattr__(obj, "_R", R)
        object.__setattr__(obj, "_w", ws)
        object.__setattr__(obj, "_v", vs)
        object.__setattr__(obj, "_wc", tuple(np.ascontiguousarray(np.moveaxis(a, -1, 0))
                                             for a in ws))
        object.__setattr__(obj, "_vc", tuple(np.ascontiguousarray(np.moveaxis(a, -1, 0))
                                             for a in vs))
        given = {k: (_frozen(np.broadcast_to(a, batch + (3, 3))),
                     _frozen(np.broadcast_to(b, batch + (3, 3))))
                 for k, (a, b) in (cache or {}).items()}
        object.__setattr__(obj, "_cache", given)
        object.__setattr__(obj, "_b", {})
        return obj

    @classmethod
    def from_twists(cls, R: Any, twists: Sequence[DualVector]) -> MotionJet:
        """The jet of order n = len(twists) from the spatial twist and its derivatives.

        Parameters
        ----------
        R : Displacement, shape (...)
            The pose at the instant.
        twists : sequence of DualVector, each shape (...)
            ξ, ξ̇, …, ξ⁽ⁿ⁻¹⁾: the spatial twist ω + ε v (both in the fixed frame,
            v the velocity of the body point at the origin; see
            :func:`~dualkin.kinematics.spatial_twist`) and its first n − 1 time derivatives.

        Returns
        -------
        MotionJet
            Of order n: R⁽¹⁾ … R⁽ⁿ⁾ are determined.

        Examples
        --------
        >>> xi = DualVector([0.0, 0.0, 2.0], [0.5, 0.0, 0.1])
        >>> jet = MotionJet.from_twists(Displacement.identity(), [xi, 0 * xi, 0 * xi])
        >>> jet.order, jet.shape
        (3, ())
        """
        R = _as_displacement(R)
        tw = list(twists) if not isinstance(twists, DualVector) else [twists]
        if not tw:
            raise ValueError("MotionJet.from_twists: at least one twist (ξ) is needed")
        for i, t in enumerate(tw):
            if not isinstance(t, DualVector):
                raise TypeError(f"MotionJet.from_twists: twists[{i}] must be a DualVector "
                                f"(ω + ε v), got {type(t).__name__}")
        return cls._make(R, [t.real for t in tw], [t.dual for t in tw])

    @classmethod
    def from_derivatives(cls, R: Any, derivatives: Sequence[DualTensor], *,
                         tol: float = DERIVATIVE_TOL) -> MotionJet:
        """The jet of order n = len(derivatives) from R⁽¹⁾ … R⁽ⁿ⁾.

        Parameters
        ----------
        R : Displacement, shape (...)
        derivatives : sequence of DualTensor, each shape (...)
            R⁽ᵏ⁾ = Q⁽ᵏ⁾ + ε (ρ̃Q)⁽ᵏ⁾, k = 1 … n (e.g. from
            :func:`~dualkin.kinematics.displacement_rate`).
        tol : float, keyword-only
            Relative size of the symmetric part allowed in each
            ξ̃⁽ᵏ⁻¹⁾ recovered from them (they must be skew for derivatives of a
            displacement).

        Raises
        ------
        ValueError
            If the tensors are not the derivatives of a displacement (a
            recovered ξ̃⁽ᵏ⁾ has a symmetric part above ``tol``).

        Examples
        --------
        >>> xi = DualVector([0.0, 0.0, 2.0], [0.5, 0.0, 0.1])
        >>> jet = MotionJet.from_twists(Displacement.identity(), [xi, 0 * xi, 0 * xi])
        >>> again = MotionJet.from_derivatives(jet.pose, [jet.derivative(k) for k in (1, 2, 3)])
        >>> bool(np.allclose(again.twist(0).dual, xi.dual))
        True
        """
        return cls._from_derivatives(R, derivatives, tol, None)

    @classmethod
    def _from_derivatives(cls, R: Any, derivatives: Sequence[DualTensor], tol: float,
                          hints: Sequence[float] | None) -> MotionJet:
        R = _as_displacement(R)
        ds = list(derivatives) if not isinstance(derivatives, DualTensor) else [derivatives]
        if not ds:
            raise ValueError("MotionJet.from_derivatives: at least one derivative (Ṙ) is needed")
        for i, d in enumerate(ds):
            if not isinstance(d, DualTensor) or isinstance(d, Displacement):
                raise TypeError(f"MotionJet.from_derivatives: derivatives[{i}] must be a "
                                f"DualTensor, got {type(d).__name__}")
        Q, D = R.rotation, R.dual
        Qt, Dt = np.swapaxes(Q, -1, -2), np.swapaxes(D, -1, -2)
        phis = {k + 1: (K.matmul(d.real, Qt), K.matmul(d.real, Dt) + K.matmul(d.dual, Qt))
                for k, d in enumerate(ds)}
        w: list[np.ndarray] = []
        v: list[np.ndarray] = []
        for k in range(1, len(ds) + 1):
            Ar, Ad = phis[k]
            Ar, Ad = np.array(Ar), np.array(Ad)
            d = ds[k - 1]
            scale = max(_amax(Ar), _amax(Ad), _amax(d.real) * (1.0 + _amax(D)), _amax(d.dual),
                        hints[k - 1] if hints is not None else 0.0)
            for j in range(k - 1):
                c = comb(k - 1, j)
                m = k - 1 - j
                Br, Bd = _phi_from(phis, m, Ar)
                tr = c * _skew_mul(w[j], Br)
                td = c * (_skew_mul(w[j], Bd) + _skew_mul(v[j], Br))
                scale = max(scale, _amax(tr), _amax(td))
                Ar = Ar - tr
                Ad = Ad - td
            scale = max(scale, np.finfo(float).tiny)
            sym = max(float(np.max(np.abs(Ar + np.swapaxes(Ar, -1, -2)), initial=0.0)),
                      float(np.max(np.abs(Ad + np.swapaxes(Ad, -1, -2)), initial=0.0)))
            if not np.isfinite(scale) or sym > 2 * tol * scale:
                raise ValueError(
                    f"MotionJet.from_derivatives: derivatives[{k - 1}] (R⁽{k}⁾) is not the "
                    f"derivative of a displacement: R⁽{k}⁾Rᵀ minus its lower-order terms has a "
                    f"symmetric part {sym / (2 * scale):.3g} of its size (tolerance {tol:g})")
            w.append(K.vee(Ar))
            v.append(K.vee(Ad))
        return cls._make(R, w, v, phis)

    # ------------------------------------------------------------- properties
    @property
    def order(self) -> int:
        """n: the highest derivative of R the jet determines."""
        return len(self._w)

    @property
    def shape(self) -> tuple[int, ...]:
        """The batch shape."""
        return self._R.shape

    @property
    def pose(self) -> Displacement:
        """R at the instant."""
        return self._R

    def __repr__(self) -> str:
        return f"MotionJet(order={self.order}, shape={self.shape})"

    def __setattr__(self, name: str, value: Any) -> None:
        raise AttributeError("MotionJet is immutable")

    __getstate__ = frozen_getstate  # pickle and copy
    __setstate__ = frozen_setstate

    def __getitem__(self, key: Any) -> MotionJet:
        R = self._R[key]
        idx = key if isinstance(key, tuple) else (key,)
        w = [a[idx + (slice(None),)] if self.shape else a for a in self._w]
        v = [a[idx + (slice(None),)] if self.shape else a for a in self._v]
        return MotionJet._make(R, w, v)

    # -------------------------------------------------------------- the jet
    def _fill(self, n: int) -> None:
        """Compute Φ₁ … Φₙ at once, with :func:`leibniz_tensors`.

        numpy evaluates it on component-first arrays (each entry of the formula a whole
        chunk of the batch at once); with the fast backend and a batch of at least
        ``NUMBA_MIN_BATCH`` it is compiled and run once per pose
        (:mod:`dualkin.kinematics._jet_numba`).  For 1e5 poses, Φ₁ … Φ₆ take about 9× one
        numpy ``Displacement.log`` of the same batch with numpy, 2–3× compiled
        (``benchmarks/bench_jet.py``).
        """
        if all(k in self._cache for k in range(1, n + 1)):
            return
        from .._backend import use_numba

        size = int(np.prod(self.shape, dtype=np.int64))
        dt = self._wc[0].dtype
        binom = np.array([[comb(a, b) for b in range(n)] for a in range(n)], dtype=dt)
        if use_numba(size):
            from ._jet_numba import leibniz_tensors as compiled

            w = np.stack(self._w[:n], axis=-2).reshape(size, n, 3)
            v = np.stack(self._v[:n], axis=-2).reshape(size, n, 3)
            A, D = compiled(w, v, binom)  # (size, n, 3, 3)
            parts = [(A[:, k - 1].reshape(self.shape + (3, 3)),
                      D[:, k - 1].reshape(self.shape + (3, 3))) for k in range(1, n + 1)]
        else:
            w = np.stack(self._wc[:n]).reshape(n, 3, size)
            v = np.stack(self._vc[:n]).reshape(n, 3, size)
            A = np.zeros((n, 3, 3, size), dtype=dt)
            D = np.zeros_like(A)
            for lo in range(0, size, _CHUNK):  # chunks: the temporaries stay in the caches
                sl = slice(lo, lo + _CHUNK)
                leibniz_tensors(w[..., sl], v[..., sl], A[..., sl], D[..., sl], binom, n)
            A = A.reshape((n, 3, 3) + self.shape)
            D = D.reshape((n, 3, 3) + self.shape)
            parts = [(np.moveaxis(A[k - 1], (0, 1), (-2, -1)),
                      np.moveaxis(D[k - 1], (0, 1), (-2, -1))) for k in range(1, n + 1)]
        for k in range(1, n + 1):
            if k not in self._cache:
                self._cache[k] = (_frozen(parts[k - 1][0]), _frozen(parts[k - 1][1]))

    def _phi(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        """Φₖ as (..., 3, 3) arrays (k = 0: the identity)."""
        if k == 0:
            eye = np.broadcast_to(np.eye(3, dtype=self._R.dtype), self.shape + (3, 3))
            return eye, np.zeros_like(eye)
        if k not in self._cache:
            self._fill(self.order)
        return self._cache[k]

    def tensor(self, k: int) -> DualTensor:
        """Φₖ = R⁽ᵏ⁾ Rᵀ, the k-th order acceleration dual tensor, k = 1 … n.

        Φ₁ is the velocity dual tensor ξ̃ and Φ₂ the acceleration dual tensor
        Ψ = Φ̇ + Φ².  Shape (...), each part (..., 3, 3).

        Examples
        --------
        >>> xi = DualVector([0.0, 0.0, 2.0], [0.5, 0.0, 0.1])
        >>> jet = MotionJet.from_twists(Displacement.identity(), [xi, 0 * xi, 0 * xi])
        >>> jet.tensor(2).real.diagonal()       # Ψ = ω̃² for a constant twist
        array([-4., -4.,  0.])
        """
        k = _check_order(k, 1, self.order, "tensor")
        return DualTensor._new(*self._phi(k))

    def derivative(self, k: int) -> DualTensor:
        """R⁽ᵏ⁾ = Φₖ R, k = 0 … n (k = 0: R itself, as a DualTensor).

        Examples
        --------
        >>> xi = DualVector([0.0, 0.0, 2.0], [0.5, 0.0, 0.1])
        >>> jet = MotionJet.from_twists(Displacement.identity(), [xi, 0 * xi, 0 * xi])
        >>> jet.derivative(0).real.diagonal()
        array([1., 1., 1.])
        """
        k = _check_order(k, 0, self.order, "derivative")
        Q, D = self._R.rotation, self._R.dual
        if k == 0:
            return DualTensor._new(Q, D)
        Ar, Ad = self._phi(k)
        return DualTensor._new(K.matmul(Ar, Q), K.matmul(Ar, D) + K.matmul(Ad, Q))

    def twist(self, k: int = 0) -> DualVector:
        """ξ⁽ᵏ⁾, the k-th time derivative of the spatial twist, k = 0 … n − 1.

        Examples
        --------
        >>> xi = DualVector([0.0, 0.0, 2.0], [0.5, 0.0, 0.1])
        >>> jet = MotionJet.from_twists(Displacement.identity(), [xi, 0 * xi, 0 * xi])
        >>> jet.twist(0).real
        array([0., 0., 2.])
        """
        k = _check_order(k, 0, self.order - 1, "twist")
        return DualVector._new(self._w[k], self._v[k])

    def _affine(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        """(Aₖ, bₖ) with x⁽ᵏ⁾ = Aₖ x + bₖ for the body point now at x (k ≥ 1).

        bₖ, the k-th derivative of the body point at the origin, follows from
        T⁽ᵏ⁾T⁻¹ = Σⱼ C(k-1, j) Ξ⁽ʲ⁾ T⁽ᵏ⁻¹⁻ʲ⁾T⁻¹ (Ξ the 4×4 twist):
        bₖ = v⁽ᵏ⁻¹⁾ + Σ_{j ≤ k-2} C(k-1, j) ω⁽ʲ⁾ × b_{k-1-j}.
        """
        if k not in self._b:
            b = np.array(self._vc[k - 1])
            for j in range(k - 1):
                b += comb(k - 1, j) * _cross_c(self._wc[j], self._bcomp(k - 1 - j))
            self._b[k] = _frozen(b)
        return self._phi(k)[0], np.moveaxis(self._b[k], 0, -1)

    def _bcomp(self, k: int) -> np.ndarray:
        self._affine(k)
        return self._b[k]

    def point_derivative(self, points: Any, k: int) -> np.ndarray:
        """x⁽ᵏ⁾: the k-th time derivative of the body points that are now at ``points``.

        Parameters
        ----------
        points : array_like, shape (..., 3) or (..., m, 3)
            Positions at the instant, in the fixed frame: broadcast against the
            jet's batch shape (...), or m points per jet with one more axis.
        k : int
            0 … n (1: velocity, 2: acceleration, 3: jerk, 4: snap, …).

        Returns
        -------
        ndarray, shape of the broadcast points
            Aₖ x + bₖ, where Aₖ = Re Φₖ = Q⁽ᵏ⁾Qᵀ and bₖ is the k-th derivative
            of the body point at the origin.

        Examples
        --------
        >>> xi = DualVector([0.0, 0.0, 2.0], [0.5, 0.0, 0.1])
        >>> jet = MotionJet.from_twists(Displacement.identity(), [xi, 0 * xi, 0 * xi])
        >>> jet.point_derivative([[1.0, 0.0, 0.0], [0.0, 0.0, 5.0]], 1)   # velocities
        array([[0.5, 2. , 0.1],
               [0.5, 0. , 0.1]])
        """
        k = _check_order(k, 0, self.order, "point_derivative")
        p = as_float_array(points, result_dtype(self._w[0], points))
        if p.ndim < 1 or p.shape[-1] != 3:
            raise ValueError(f"MotionJet.point_derivative: points must have shape (..., 3), "
                             f"got {p.shape}")
        if k == 0:
            return np.broadcast_to(p, np.broadcast_shapes(p.shape, self.shape + (3,))).copy()
        A, b = self._affine(k)
        if p.ndim == len(self.shape) + 2:  # (..., m, 3): m points per jet
            return K.matvec(A[..., None, :, :], p) + b[..., None, :]
        return K.matvec(A, p) + b

    def pole_exists(self, k: int) -> np.ndarray:
        """Whether one point has zero k-th derivative (Aₖ = Re Φₖ nonsingular), shape (...).

        k = 1 never (Re Φ₁ = ω̃ is singular in 3-D: the points of zero velocity,
        if any, form the ISA of a pure rotation); k = 2 iff ω × ω̇ ≠ 0.

        Examples
        --------
        >>> xi = DualVector([0.0, 0.0, 2.0], [0.5, 0.0, 0.1])
        >>> jet = MotionJet.from_twists(Displacement.identity(), [xi, 0 * xi, 0 * xi])
        >>> bool(jet.pole_exists(2))            # ω̇ = 0: the whole axis accelerates alike
        False
        """
        k = _check_order(k, 1, self.order, "pole_exists")
        s = np.linalg.svd(self._phi(k)[0], compute_uv=False)
        with np.errstate(invalid="ignore"):
            return np.asarray(s[..., 2] > POLE_RCOND * s[..., 0])

    def pole(self, k: int) -> np.ndarray:
        """The point whose k-th derivative vanishes (the k-th order pole), shape (..., 3).

        NaN where it is not unique (see :meth:`pole_exists`; its threshold is
        :data:`POLE_RCOND`).  k = 2 gives the acceleration pole, k = 3 the
        jerk pole.

        Examples
        --------
        >>> w = DualVector([0.0, 0.0, 1.0], [0.0, 0.0, 0.0])
        >>> wd = DualVector([1.0, 0.0, 0.0], [0.0, 0.0, 0.0])
        >>> spin = MotionJet.from_twists(Displacement.identity(), [w, wd])
        >>> spin.pole(2)                       # a pure rotation about the origin
        array([0., 0., 0.])
        """
        k = _check_order(k, 1, self.order, "pole")
        A, b = self._affine(k)
        ok = self.pole_exists(k)
        safe = np.where(ok[..., None, None], A, np.eye(3, dtype=A.dtype))
        x = np.linalg.solve(safe, -b[..., None])[..., 0]
        r = -b - K.matvec(safe, x)  # one step of iterative refinement
        x = x + np.linalg.solve(safe, r[..., None])[..., 0]
        return np.where(ok[..., None], x, np.nan)

    def taylor(self, s: Any) -> Displacement:
        """R(t₀ + s) predicted from the jet: exact to order n in s.

        The truncated series M(s) = Σₖ sᵏ/k! Φₖ (k = 0 … n) is within O(sⁿ⁺¹)
        of the orthogonal R(t₀ + s) R(t₀)ᵀ; it is projected onto the nearest
        displacement (rotation by the polar factor of Re M, translation from the
        skew part of Du M · Qᵀ), which keeps the error O(sⁿ⁺¹), and applied to R.

        Parameters
        ----------
        s : array_like
            Time offsets, broadcast against the batch shape.

        Examples
        --------
        >>> xi = DualVector([0.0, 0.0, 2.0], [0.5, 0.0, 0.1])
        >>> jet = MotionJet.from_twists(Displacement.identity(), [xi, 0 * xi, 0 * xi])
        >>> exact = Displacement.exp(xi * 0.01)         # a constant twist: R(s) = exp(s ξ)
        >>> bool((jet.taylor(0.01) @ exact.inv()).allclose(Displacement.identity(), atol=1e-8))
        True
        """
        s = as_float_array(s, result_dtype(self._w[0], s))
        Ar = np.zeros(np.broadcast_shapes(s.shape, self.shape) + (3, 3), dtype=s.dtype)
        Ad = np.zeros_like(Ar)
        Ar += np.eye(3, dtype=s.dtype)
        sk = s[..., None, None]
        for k in range(1, self.order + 1):
            f = sk**k / factorial(k)
            pr, pd = self._phi(k)
            Ar = Ar + f * pr
            Ad = Ad + f * pd
        Q, _ = nearest_rotation(Ar)
        rho = K.vee(K.matmul(Ad, np.swapaxes(Q, -1, -2)))
        return Displacement._new(Q, rho) @ self._R

    # --------------------------------------------------------- two motions
    def _derivs(self) -> list[DualTensor]:
        return [self.derivative(k) for k in range(self.order + 1)]

    def relative_to(self, other: MotionJet) -> MotionJet:
        """The jet of this body's motion relative to ``other``: of R_otherᵀ R_this.

        Both jets are given in the fixed frame; the result is in ``other``'s
        body frame, of the lower of the two orders.  This is the higher-order
        Coriolis theorem: (R_oᵀ R)⁽ᵏ⁾ = Σⱼ C(k, j) (R_o⁽ʲ⁾)ᵀ R⁽ᵏ⁻ʲ⁾.

        Examples
        --------
        >>> xi = DualVector([0.0, 0.0, 2.0], [0.5, 0.0, 0.1])
        >>> jet = MotionJet.from_twists(Displacement.identity(), [xi, 0 * xi, 0 * xi])
        >>> still = jet.relative_to(jet)                  # a body seen from itself
        >>> bool(np.allclose(still.tensor(2).real, 0.0))
        True
        """
        if not isinstance(other, MotionJet):
            raise TypeError(f"relative_to: other must be a MotionJet, got {type(other).__name__}")
        n = min(self.order, other.order)
        a, b = other._derivs(), self._derivs()
        out, hints = _leibniz([t.T for t in a], b, n)
        return MotionJet._from_derivatives(other._R.inv() @ self._R, out, DERIVATIVE_TOL, hints)

    def compose(self, other: MotionJet) -> MotionJet:
        """The jet of R_this R_other (``other`` a motion expressed in this body's frame).

        Examples
        --------
        >>> xi = DualVector([0.0, 0.0, 2.0], [0.5, 0.0, 0.1])
        >>> jet = MotionJet.from_twists(Displacement.identity(), [xi, 0 * xi, 0 * xi])
        >>> rest = MotionJet.from_twists(Displacement.identity(), [0 * xi, 0 * xi])
        >>> bool(np.allclose(jet.compose(rest).tensor(2).real, jet.tensor(2).real))
        True
        """
        if not isinstance(other, MotionJet):
            raise TypeError(f"compose: other must be a MotionJet, got {type(other).__name__}")
        n = min(self.order, other.order)
        a, b = self._derivs(), other._derivs()
        out, hints = _leibniz(a, b, n)
        return MotionJet._from_derivatives(self._R @ other._R, out, DERIVATIVE_TOL, hints)

    # ----------------------------------------------------------- moving ISA
    def isa_motion(self) -> IsaMotion:
        """How the instantaneous screw axis moves: the fixed axode at this instant.

        Needs order ≥ 2 (ξ and ξ̇); the axode's dual curvature needs order ≥ 3.
        See :class:`IsaMotion`.

        Examples
        --------
        >>> xi = DualVector([0.0, 0.0, 2.0], [0.5, 0.0, 0.1])
        >>> jet = MotionJet.from_twists(Displacement.identity(), [xi, 0 * xi, 0 * xi])
        >>> isa = jet.isa_motion()
        >>> isa.point, float(isa.pitch)        # the ISA: the z axis through (0, 0.25)
        (array([0.  , 0.25, 0.  ]), 0.05)
        """
        if self.order < 2:
            raise ValueError("MotionJet.isa_motion: the ISA's motion needs a jet of order ≥ 2 "
                             f"(the twist and its rate), this one has order {self.order}")
        return _isa_motion(self)


@dataclass(frozen=True, eq=False)
class IsaMotion:
    """The motion of the instantaneous screw axis (ISA) at an instant; arrays shape (..., …).

    The ISA of the spatial twist ξ = ω + ε v is the line of direction
    u = ω/‖ω‖ through p = ω × v/‖ω‖², with pitch h = ω·v/‖ω‖².  As t runs,
    it sweeps the fixed axode, a ruled surface.  With u̇, ṗ the rates of
    this directrix,

    * the **striction point** (where the ISA is closest to its neighbour at
      t + dt: the foot of their common normal as dt → 0) is
      p − (ṗ·u̇ / u̇·u̇) u;
    * the **distribution parameter** δ = det[u, u̇, ṗ] / (u̇·u̇) is the
      axode's rate of twist (length per radian of turn of the ISA);
    * in dual form the ISA is the unit line U = ξ/‖ξ‖ (‖ξ‖ the dual norm);
      U̇'s dual norm is ‖u̇‖ (1 + ε δ), and the **dual geodesic curvature**
      (U, U̇, Ü)/‖U̇‖³ (order ≥ 3) gives the real curvature of the spherical
      image of u and, in its dual part, how the distribution changes.

    Where ω = 0 there is no ISA (NaN); where u̇ = 0 (the ISA keeps its
    direction, e.g. planar motion) the striction point and δ are NaN.
    """

    direction: np.ndarray  #: u, (..., 3)
    point: np.ndarray  #: p, the ISA's point nearest the origin, (..., 3)
    pitch: np.ndarray  #: h, (...)
    direction_rate: np.ndarray  #: u̇, (..., 3)
    point_rate: np.ndarray  #: ṗ, (..., 3)
    pitch_rate: np.ndarray  #: ḣ, (...)
    striction_point: np.ndarray  #: (..., 3)
    distribution_parameter: np.ndarray  #: δ, (...)
    curvature: DualNumber  #: dual geodesic curvature, (...); NaN when the order is < 3

    def __post_init__(self) -> None:
        freeze(self)


def _isa_motion(jet: MotionJet) -> IsaMotion:
    w, v = jet._w[0], jet._v[0]
    wd, vd = jet._w[1], jet._v[1]
    with np.errstate(invalid="ignore", divide="ignore"):
        n2 = K.dot(w, w)
        nw = np.sqrt(n2)
        u = w / nw[..., None]
        cw = K.cross(w, v)
        p = cw / n2[..., None]
        h = K.dot(w, v) / n2
        wwd = K.dot(w, wd)
        ud = (wd - u * K.dot(u, wd)[..., None]) / nw[..., None]
        pd = ((K.cross(wd, v) + K.cross(w, vd)) / n2[..., None]
              - 2.0 * (wwd / n2)[..., None] * p)
        hd = (K.dot(wd, v) + K.dot(w, vd)) / n2 - 2.0 * h * wwd / n2
        uu = K.dot(ud, ud)
        moving = uu > (1e-14 * nw) ** 2 * np.maximum(1.0, K.dot(wd, wd) / np.where(n2 > 0, n2, 1))
        uu_safe = np.where(moving, uu, 1.0)
        lam = -K.dot(pd, ud) / uu_safe
        strict = np.where(moving[..., None], p + lam[..., None] * u, np.nan)
        delta = np.where(moving, K.dot(u, K.cross(ud, pd)) / uu_safe, np.nan)
        if jet.order >= 3:
            curv = _dual_curvature(jet)
        else:
            nan = np.full(jet.shape, np.nan)
            curv = DualNumber._new(nan, nan.copy())
    return IsaMotion(u, p, h, ud, pd, hd, strict, delta, curv)


def _dual_curvature(jet: MotionJet) -> DualNumber:
    """(U, U̇, Ü)/‖U̇‖³ for the unit line U = ξ/‖ξ‖ (dual arithmetic on (real, dual) pairs)."""
    x = [(jet._w[i], jet._v[i]) for i in range(3)]

    def dot(a: tuple[np.ndarray, np.ndarray], b: tuple[np.ndarray, np.ndarray]
            ) -> tuple[np.ndarray, np.ndarray]:
        return K.dot(a[0], b[0]), K.dot(a[0], b[1]) + K.dot(a[1], b[0])

    def sc(a: tuple[np.ndarray, np.ndarray], s: tuple[np.ndarray, np.ndarray]
           ) -> tuple[np.ndarray, np.ndarray]:
        return a[0] * s[0][..., None], a[1] * s[0][..., None] + a[0] * s[1][..., None]

    def inv(s: tuple[np.ndarray, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        return 1.0 / s[0], -s[1] / s[0] ** 2

    def mul(a: tuple[np.ndarray, np.ndarray], b: tuple[np.ndarray, np.ndarray]
            ) -> tuple[np.ndarray, np.ndarray]:
        return a[0] * b[0], a[0] * b[1] + a[1] * b[0]

    def sub(a: tuple[np.ndarray, np.ndarray], b: tuple[np.ndarray, np.ndarray]
            ) -> tuple[np.ndarray, np.ndarray]:
        return a[0] - b[0], a[1] - b[1]

    with np.errstate(invalid="ignore", divide="ignore"):
        n2 = dot(x[0], x[0])
        N = (np.sqrt(n2[0]), n2[1] / (2 * np.sqrt(n2[0])))
        Ni = inv(N)
        U = sc(x[0], Ni)
        Nd = mul(dot(x[0], x[1]), Ni)
        Ud = sc(sub(x[1], sc(U, Nd)), Ni)
        d11 = dot(x[1], x[1])
        d02 = dot(x[0], x[2])
        Ndd = mul(sub((d11[0] + d02[0], d11[1] + d02[1]), mul(Nd, Nd)), Ni)
        two_ud_nd = sc(Ud, (2 * Nd[0], 2 * Nd[1]))
        Udd = sc(sub(sub(x[2], two_ud_nd), sc(U, Ndd)), Ni)
        cr = _cross_dual(Ud[0], Ud[1], Udd[0], Udd[1])
        trip = dot(U, cr)
        m2 = dot(Ud, Ud)
        m = (np.sqrt(m2[0]), m2[1] / (2 * np.sqrt(m2[0])))
        m3 = mul(mul(m, m), m)
        k = mul(trip, inv(m3))
    return DualNumber._new(np.asarray(k[0]), np.asarray(k[1]))


# ------------------------------------------------------------------ helpers
def _cross_c(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a × b component-first: (3, ...)."""
    return np.stack([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])


def _amax(a: np.ndarray) -> float:
    return float(np.max(np.abs(a), initial=0.0))


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.asarray(a).view()
    a.setflags(write=False)
    return a


def _phi_from(phis: dict[int, tuple[np.ndarray, np.ndarray]], m: int,
              like: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    if m == 0:
        eye = np.broadcast_to(np.eye(3, dtype=like.dtype), like.shape)
        return eye, np.zeros_like(eye)
    return phis[m]


def _leibniz(a: Sequence[DualTensor], b: Sequence[DualTensor],
             n: int) -> tuple[list[DualTensor], list[float]]:
    """(A B)⁽ᵏ⁾ = Σⱼ C(k, j) A⁽ʲ⁾ B⁽ᵏ⁻ʲ⁾, k = 1 … n, and the largest term of each (a scale)."""
    out: list[DualTensor] = []
    hints: list[float] = []
    for k in range(1, n + 1):
        terms = [comb(k, j) * (a[j] @ b[k - j]) for j in range(k + 1)]
        total = terms[0]
        for t in terms[1:]:
            total = total + t
        out.append(total)
        hints.append(max(max(_amax(t.real), _amax(t.dual)) for t in terms))
    return out, hints
