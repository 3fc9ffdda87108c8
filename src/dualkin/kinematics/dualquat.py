"""Dual quaternions q = q_r + ε q_d with their own algebra (batched, immutable).

Each part is a quaternion (w, x, y, z), scalar first, as in
:meth:`Displacement.from_dual_quaternion`'s default: a displacement x ↦ Q x + ρ
is the unit dual quaternion q_r + ε ½ (0, ρ) q_r, and its screw (axis û, dual
angle θ̂) is q = cos(θ̂/2) + û sin(θ̂/2) = exp(ψ/2) with ψ = log R.  Composition
of displacements is the product, the inverse of a unit dual quaternion its
quaternion conjugate; q and −q are the same displacement.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from .. import _dseries as DS
from .. import _kernels as K
from .._base import DualArray, as_float_array, result_dtype
from .._validate import raise_at_worst
from ..algebra.number import DualNumber, _scalar_operand, scale
from ..errors import ZeroDivisorError, format_indices
from ._checks import _refuse_infinite, _tol_for
from .displacement import Displacement
from .screw import Screw

__all__ = ["DualQuaternion"]

_CONJ = np.array([1.0, -1.0, -1.0, -1.0])


def _qmul(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Hamilton product of (w, x, y, z) quaternions, component by component (a hot path)."""
    pw, px, py, pz = p[..., 0], p[..., 1], p[..., 2], p[..., 3]
    qw, qx, qy, qz = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    out = np.empty(np.broadcast_shapes(p.shape, q.shape), dtype=np.result_type(p, q))
    out[..., 0] = pw * qw - px * qx - py * qy - pz * qz
    out[..., 1] = pw * qx + px * qw + py * qz - pz * qy
    out[..., 2] = pw * qy - px * qz + py * qw + pz * qx
    out[..., 3] = pw * qz + px * qy - py * qx + pz * qw
    return out


class DualQuaternion(DualArray):
    """Batched dual quaternions ``real + ε dual``, each part of shape (..., 4), (w, x, y, z).

    Operations: ``p * q`` (product; ``p * q`` as displacements is p after q,
    like ``A @ B``), ``p + q``, ``p - q``, ``-q``, ``c * q`` and ``q * c`` for a
    real array or :class:`DualNumber` ``c`` of batch shape, ``q / c``,
    :meth:`conjugate` (q_r* + ε q_d*), :meth:`dual_conjugate` (q_r − ε q_d),
    :meth:`norm` (a DualNumber), :meth:`inv`, :meth:`normalized`, ``q ** t``
    (the screw power), :meth:`sqrt`, :meth:`exp`, :meth:`log`,
    :meth:`apply`, :meth:`blend`, and the conversions :meth:`from_displacement`,
    :meth:`as_displacement`, :meth:`from_screw`, :meth:`from_array`,
    :meth:`as_array`.

    Parameters
    ----------
    real : array_like, shape (..., 4)
        The real (rotation) quaternion (w, x, y, z).
    dual : array_like, shape (..., 4), optional
        The dual quaternion (w, x, y, z); default 0.

    Examples
    --------
    >>> import dualkin as dk
    >>> c = np.sqrt(0.5)
    >>> turn = dk.DualQuaternion([c, 0.0, 0.0, c])              # 90° about z
    >>> shift = dk.DualQuaternion([1.0, 0, 0, 0], [0.0, 0.5, 0.0, 0.0])  # 1 along x
    >>> (shift * turn).apply([1.0, 0.0, 0.0])                   # turn, then shift
    array([1., 1., 0.])
    >>> (shift * turn).as_displacement().allclose(shift.as_displacement() @ turn.as_displacement())
    True
    >>> (turn ** 2).apply([1.0, 0.0, 0.0]).round(12) + 0.0      # 180°
    array([-1.,  0.,  0.])
    """

    __slots__ = ()
    _core_shape = (4,)
    _kind = "dual quaternion"

    # -------------------------------------------------------- constructors
    @classmethod
    def identity(cls, shape: int | tuple[int, ...] = (), dtype: Any = np.float64
                 ) -> DualQuaternion:
        """The identity 1 + ε 0, batch shape ``shape``.

        Examples
        --------
        >>> DualQuaternion.identity()
        DualQuaternion(real=[1., 0., 0., 0.], dual=[0., 0., 0., 0.])
        """
        shape = (shape,) if isinstance(shape, int) else tuple(shape)
        r = np.zeros(shape + (4,), dtype=dtype)
        r[..., 0] = 1.0
        return cls._new(r, np.zeros_like(r))

    @classmethod
    def from_array(cls, dq: Any, *, scalar_first: bool = True) -> DualQuaternion:
        """From 8-vectors (q_r, q_d), shape (..., 8), each (w, x, y, z) (or (x, y, z, w)).

        No normalisation or check (any dual quaternion is allowed).

        Examples
        --------
        >>> DualQuaternion.from_array([1.0, 0, 0, 0, 0, 0.5, 0, 0]).dual
        array([0. , 0.5, 0. , 0. ])
        """
        a = as_float_array(dq)
        if a.ndim < 1 or a.shape[-1] != 8:
            raise ValueError(f"from_array: expected shape (..., 8), got {a.shape}")
        r, d = np.array(a[..., :4]), np.array(a[..., 4:])
        if not scalar_first:
            r, d = np.roll(r, 1, axis=-1), np.roll(d, 1, axis=-1)
        return cls._new(r, d)

    @classmethod
    def from_displacement(cls, R: Displacement) -> DualQuaternion:
        """The unit dual quaternion of a displacement, with w_r ≥ 0.

        q_r is the rotation's quaternion and q_d = ½ (0, ρ) q_r
        (:meth:`Displacement.as_dual_quaternion`).

        Examples
        --------
        >>> R = Displacement.from_rotation_translation(np.eye(3), [2.0, 0.0, 0.0])
        >>> DualQuaternion.from_displacement(R)
        DualQuaternion(real=[1., 0., 0., 0.], dual=[0., 1., 0., 0.])
        """
        if not isinstance(R, Displacement):
            raise TypeError(f"from_displacement: expected a Displacement, got {type(R).__name__}")
        a = R.as_dual_quaternion()
        return cls._new(a[..., :4], a[..., 4:])

    @classmethod
    def from_screw(cls, screw: Screw) -> DualQuaternion:
        """cos(θ̂/2) + û sin(θ̂/2) = exp(ψ/2) for a :class:`Screw` (axis û, dual angle θ̂).

        Any angle is accepted (an angle of 2π gives −1); the identity screw
        (NaN axis) gives the identity.

        Examples
        --------
        >>> s = Screw.from_point_direction([0.0, 0.0, 0.0], [0.0, 0.0, 1.0], np.pi, 2.0)
        >>> q = DualQuaternion.from_screw(s)  # half-turn about z, slide 2
        >>> np.round(q.real, 12) + 0.0, np.round(q.dual, 12) + 0.0
        (array([0., 0., 0., 1.]), array([-1.,  0.,  0.,  0.]))
        """
        if not isinstance(screw, Screw):
            raise TypeError(f"from_screw: expected a Screw, got {type(screw).__name__}")
        psi = screw.as_dual_vector()
        z = np.zeros_like(psi.real[..., :1])
        half = cls._new(np.concatenate([z, 0.5 * psi.real], axis=-1),
                        np.concatenate([z, 0.5 * psi.dual], axis=-1))
        return half.exp()

    # ------------------------------------------------------------- exports
    def as_array(self, *, scalar_first: bool = True) -> np.ndarray:
        """The 8-vectors (q_r, q_d), shape (..., 8) (pytransform3d's layout by default).

        Examples
        --------
        >>> DualQuaternion.identity().as_array()
        array([1., 0., 0., 0., 0., 0., 0., 0.])
        """
        r, d = self._real, self._dual
        if not scalar_first:
            r, d = np.roll(r, -1, axis=-1), np.roll(d, -1, axis=-1)
        return np.concatenate([r, d], axis=-1)

    def as_displacement(self, *, tol: float | None = None) -> Displacement:
        """The displacement of a unit dual quaternion (q and −q give the same one).

        Raises
        ------
        NotOrthogonalError
            If ‖q_r‖ differs from 1 or q_r·q_d from 0 by more than ``tol``
            (default :data:`DEFAULT_TOL`); use :meth:`normalized` first.

        Examples
        --------
        >>> q = DualQuaternion([0.0, 0.0, 0.0, 1.0], [-1.0, 0.0, 0.0, 0.0])
        >>> np.round(q.as_displacement().apply([1.0, 0.0, 0.0]), 12) + 0.0
        array([-1.,  0.,  2.])
        """
        return Displacement.from_dual_quaternion(self.as_array(), tol=tol)

    # -------------------------------------------------------------- algebra
    def __mul__(self, other: Any) -> DualQuaternion:
        """``p * q``: the dual quaternion product (or a scaling by a real or dual number)."""
        if isinstance(other, DualQuaternion):
            return DualQuaternion._new(
                _qmul(self._real, other.real),
                _qmul(self._real, other.dual) + _qmul(self._dual, other.real),
            )
        return scale(self, other)

    def __rmul__(self, other: Any) -> DualQuaternion:
        return scale(self, other)

    def __truediv__(self, other: Any) -> DualQuaternion:
        """``q / c`` for a real or dual number c of batch shape (ZeroDivisorError at 0)."""
        c = _scalar_operand(self._real[..., 0], other)
        if c is None:
            return NotImplemented
        return scale(self, c.inv())

    def conjugate(self) -> DualQuaternion:
        """The quaternion conjugate of both parts, q_r* + ε q_d* (pytransform3d's ``dq_q_conj``).

        For a unit dual quaternion it is the inverse.

        Examples
        --------
        >>> DualQuaternion([1.0, 2.0, 3.0, 4.0], [5.0, 6.0, 7.0, 8.0]).conjugate()
        DualQuaternion(real=[ 1., -2., -3., -4.], dual=[ 5., -6., -7., -8.])
        """
        c = _CONJ.astype(self.dtype)
        return DualQuaternion._new(self._real * c, self._dual * c)

    def dual_conjugate(self) -> DualQuaternion:
        """The dual conjugate q_r − ε q_d (ε → −ε).

        Examples
        --------
        >>> DualQuaternion([1.0, 2.0, 3.0, 4.0], [5.0, 6.0, 7.0, 8.0]).dual_conjugate().dual
        array([-5., -6., -7., -8.])
        """
        return DualQuaternion._new(self._real, -self._dual)

    def norm(self) -> DualNumber:
        """The dual-number norm ‖q‖ = √(q q*) = ‖q_r‖ + ε (q_r·q_d)/‖q_r‖, shape (...).

        It is 1 exactly for unit dual quaternions (‖q_r‖ = 1, q_r ⟂ q_d); a
        pure dual q_r = 0 has norm 0 (a zero divisor).

        Examples
        --------
        >>> DualQuaternion([0.0, 0.0, 3.0, 4.0], [1.0, 0.0, 0.5, 0.0]).norm()
        DualNumber(real=5., dual=0.3)
        """
        nr = np.sqrt(K.dot4(self._real, self._real))
        rd = K.dot4(self._real, self._dual)
        with np.errstate(invalid="ignore", divide="ignore"):
            nd = np.where(rd == 0, 0.0, rd / nr).astype(nr.dtype)
        return DualNumber._new(nr, nd)

    def _check_invertible(self, what: str) -> None:
        zd = ~(K.dot4(self._real, self._real) > 0) & ~np.isnan(self._real).any(axis=-1)
        if np.any(zd):
            raise ZeroDivisorError(
                f"cannot {what} a dual quaternion with zero real part {format_indices(zd)}"
            )

    def inv(self) -> DualQuaternion:
        """The inverse q* / (q q*) (for a unit dual quaternion, the conjugate).

        Raises
        ------
        ZeroDivisorError
            Where q_r = 0.

        Examples
        --------
        >>> q = DualQuaternion([1.0, 2.0, 0.0, 0.0], [0.0, 1.0, 3.0, 0.0])
        >>> (q * q.inv()).allclose(DualQuaternion.identity())
        True
        """
        self._check_invertible("invert")
        n2 = K.dot4(self._real, self._real)
        n2d = 2.0 * K.dot4(self._real, self._dual)
        return self.conjugate() / DualNumber._new(n2, n2d)

    def normalized(self) -> DualQuaternion:
        """q / ‖q‖ with the dual-number norm: a unit dual quaternion (q_r·q_d = 0).

        Raises
        ------
        ZeroDivisorError
            Where q_r = 0.

        Examples
        --------
        >>> q = DualQuaternion([2.0, 0.0, 0.0, 0.0], [0.2, 1.0, 0.0, 0.0]).normalized()
        >>> q
        DualQuaternion(real=[1., 0., 0., 0.], dual=[0. , 0.5, 0. , 0. ])
        >>> q.norm()
        DualNumber(real=1., dual=0.)
        """
        self._check_invertible("normalise")
        return self / self.norm()

    # ------------------------------------------------- exponential and log
    def exp(self) -> DualQuaternion:
        """The exponential e^s (cos‖v̂‖ + v̂ sinc‖v̂‖) of q = s + v̂ (dual scalar and vector parts).

        For a pure q = (0, ψ/2) it is the unit dual quaternion of exp(ψ); the
        factors are evaluated at the dual angle ‖v̂‖ with their series (no
        singularity at ‖Re v̂‖ = 0).

        Examples
        --------
        >>> import dualkin as dk
        >>> half = DualQuaternion([0.0, 0.0, 0.0, np.pi / 4], [0.0, 0.0, 0.0, 0.5])
        >>> q = half.exp()  # ψ = (π/2 about z) + ε (1 along z)
        >>> q.as_displacement().allclose(
        ...     Displacement.exp(dk.DualVector([0, 0, np.pi / 2], [0, 0, 1.0])))
        True
        """
        vr, vd = self._real[..., 1:], self._dual[..., 1:]
        a = K.norm(vr)
        vv = K.dot(vr, vd)
        c, f = np.cos(a), K.sinc(a)
        cd, fd = -vv * f, vv * DS.sinc_d1(a)
        real = np.concatenate([c[..., None], f[..., None] * vr], axis=-1)
        dual = np.concatenate([cd[..., None], f[..., None] * vd + fd[..., None] * vr], axis=-1)
        e = np.exp(self._real[..., :1])
        sd = self._dual[..., :1]
        return DualQuaternion._new(e * real, e * (dual + sd * real))

    def log(self) -> DualQuaternion:
        """The principal logarithm: (log‖q‖, v̂ φ̂/sin φ̂) with φ̂ = atan2(‖v̂‖, ŵ) ∈ [0, π].

        For a unit dual quaternion it is the pure (0, ψ/2), ψ = θ̂ û the screw
        vector (ψ = log of the displacement when w_r ≥ 0; for w_r < 0 the half
        angle is above π/2, the rotation the long way round).  ``q.log().exp()``
        gives back q.  Undefined (NaN) at q_r = −‖q_r‖ (a full turn: every axis
        is a logarithm).

        Raises
        ------
        ZeroDivisorError
            Where q_r = 0.

        Examples
        --------
        >>> import dualkin as dk
        >>> R = Displacement.exp(dk.DualVector([0.0, 0.0, 1.0], [0.0, 2.0, 0.5]))
        >>> L = DualQuaternion.from_displacement(R).log()  # ψ/2
        >>> bool(np.allclose(L.real, [0, 0, 0, 0.5])), bool(np.allclose(L.dual, [0, 0, 1, 0.25]))
        (True, True)
        """
        self._check_invertible("take the logarithm of")
        n = self.norm()
        u = self / n
        wr, wd = u.real[..., 0], u.dual[..., 0]
        vr, vd = u.real[..., 1:], u.dual[..., 1:]
        s = K.norm(vr)
        phi = np.arctan2(s, wr)
        f = DS.arc_ratio(phi)
        fd = wd * DS.arc_ratio_dcos(phi)
        lr, ld = f[..., None] * vr, f[..., None] * vd + fd[..., None] * vr
        full_turn = (s == 0) & (wr < 0)
        if np.any(full_turn):
            lr = np.where(full_turn[..., None], np.nan, lr)
            ld = np.where(full_turn[..., None], np.nan, ld)
        with np.errstate(divide="ignore"):
            lnr = np.log(n.real)
        lnd = n.dual / n.real
        return DualQuaternion._new(np.concatenate([lnr[..., None], lr], axis=-1),
                                   np.concatenate([lnd[..., None], ld], axis=-1))

    def __pow__(self, t: Any) -> DualQuaternion:
        """``q ** t``: the screw power, the displacement a fraction t along q's screw.

        q^t = ‖q‖^t exp(t log(±q/‖q‖)) with the sign that makes w_r ≥ 0: the
        power of the displacement q represents, along its shortest screw
        (angle ≤ π), so that q and −q have the same powers (pytransform3d's
        ``dual_quaternion_power``).  For w_r ≥ 0 it is exp(t log q).  ``t``
        is a real array broadcast against the batch shape.

        Examples
        --------
        >>> import dualkin as dk
        >>> R = Displacement.exp(dk.DualVector([0.0, 0.0, np.pi / 2], [0.0, 0.0, 2.0]))
        >>> q = DualQuaternion.from_displacement(R)
        >>> (q ** 0.5).as_displacement().allclose(R.power(0.5))
        True
        >>> ((-q) ** 0.5).allclose(q ** 0.5)
        True
        """
        if isinstance(t, DualArray):
            return NotImplemented
        tt = as_float_array(t, result_dtype(self._real, t))
        self._check_invertible("raise to a power")
        n = self.norm()
        u = self / n
        flip = u.real[..., 0] < 0
        if np.any(flip):
            u = u * np.where(flip, -1.0, 1.0).astype(self.dtype)
        p = (u.log() * tt).exp()
        return p * (n ** tt)

    def sqrt(self) -> DualQuaternion:
        """The square root q ** 0.5: half the screw (w_r ≥ 0; (q.sqrt())² = ±q).

        Examples
        --------
        >>> q = DualQuaternion.from_displacement(Displacement.random(3))
        >>> (q.sqrt() * q.sqrt()).allclose(q)
        True
        """
        return self ** 0.5

    # ---------------------------------------------------------- geometry
    def apply(self, points: Any, *, tol: float | None = None) -> np.ndarray:
        """Move points by the displacement of a unit dual quaternion: q (1 + ε p) q̄ (ε p part).

        Equals ``self.as_displacement().apply(points)`` and pytransform3d's
        ``dq_prod_vector``; points (..., 3) broadcast with the batch shape.

        Raises
        ------
        NotOrthogonalError
            If q is not a unit dual quaternion within ``tol``.

        Examples
        --------
        >>> c = np.sqrt(0.5)
        >>> q = DualQuaternion([c, 0.0, 0.0, c], [0.0, 0.0, 0.0, 0.0])
        >>> np.round(q.apply([[1.0, 0, 0], [0, 0, 1.0]]), 12) + 0.0
        array([[0., 1., 0.],
               [0., 0., 1.]])
        """
        self._check_unit(tol, "apply")
        p = as_float_array(points, result_dtype(self._real, points))
        if p.ndim < 1 or p.shape[-1] != 3:
            raise ValueError(f"apply: points must have shape (..., 3), got {p.shape}")
        try:
            np.broadcast_shapes(p.shape[:-1], self.shape)
        except ValueError:
            raise ValueError(
                f"apply: points of batch shape {p.shape[:-1]} do not broadcast with dual "
                f"quaternions of batch shape {self.shape}"
            ) from None
        w, v = self._real[..., :1], self._real[..., 1:]
        wv = K.cross(v, p)
        rotated = p + 2.0 * (w * wv + K.cross(v, wv))
        conj = self._real * _CONJ.astype(self.dtype)
        t = 2.0 * _qmul(self._dual, conj)[..., 1:]
        return rotated + t

    def _check_unit(self, tol: float | None, where: str) -> None:
        t = _tol_for(self.dtype, tol, where)
        _refuse_infinite(where, (self._real, 1), (self._dual, 1))
        with np.errstate(over="ignore", invalid="ignore"):  # huge entries: refused below
            nr = np.sqrt(K.dot4(self._real, self._real))
            dot = K.dot4(self._real, self._dual)
            dev = np.fmax(np.abs(nr - 1.0),
                          np.abs(dot) / (1.0 + np.sqrt(K.dot4(self._dual, self._dual))))
            bad = dev > t
        raise_at_worst(bad, dev, lambda w, at: (
            f"{where}: not a unit dual quaternion {at}; worst at index {w}: "
            f"|q_r| = {float(nr[w]):.6g}, q_r·q_d = {float(dot[w]):.3g} (tol {t:g}); "
            "use normalized()"))

    @classmethod
    def blend(cls, dqs: DualQuaternion | Sequence[DualQuaternion],
              weights: Any = None) -> DualQuaternion:
        """Dual-quaternion linear blending (Kavan et al. 2008): Σ wᵢ qᵢ normalised by its dual norm.

        Parameters
        ----------
        dqs : DualQuaternion of batch shape (..., n), or a sequence of n DualQuaternion
            The dual quaternions to blend, along the last batch axis (a sequence
            is stacked there).  Usually unit (e.g. bone transforms).
        weights : array_like, shape (..., n), optional
            Blending weights (default equal), broadcast against ``dqs``; they
            need not sum to 1 (the normalisation removes the scale).

        Returns
        -------
        DualQuaternion, batch shape broadcast(dqs.shape[:-1], weights.shape[:-1])
            The unit dual quaternion (Σ wᵢ sᵢ qᵢ)/‖Σ wᵢ sᵢ qᵢ‖, with the dual-number
            norm ‖·‖ (so the result is exactly unit: q_r·q_d = 0).  Antipodal
            signs are aligned first: sᵢ = ±1 makes q_r,ᵢ · q_r,k ≥ 0 for the
            pivot k of largest weight.  For two unit dual quaternions and
            weights (½, ½) it is exactly their ScLERP midpoint
            p (p* q)^½, because 1 + exp(x) = 2 cos(‖x‖/2) exp(x/2) for a pure x.

        Raises
        ------
        ZeroDivisorError
            If the blended real part is 0 (weights that cancel).
        ValueError
            For weights of the wrong shape or non-finite.

        Examples
        --------
        >>> import dualkin as dk
        >>> a = dk.Displacement.identity()
        >>> b = dk.Displacement.exp(dk.DualVector([0.0, 0.0, 1.0], [0.0, 0.0, 2.0]))
        >>> qa, qb = DualQuaternion.from_displacement(a), DualQuaternion.from_displacement(b)
        >>> mid = DualQuaternion.blend([qa, -qb], [0.5, 0.5])  # −qb: the same pose
        >>> mid.as_displacement().allclose(dk.kinematics.sclerp(a, b, 0.5))
        True
        """
        if isinstance(dqs, DualQuaternion):
            q = dqs
        else:
            items = list(dqs)
            if not items or not all(isinstance(x, DualQuaternion) for x in items):
                raise TypeError("blend: dqs must be a DualQuaternion or a sequence of them")
            q = cls._new(np.stack(np.broadcast_arrays(*[x.real for x in items]), axis=-2),
                         np.stack(np.broadcast_arrays(*[x.dual for x in items]), axis=-2))
        if q.ndim < 1:
            raise ValueError("blend: dqs needs a batch axis to blend along (shape (..., n))")
        n = q.shape[-1]
        w = (np.ones(n) if weights is None
             else as_float_array(weights, result_dtype(q.real, weights)))
        if w.ndim < 1 or w.shape[-1] not in (1, n):
            raise ValueError(f"blend: weights must have shape (..., {n}), got {w.shape}")
        if not np.all(np.isfinite(w)):
            raise ValueError("blend: weights must be finite")
        shape = np.broadcast_shapes(q.shape, w.shape)
        w = np.broadcast_to(w, shape).astype(q.dtype)
        qr = np.broadcast_to(q.real, shape + (4,))
        qd = np.broadcast_to(q.dual, shape + (4,))
        pivot = np.take_along_axis(qr, np.argmax(w, axis=-1)[..., None, None], axis=-2)
        s = np.where(K.dot4(qr, pivot) < 0, -1.0, 1.0).astype(q.dtype) * w
        blended = cls._new(np.einsum("...n,...nk->...k", s, qr),
                           np.einsum("...n,...nk->...k", s, qd))
        try:
            return blended.normalized()
        except ZeroDivisorError:
            raise ZeroDivisorError(
                "blend: the blended real part is zero (the weights cancel)"
            ) from None
