"""Rigid displacements as proper orthogonal dual tensors R = Q + ε ρ̃ Q.

Seed section 4, Theorems 4–6, eq. 21–30.  A displacement x ↦ Q x + ρ is the
dual tensor with real part Q ∈ SO(3) and dual part ρ̃ Q; it maps lines to
their images, composes by ``@``, and has a logarithm ψ = α u (the screw axis
u with dual angle α = α + ε d).  ``exp`` is the dual Rodrigues formula.

Internally a :class:`Displacement` keeps Q and ρ; its dual part ρ̃ Q is made
on first use.  It is usable wherever a :class:`~dualkin.DualTensor` is.
"""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np

from .. import _kernels as K
from .. import _se3, _so3
from .._base import as_float_array, batch_key, result_dtype
from .._validate import check_core_shape, raise_at_worst, worst_index
from ..algebra.tensor import DualTensor
from ..algebra.vector import DualVector
from ..errors import NotOrthogonalError, format_indices
from ._checks import (
    DEFAULT_TOL,
    _check_rotation,
    _max_ignoring_nan,
    _projected,
    _refuse_infinite,
    _tol_for,
)
from ._conversions import DisplacementConversions
from .screw import Screw

__all__ = ["DEFAULT_TOL", "Displacement", "sclerp"]



class Displacement(DisplacementConversions, DualTensor):
    """Batched rigid displacements x ↦ Q x + ρ as dual tensors R = Q + ε ρ̃ Q.

    Build one with a ``from_*`` constructor, :meth:`exp`, :meth:`identity` or
    :meth:`random`; the plain constructor ``Displacement(real, dual)`` checks
    its input like :meth:`from_tensor`.

    ``A @ B`` composes (first B, then A), ``R @ line`` moves a line or a twist
    (a :class:`DualVector`), ``R.apply(points)`` moves points.

    Examples
    --------
    >>> import numpy as np
    >>> T = np.array([[0., -1., 0., 1.],
    ...               [1.,  0., 0., 0.],
    ...               [0.,  0., 1., 2.],
    ...               [0.,  0., 0., 1.]])
    >>> R = Displacement.from_matrix(T)
    >>> s = R.screw()
    >>> float(np.degrees(s.angle)), float(s.slide)
    (90.0, 2.0)
    >>> s.direction, s.point
    (array([0., 0., 1.]), array([0.5, 0.5, 0. ]))
    >>> R.apply([1.0, 0.0, 0.0])
    array([1., 1., 2.])
    """

    __slots__ = ("_dual_cache", "_rho")

    _dual_cache: np.ndarray | None
    _rho: np.ndarray
    #: Sums, differences, negation and scaling of displacements are plain dual tensors.
    _algebra_type = DualTensor

    def __init__(self, real: Any, dual: Any = 0.0, *, tol: float | None = None) -> None:
        R = Displacement.from_tensor(DualTensor(real, dual), tol=tol)
        for name in ("_real", "_dual_cache", "_rho"):
            object.__setattr__(self, name, object.__getattribute__(R, name))

    # ----------------------------------------------------------- internals
    @classmethod
    def _new(cls, Q: np.ndarray, rho: np.ndarray,
             *, copy: bool = False) -> Displacement:
        """The one private constructor: from float arrays Q (..., 3, 3) and ρ (..., 3), unchecked.

        Batch shapes broadcast (or a ValueError naming both), dtypes are unified
        (float32 only if both are).  ``copy=True`` for arrays the caller may still
        hold (the result must never alias mutable user data); internal results
        are wrapped as read-only views without a copy.
        """
        if Q.shape[:-2] != rho.shape[:-1]:
            try:
                shape = np.broadcast_shapes(Q.shape[:-2], rho.shape[:-1])
            except ValueError:
                raise ValueError(
                    f"rotation batch shape {Q.shape[:-2]} and translation batch shape "
                    f"{rho.shape[:-1]} do not broadcast"
                ) from None
            Q = np.broadcast_to(Q, shape + (3, 3))
            rho = np.broadcast_to(rho, shape + (3,))
        if Q.dtype != rho.dtype:
            dt = result_dtype(Q, rho)
            Q, rho = Q.astype(dt), rho.astype(dt)
        if copy:
            Q, rho = np.array(Q), np.array(rho)
        else:
            Q, rho = Q.view(), rho.view()
        Q.setflags(write=False)
        rho.setflags(write=False)
        obj = object.__new__(cls)
        object.__setattr__(obj, "_real", Q)
        object.__setattr__(obj, "_rho", rho)
        object.__setattr__(obj, "_dual_cache", None)
        return obj

    @classmethod
    def _wrap(cls, Q: np.ndarray, rho: np.ndarray, readonly: bool = False) -> Displacement:
        """The fast internal constructor: Q (..., 3, 3) and ρ (..., 3) of one batch shape and
        float dtype, fresh results of the kernels (not reachable by the caller), valid by
        construction — wrapped read-only as they are, with no check, view or copy
        (``readonly``: the caller made them read-only already)."""
        if not readonly:
            Q.setflags(write=False)  # (cheaper than assigning flags.writeable)
            rho.setflags(write=False)
        obj = object.__new__(cls)
        _set = object.__setattr__
        _set(obj, "_real", Q)
        _set(obj, "_rho", rho)
        _set(obj, "_dual_cache", None)
        return obj

    @property
    def _dual(self) -> np.ndarray:  # type: ignore[override]
        d = self._dual_cache
        if d is None:
            d = K.matmul(K.skew(self.translation), self._real)
            d.setflags(write=False)
            object.__setattr__(self, "_dual_cache", d)
        return d

    def __reduce__(self) -> tuple[Any, ...]:
        return (Displacement._new, (np.array(self._real), np.array(self.translation)))

    def astype(self, dtype: Any) -> Displacement:
        """Convert Q and ρ to ``float32`` or ``float64``; still a Displacement.

        Examples
        --------
        >>> R = Displacement.random(0, 3).astype(np.float32)
        >>> type(R).__name__, R.rotation.dtype, R.translation.dtype
        ('Displacement', dtype('float32'), dtype('float32'))
        """
        dt = np.dtype(dtype)
        if dt not in (np.float32, np.float64):
            raise TypeError(f"dual objects are float32 or float64, not {dt}")
        return Displacement._new(self._real.astype(dt), self._rho.astype(dt))

    # ------------------------------------------------------------- access
    @property
    def rotation(self) -> np.ndarray:
        """Q = Re R, the rotation matrix, shape (..., 3, 3)."""
        return self._real

    @property
    def translation(self) -> np.ndarray:
        """ρ, with ρ̃ = Du(R) Qᵀ, shape (..., 3)."""
        return self._rho

    def __getitem__(self, key: Any) -> Displacement:
        k = batch_key(key, self.shape, "Displacement", 0)
        return Displacement._new(
            self._real[k + (slice(None), slice(None))], self.translation[k + (slice(None),)]
        )

    def reshape(self, *shape: Any) -> Displacement:
        """Reshape the batch axes (numpy semantics, ``-1`` allowed); still a Displacement.

        Examples
        --------
        >>> R = Displacement.random(0, 6)
        >>> R.reshape(2, 3).shape, R.reshape((3, -1)).shape, type(R.reshape(6)).__name__
        ((2, 3), (3, 2), 'Displacement')
        >>> R.reshape(2, 3)[1, 0] == R[3]
        True
        """
        if len(shape) == 1 and isinstance(shape[0], (tuple, list)):
            shape = tuple(shape[0])
        return Displacement._new(
            self._real.reshape(tuple(shape) + (3, 3)), self.translation.reshape(tuple(shape) + (3,))
        )

    def broadcast_to(self, shape: int | tuple[int, ...]) -> Displacement:
        """Broadcast the batch axes to ``shape`` (a tuple); still a Displacement.

        Examples
        --------
        >>> R = Displacement.from_rotation_translation(np.eye(3), [1.0, 2.0, 3.0])
        >>> Rb = R.broadcast_to((4,))
        >>> Rb.shape, Rb.translation[3]
        ((4,), array([1., 2., 3.]))
        """
        shape = (shape,) if isinstance(shape, (int, np.integer)) else tuple(shape)
        return Displacement._new(
            np.broadcast_to(self._real, tuple(shape) + (3, 3)),
            np.broadcast_to(self.translation, tuple(shape) + (3,)),
        )

    # -------------------------------------------------------- constructors
    @classmethod
    def identity(cls, shape: int | tuple[int, ...] = (), dtype: Any = np.float64) -> Displacement:
        """The identity displacement, batch shape ``shape``.

        Examples
        --------
        >>> Displacement.identity().as_matrix()
        array([[1., 0., 0., 0.],
               [0., 1., 0., 0.],
               [0., 0., 1., 0.],
               [0., 0., 0., 1.]])
        >>> Displacement.identity((2, 3)).shape
        (2, 3)
        """
        shape = (shape,) if isinstance(shape, int) else tuple(shape)
        Q = np.broadcast_to(np.eye(3, dtype=dtype), shape + (3, 3))
        return cls._new(Q, np.zeros(shape + (3,), dtype=dtype))

    @classmethod
    def random(cls, rng: Any = None, shape: int | tuple[int, ...] = (), *,
               translation_scale: float = 1.0) -> Displacement:
        """Random displacements: uniform rotations, normal translations.

        Parameters
        ----------
        rng : numpy Generator, int seed or None
        shape : batch shape
        translation_scale : standard deviation of each translation component.

        Examples
        --------
        >>> R = Displacement.random(0, 5, translation_scale=0.1)
        >>> R.shape, R.translation.shape
        ((5,), (5, 3))
        >>> bool(np.allclose(np.linalg.det(R.rotation), 1.0))
        True
        >>> Displacement.random(42) == Displacement.random(42)  # a seed makes it reproducible
        True
        """
        rng = np.random.default_rng(rng)
        shape = (shape,) if isinstance(shape, int) else tuple(shape)
        q = rng.standard_normal(shape + (4,))
        q /= np.sqrt(K.dot4(q, q))[..., None]
        return cls._new(
            _so3.matrix_from_quat(q), translation_scale * rng.standard_normal(shape + (3,))
        )

    @classmethod
    def from_rotation_translation(cls, rotation: Any, translation: Any, *,
                                  tol: float | None = None) -> Displacement:
        """From Q, shape (..., 3, 3), and ρ, shape (..., 3): x ↦ Q x + ρ.

        NaN entries stay per element, as in :meth:`from_matrix`; a Q off orthogonal
        by more than rounding but within ``tol`` is projected to the nearest
        rotation, as there.

        Raises
        ------
        NotOrthogonalError
            If Q is not in SO(3) within ``tol`` (default :data:`DEFAULT_TOL`), or
            an entry is infinite.
        ValueError
            Shapes, or a ``tol`` that is not a finite number > 0.

        Examples
        --------
        >>> Q = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])  # 90° about z
        >>> R = Displacement.from_rotation_translation(Q, [1.0, 2.0, 3.0])
        >>> R.apply([1.0, 0.0, 0.0])
        array([1., 3., 3.])
        >>> Displacement.from_rotation_translation(Q, [[0.0, 0.0, 0.0], [0.0, 0.0, 1.0]]).shape
        (2,)
        """
        dt = result_dtype(rotation, translation)
        Q = as_float_array(rotation, dt)
        rho = as_float_array(translation, dt)
        check_core_shape(rho, (3,), "translation")
        where = "from_rotation_translation"
        t = _tol_for(dt, tol, where)
        if Q.ndim >= 2:
            _refuse_infinite(where, (Q, 2), (rho, 1))
        dev = _check_rotation(Q, t, where)
        return cls._new(_projected(Q, dev), rho, copy=True)

    @classmethod
    def from_matrix(cls, matrix: Any, *, tol: float | None = None,
                    project: bool = False) -> Displacement:
        """From 4×4 homogeneous matrices ``[[Q, ρ], [0, 1]]``, shape (..., 4, 4).

        NaN stays per element: a NaN entry is a missing value, never an error,
        and makes what depends on it NaN (the pose's rotation, or only its
        translation); the entries of QᵀQ, QQᵀ, det Q and the bottom row that do
        not involve a NaN are still checked: a NaN hides no other entry.

        Parameters
        ----------
        matrix : array_like, shape (..., 4, 4)
        tol : float, optional
            Tolerance of the checks (default :data:`DEFAULT_TOL`).
        project : bool, default False
            False: the 3×3 block must be a rotation within ``tol``.  A block
            off orthogonal by more than rounding (max|QᵀQ − I| above 64 ulps) but
            within ``tol`` is replaced by the nearest rotation (its polar factor,
            as scipy's ``RigidTransform.from_matrix`` does), so that
            ``R @ R.inv()`` is the identity to rounding; blocks orthogonal to
            rounding are used as given, bit for bit.  True: the 3×3 block is
            replaced by the proper rotation nearest to it in the Frobenius
            norm, whatever its deviation (the polar factor by SVD, with the
            determinant fixed to +1: any reflection is moved to the smallest
            singular direction), and the translation column is kept.  The
            bottom row is then set to (0, 0, 0, 1); a bottom row that deviates
            by more than ``tol`` gives a ``UserWarning`` (the matrix is not an
            affine transform, so its projection is suspicious).  NaN
            matrices give NaN poses; infinite entries are refused.

        Raises
        ------
        ValueError
            For a shape other than (..., 4, 4), or a ``tol`` that is not a finite
            number > 0.
        NotOrthogonalError
            If an entry is infinite; if ``project`` is False and the 3×3 block
            is not in SO(3), or the bottom row is not (0, 0, 0, 1), within
            ``tol``; if ``project`` is True and the nearest rotation is not
            unique (a block of rank ≤ 1, or det < 0 with equal two smallest
            singular values).  The message
            names the worst batch index.

        Examples
        --------
        >>> T = np.eye(4)
        >>> T[:3, 3] = [1.0, 2.0, 3.0]
        >>> Displacement.from_matrix(T).translation
        array([1., 2., 3.])
        >>> Displacement.from_matrix(np.diag([1.0, 1.0, -1.0, 1.0]))  # a mirror, not a rotation
        Traceback (most recent call last):
            ...
        dualkin.errors.NotOrthogonalError: from_matrix: a reflection, not a rotation (orthogonal ...

        A rotation block written with 7 decimals (~1e-7 off orthogonal) is accepted
        and projected onto the nearest rotation:

        >>> c, s = np.cos(0.3), np.sin(0.3)
        >>> T7 = np.round([[c, -s, 0, 1], [s, c, 0, 2], [0, 0, 1, 3], [0, 0, 0, 1]], 7)
        >>> R7 = Displacement.from_matrix(T7)
        >>> bool(np.abs(R7.rotation.T @ R7.rotation - np.eye(3)).max() < 1e-15)
        True
        >>> bool(np.abs(R7.rotation - T7[:3, :3]).max() < 1e-7)  # moved by its rounding error
        True

        A noisy rotation block is projected to the nearest rotation:

        >>> N = T.copy()
        >>> N[:3, :3] += 1e-3 * np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 2.0]])
        >>> R = Displacement.from_matrix(N, project=True)
        >>> np.round(R.rotation, 12) + 0.0, R.translation
        (array([[1., 0., 0.],
               [0., 1., 0.],
               [0., 0., 1.]]), array([1., 2., 3.]))
        """
        T = as_float_array(matrix)
        if T.ndim < 2 or T.shape[-2:] != (4, 4):
            raise ValueError(f"from_matrix: expected shape (..., 4, 4), got {T.shape}")
        t = _tol_for(T.dtype, tol, "from_matrix")
        _refuse_infinite("from_matrix", (T, 2))
        bottom = _max_ignoring_nan(
            [np.abs(T[..., 3, j] - (1.0 if j == 3 else 0.0)) for j in range(4)])

        def bottom_message(w: tuple[int, ...], at: str) -> str:
            return (f"from_matrix: bottom row is not (0, 0, 0, 1) {at}; worst at index {w}: "
                    f"{T[w + (3,)].tolist()}")

        bad = bottom > t
        if not project:
            raise_at_worst(bad, bottom, bottom_message)
        elif np.any(bad):
            warnings.warn(bottom_message(worst_index(bad, bottom), format_indices(bad))
                          + " (ignored by the projection)", UserWarning, stacklevel=2)
        rho = np.ascontiguousarray(T[..., :3, 3])
        if project:
            Q, unique = _so3.nearest_rotation(T[..., :3, :3])
            if not np.all(unique):
                raise NotOrthogonalError(
                    f"from_matrix: the nearest rotation is not unique {format_indices(~unique)} "
                    "(the 3×3 block has rank ≤ 1, or a negative determinant with two equal "
                    "smallest singular values)"
                )
            rho = np.where(np.isnan(Q[..., 0, :]).any(axis=-1, keepdims=True), np.nan, rho)
            return cls._new(Q, rho)
        Q = np.ascontiguousarray(T[..., :3, :3])
        dev = _check_rotation(Q, t, "from_matrix")
        return cls._new(_projected(Q, dev), rho)

    @classmethod
    def from_tensor(cls, tensor: DualTensor, *, tol: float | None = None) -> Displacement:
        """From a proper orthogonal :class:`DualTensor` (R Rᵀ = I, det R = 1).

        NaN entries stay per element, as in :meth:`from_matrix`.

        Raises
        ------
        NotOrthogonalError
            If Re R is not in SO(3), or Du(R) Qᵀ is not skew (relative to
            1 + ‖ρ‖), within ``tol``, or an entry is infinite.
        ValueError
            A ``tol`` that is not a finite number > 0.

        Examples
        --------
        >>> Q = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
        >>> rho_tilde = np.array([[0.0, -3, 2], [3, 0, -1], [-2, 1, 0]])  # ρ̃ for ρ = (1, 2, 3)
        >>> Displacement.from_tensor(DualTensor(Q, rho_tilde @ Q)).translation
        array([1., 2., 3.])
        >>> Displacement.from_tensor(DualTensor(Q, np.eye(3)))
        Traceback (most recent call last):
            ...
        dualkin.errors.NotOrthogonalError: from_tensor: dual part is not ρ̃Q (Du(R)Qᵀ not skew) ...
        """
        if isinstance(tensor, Displacement):
            return tensor
        if not isinstance(tensor, DualTensor):
            raise TypeError(f"from_tensor: expected a DualTensor, got {type(tensor).__name__}")
        Q, D = tensor.real, tensor.dual
        t = _tol_for(Q.dtype, tol, "from_tensor")
        _refuse_infinite("from_tensor", (Q, 2), (D, 2))
        qdev = _check_rotation(Q, t, "from_tensor")
        with np.errstate(over="ignore", invalid="ignore"):
            M = K.matmul(D, np.swapaxes(Q, -1, -2))
            rho = K.vee(M)
            sym = 0.5 * (M + np.swapaxes(M, -1, -2))
            dev = _max_ignoring_nan([np.abs(sym[..., i, j]) for i in range(3)
                                     for j in range(i, 3)]) / (1.0 + K.norm(rho))
            bad = dev > t
        raise_at_worst(bad, dev, lambda w, at: (
            f"from_tensor: dual part is not ρ̃Q (Du(R)Qᵀ not skew) {at}; worst at index {w}: "
            f"|sym|/(1+|ρ|) = {float(dev[w]):.3g} > tol {t:g}"))
        return cls._new(np.array(_projected(Q, qdev)), rho)

    @classmethod
    def from_screw(cls, screw: Screw) -> Displacement:
        """The displacement of a :class:`Screw`: exp(α u) with α = angle + ε translation.

        An identity screw (angle 0, translation 0) gives the identity even when
        its axis is NaN.

        Examples
        --------
        >>> s = Screw.from_point_direction([1.0, 0.0, 0.0], [0.0, 0.0, 1.0], np.pi / 2, 2.0)
        >>> R = Displacement.from_screw(s)  # 90° about the vertical through (1, 0, 0), 2 up
        >>> p = R.apply([[1.0, 0.0, 0.0], [2.0, 0.0, 0.0]])
        >>> print(np.array2string(p, precision=6, suppress_small=True))
        [[1. 0. 2.]
         [1. 1. 2.]]
        >>> Displacement.from_screw(Displacement.identity().screw()) == Displacement.identity()
        True
        """
        return cls.exp(screw.as_dual_vector())

    @classmethod
    def exp(cls, psi: DualVector) -> Displacement:
        """The exponential of ψ = ω + ε v (Theorem 6, the dual Rodrigues formula).

        Q = I + sin α ũ + (1 − cos α) ũ² with α = ‖ω‖, and ρ = V v with
        V = I + ((1 − cos α)/α²) ω̃ + ((α − sin α)/α³) ω̃² (series near 0).

        Parameters
        ----------
        psi : DualVector, shape (..., 3)
            The screw vector α u = αu + ε(d u + α u0) (the SE(3) exponential
            coordinates: ω, then v).

        Examples
        --------
        >>> psi = DualVector([0.0, 0.0, np.pi / 2], [0.0, 0.0, 1.0])
        >>> R = Displacement.exp(psi)
        >>> print(np.array2string(R.translation, precision=6, suppress_small=True))
        [0. 0. 1.]
        >>> R.log().allclose(psi)
        True
        """
        if not isinstance(psi, DualVector):
            psi = DualVector(psi)
        w, v = psi.real, psi.dual
        shape = w.shape[:-1]
        Q, rho = _se3.exp(w.reshape(-1, 3), v.reshape(-1, 3))
        return cls._wrap(Q.reshape(shape + (3, 3)), rho.reshape(shape + (3,)))

    # ------------------------------------------------------------ exports
    def as_matrix(self) -> np.ndarray:
        """4×4 homogeneous matrices ``[[Q, ρ], [0, 1]]``, shape (..., 4, 4).

        Examples
        --------
        >>> Displacement.from_rotation_translation(np.eye(3), [1.0, 2.0, 3.0]).as_matrix()
        array([[1., 0., 0., 1.],
               [0., 1., 0., 2.],
               [0., 0., 1., 3.],
               [0., 0., 0., 1.]])
        >>> Displacement.identity(5).as_matrix().shape
        (5, 4, 4)
        """
        out = np.zeros(self.shape + (4, 4), dtype=self.dtype)
        out[..., :3, :3] = self._real
        out[..., :3, 3] = self.translation
        out[..., 3, 3] = 1.0
        return out

    def as_adjoint_matrix(self) -> np.ndarray:
        """The 6×6 adjoint [[Q, 0], [ρ̃Q, Q]] acting on twists (ω, v), shape (..., 6, 6).

        It is ``R @ twist`` written as a matrix (modern_robotics' ``Adjoint``):
        ``Ad @ concat(ω, v)`` equals ``concat((R @ ξ).real, (R @ ξ).dual)``.

        Examples
        --------
        >>> R = Displacement.from_rotation_translation(np.eye(3), [0.0, 1.0, 0.0])
        >>> xi = DualVector([0.0, 0.0, 1.0], [0.0, 0.0, 0.0])  # spin about the z axis
        >>> R.as_adjoint_matrix() @ np.concatenate([xi.real, xi.dual])  # moved: v = ρ × ω
        array([0., 0., 1., 1., 0., 0.])
        >>> R @ xi
        DualVector(real=[0., 0., 1.], dual=[1., 0., 0.])
        """
        out = np.zeros(self.shape + (6, 6), dtype=self.dtype)
        out[..., :3, :3] = self._real
        out[..., 3:, 3:] = self._real
        out[..., 3:, :3] = self._dual
        return out

    def _log_parts(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(u, alpha, omega, v): axis (NaN at α = 0), angle, ω = αu, v = V⁻¹ρ."""
        shape = self.shape
        omega, v, alpha = _se3.log(self._real.reshape(-1, 3, 3), self._rho.reshape(-1, 3))
        with np.errstate(invalid="ignore", divide="ignore"):
            u = omega / alpha[:, None]
        return (u.reshape(shape + (3,)), alpha.reshape(shape), omega.reshape(shape + (3,)),
                v.reshape(shape + (3,)))

    def log(self) -> DualVector:
        """The logarithm ψ = α u = ω + ε v, shape (..., 3) (Theorem 6, eq. 30).

        ω = αu with α ∈ [0, π]; v = V⁻¹ρ = d u + α u0.  ψ equals the SE(3)
        exponential coordinates (scipy's ``as_exp_coords``, modern_robotics'
        ``MatrixLog6``).  At exactly α = π the sign of u follows the rule of
        :func:`dualkin._so3.log_rotation` (largest-magnitude component positive).
        Finite for every valid input; NaN only where the input is NaN.

        Examples
        --------
        >>> Displacement.from_rotation_translation(np.eye(3), [1.0, 2.0, 3.0]).log()  # ω = 0, v = ρ
        DualVector(real=[0., 0., 0.], dual=[1., 2., 3.])

        A half-turn (Q = diag(1, −1, −1)) about the x-parallel line through
        (0, 0.5, 0): finite, with angle π and v = α u0 = π (p × u):

        >>> H = Displacement.from_rotation_translation(np.diag([1.0, -1.0, -1.0]), [0.0, 1.0, 0.0])
        >>> psi = H.log()
        >>> print(np.array2string(psi.real / np.pi, precision=6, suppress_small=True),
        ...       np.array2string(psi.dual / np.pi, precision=6, suppress_small=True))
        [1. 0. 0.] [ 0.   0.  -0.5]
        >>> Displacement.exp(H.log()).allclose(H)
        True
        """
        shape = self.shape
        omega, v, _ = _se3.log(self._real.reshape(-1, 3, 3), self._rho.reshape(-1, 3))
        return DualVector._new(omega.reshape(shape + (3,)), v.reshape(shape + (3,)))

    def screw(self) -> Screw:
        """The screw (Mozzi–Chasles) parameters: axis, angle α ∈ [0, π], slide d.

        Pure translations (Q = I exactly, ρ ≠ 0) get direction ρ/‖ρ‖, an axis
        through the origin and pitch +inf; the identity gets angle 0,
        translation 0 and a NaN axis.  Tiny rotations are never rounded to
        translations: a rotation of 1e-12 has its (far away) axis.

        Examples
        --------
        >>> s = Displacement.from_rotation_translation(np.eye(3), [0.0, 3.0, 4.0]).screw()
        >>> s.direction, float(s.slide), float(s.pitch), bool(s.is_translation)
        (array([0. , 0.6, 0.8]), 5.0, inf, True)
        >>> s = Displacement.identity().screw()
        >>> s.direction, float(s.angle), float(s.pitch), bool(s.is_identity)
        (array([nan, nan, nan]), 0.0, nan, True)
        """
        u, alpha, _, v = self._log_parts()
        rho = self.translation
        trans = alpha == 0
        if np.any(trans):
            n = K.norm(rho)
            with np.errstate(invalid="ignore", divide="ignore"):
                ut = rho / n[..., None]  # NaN for the identity
            u = np.where(trans[..., None], ut, u)
            d = np.where(trans, n, K.dot(u, v))
        else:
            d = K.dot(u, v)
        u0 = d[..., None] * u  # u0 = (v − d u)/α, in place
        np.subtract(v, u0, out=u0)
        with np.errstate(invalid="ignore", divide="ignore"):
            u0 /= alpha[..., None]
        if np.any(trans):
            ut = u[trans]
            u0[trans] = np.where(np.isnan(ut), np.nan, 0.0)
        return Screw._new(u, u0.astype(u.dtype, copy=False), alpha, d)

    # ------------------------------------------------------------ algebra
    @property
    def T(self) -> Displacement:
        """The transpose Rᵀ, which is the inverse displacement."""
        return self.inv()

    def inv(self) -> Displacement:  # type: ignore[override]
        """The inverse displacement R⁻¹ = Rᵀ: x ↦ Qᵀ(x − ρ).

        Examples
        --------
        >>> Q = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
        >>> R = Displacement.from_rotation_translation(Q, [1.0, 0.0, 2.0])
        >>> R.inv().apply(R.apply([3.0, 4.0, 5.0]))
        array([3., 4., 5.])
        >>> R.inv().translation + 0.0  # −Qᵀρ
        array([ 0.,  1., -2.])
        """
        shape = self.shape
        Qt, r = _se3.inverse(self._real.reshape(-1, 3, 3), self._rho.reshape(-1, 3))
        return Displacement._wrap(Qt.reshape(shape + (3, 3)), r.reshape(shape + (3,)))

    def __matmul__(self, other: Any) -> Any:
        """``A @ B`` composes (B first); ``R @ line`` moves a line or a twist."""
        if isinstance(other, Displacement):
            if other.shape == self.shape and other.dtype == self.dtype:
                shape = self.shape
                Q, rho = _se3.compose(self._real.reshape(-1, 3, 3), self._rho.reshape(-1, 3),
                                      other._real.reshape(-1, 3, 3), other._rho.reshape(-1, 3))
                return Displacement._wrap(Q.reshape(shape + (3, 3)), rho.reshape(shape + (3,)))
            return Displacement._new(
                K.matmul(self._real, other._real),
                self.translation + K.matvec(self._real, other.translation),
            )
        if isinstance(other, DualVector):
            h = K.matvec(self._real, other.real)
            return DualVector._new(
                h, K.matvec(self._real, other.dual) + K.cross(self.translation, h)
            )
        return super().__matmul__(other)

    def accumulate(self, axis: int = 0) -> Displacement:
        """Running compositions along a batch axis: out[k] = R[0] @ R[1] @ … @ R[k].

        With R[k] the motion from frame k to frame k − 1 (e.g. relative camera
        motions, or the links of a serial chain), out[k] is the pose of frame k
        in frame 0's coordinates (an odometry chain).  Computed by a blocked
        scan: the n poses are cut into ⌈√n⌉ blocks, scanned inside the blocks
        all at once (⌈√n⌉ batched compositions), then the blocks' running
        products are applied in one batched composition — O(n) work and about
        2√n numpy calls, no per-pose Python loop.

        Parameters
        ----------
        axis : int
            Batch axis to accumulate along.

        Examples
        --------
        >>> step = Displacement.exp(DualVector([0.0, 0.0, np.pi / 8], [0.1, 0.0, 0.0]))
        >>> chain = step.broadcast_to(8).accumulate()
        >>> bool(chain[-1].allclose(step.power(8.0), atol=1e-12))
        True
        """
        if self.ndim == 0:
            raise ValueError("accumulate: an unbatched Displacement has no axis to accumulate")
        ax = axis % self.ndim
        Q0 = np.moveaxis(self._real, ax, 0)
        r0 = np.moveaxis(self.translation, ax, 0)
        n, rest = Q0.shape[0], Q0.shape[1:-2]
        b = max(1, int(np.ceil(np.sqrt(n))))
        m = -(-n // b)
        Q = np.broadcast_to(np.eye(3, dtype=self.dtype), (m * b, *rest, 3, 3)).copy()
        rho = np.zeros((m * b, *rest, 3), dtype=self.dtype)
        Q[:n], rho[:n] = Q0, r0  # padded with identities
        Q = Q.reshape(m, b, *rest, 3, 3)
        rho = rho.reshape(m, b, *rest, 3)
        for k in range(1, b):  # inside every block at once
            rho[:, k] = rho[:, k - 1] + K.matvec(Q[:, k - 1], rho[:, k])
            Q[:, k] = K.matmul(Q[:, k - 1], Q[:, k])
        # running product of whole blocks, then applied to each block's poses
        PQ = np.empty((m, *rest, 3, 3), dtype=self.dtype)
        Pr = np.empty((m, *rest, 3), dtype=self.dtype)
        PQ[0], Pr[0] = np.eye(3, dtype=self.dtype), 0.0
        for i in range(1, m):
            Pr[i] = Pr[i - 1] + K.matvec(PQ[i - 1], rho[i - 1, -1])
            PQ[i] = K.matmul(PQ[i - 1], Q[i - 1, -1])
        rho = Pr[:, None] + K.matvec(PQ[:, None], rho)
        Q = K.matmul(PQ[:, None], Q)
        Q = Q.reshape(m * b, *rest, 3, 3)[:n]
        rho = rho.reshape(m * b, *rest, 3)[:n]
        return Displacement._new(np.moveaxis(Q, 0, ax), np.moveaxis(rho, 0, ax))

    def apply(self, points: Any) -> np.ndarray:
        """Move points: Q p + ρ, shape (..., 3) broadcast with the batch shape.

        To move ``n`` points by each pose of batch shape ``B``, pass points of
        shape ``B + (n, 3)`` and index the pose as ``R[..., None]``.

        Examples
        --------
        >>> B = Displacement.from_rotation_translation(np.eye(3), [[1.0, 0, 0], [0, 0, 5.0]])
        >>> pts = [[0.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
        >>> B[0].apply(pts)  # one pose, several points
        array([[1., 0., 0.],
               [1., 1., 0.],
               [1., 0., 1.]])
        >>> B[..., None].apply(pts)[1]  # every pose × every point: shape (2, 3, 3); pose 1
        array([[0., 0., 5.],
               [0., 1., 5.],
               [0., 0., 6.]])
        >>> B.apply([0.0, 0.0, 1.0])  # one point, every pose
        array([[1., 0., 1.],
               [0., 0., 6.]])
        """
        Q = self._real
        if (type(points) is np.ndarray and points.shape == (3,) and Q.ndim == 2
                and points.dtype == np.float64 and Q.dtype == np.float64):
            # one pose, one point: plain floats, in the order of K.matvec (the same rounding)
            q00, q01, q02, q10, q11, q12, q20, q21, q22 = Q.ravel().tolist()
            p0, p1, p2 = points.tolist()
            r0, r1, r2 = self._rho.tolist()
            return np.array([q00 * p0 + q01 * p1 + q02 * p2 + r0,
                             q10 * p0 + q11 * p1 + q12 * p2 + r1,
                             q20 * p0 + q21 * p1 + q22 * p2 + r2])
        p = as_float_array(points, result_dtype(self._real, points))
        if p.ndim >= 1 and p.shape[-1] == 3:
            try:
                np.broadcast_shapes(p.shape[:-1], self.shape)
            except ValueError:
                raise ValueError(
                    f"apply: points of batch shape {p.shape[:-1]} do not broadcast with poses of "
                    f"batch shape {self.shape}; to move n points by every pose use "
                    "R[..., None].apply(points)"
                ) from None
        if p.ndim < 1 or p.shape[-1] != 3:
            raise ValueError(f"apply: points must have shape (..., 3), got {p.shape}")
        if p.shape[:-1] == self.shape and p.dtype == self.dtype:  # one point per pose
            out = _se3.apply(self._real.reshape(-1, 3, 3), self._rho.reshape(-1, 3),
                             p.reshape(-1, 3))
            return out.reshape(p.shape)
        return K.matvec(self._real, p) + self.translation

    def power(self, t: Any) -> Displacement:
        """R^t = exp(t log R), the displacement a fraction t along the screw.

        ``t`` is a real array broadcast against the batch shape.

        Examples
        --------
        >>> R = Displacement.from_exp_coords([0.0, 0.0, np.pi / 2, 0.0, 0.0, 2.0])  # 90°, 2 up
        >>> s = R.power(0.5).screw()
        >>> print(f"{np.degrees(s.angle):.6f} deg, {s.slide:.6f}")
        45.000000 deg, 1.000000
        >>> p = R.power([0.0, 1.0, 2.0]).apply([1.0, 0.0, 0.0])
        >>> print(np.array2string(p, precision=6, suppress_small=True))
        [[ 1.  0.  0.]
         [ 0.  1.  2.]
         [-1.  0.  4.]]
        """
        psi = self.log()
        return Displacement.exp(psi * np.asarray(t, dtype=self.dtype))

    def mean(self, weights: Any = None, method: str = "bi-invariant") -> Displacement:
        """The weighted mean of all batch elements, an unbatched Displacement.

        Parameters
        ----------
        weights : array_like, optional
            Non-negative weights broadcast to the batch shape (default: equal).
            Elements with weight 0 are left out, and so are poses with a
            non-finite entry (NaN poses, e.g. frames whose fit failed, are
            skipped whatever their weight).  Weights need not sum to 1.
        method : {"bi-invariant", "chordal"}
            "bi-invariant" (default): the pose m with Σ wᵢ log(m⁻¹ Rᵢ) = 0 (the
            group exponential barycentre), by Newton's method on dual tensors
            from the chordal mean (with descent steps where Newton would not
            descend), until the step is below 1e-12 (rad, and relative to the
            translations' scale).  It is invariant under left
            and right multiplication: mean(A R B) = A mean(R) B.  Its rotation
            is the bi-invariant (Karcher) mean on SO(3), which exists and is
            unique when all rotations lie within an open ball of radius π/2
            (e.g. all within π/2 of one of them); the translation then follows
            uniquely (the condition is linear in it).  "chordal": the rotation
            minimising Σ wᵢ ‖Q − Qᵢ‖²_F (the polar factor of Σ wᵢ Qᵢ; equal to
            scipy's ``Rotation.mean``) and the weighted arithmetic mean of the
            translations — invariant under left multiplication only.

        Raises
        ------
        ValueError
            For negative, non-finite or non-broadcastable weights; if no pose
            has a positive weight and finite entries; if the chordal rotation
            is not unique.
        NotConvergedError
            If the bi-invariant iteration does not converge in 200 steps.

        Examples
        --------
        >>> xi = DualVector([0.0, 0.0, 1.0], [0.0, 0.0, 2.0])
        >>> R = Displacement.exp(xi * np.array([0.1, 0.2, 0.6]))  # three poses on one screw
        >>> m = R.mean()
        >>> np.round(m.log().real, 12) + 0.0, np.round(m.log().dual, 12) + 0.0  # at 0.3 of it
        (array([0. , 0. , 0.3]), array([0. , 0. , 0.6]))
        >>> R.mean(weights=[1.0, 1.0, 0.0]).allclose(Displacement.exp(xi * 0.15))
        True
        >>> A, B = Displacement.random(1), Displacement.random(2)
        >>> (A @ R @ B).mean().allclose(A @ m @ B)  # bi-invariant
        True
        >>> float(np.round(R.mean(method="chordal").log().real[2], 6))  # atan2(Σ sin, Σ cos)
        0.298982
        """
        from .mean import displacement_mean

        return displacement_mean(self, weights, method)  # type: ignore[arg-type]

    def magnitude(self) -> tuple[np.ndarray, np.ndarray]:
        """(rotation angle α ∈ [0, π], translation norm ‖ρ‖), each shape (...).

        Examples
        --------
        >>> Q = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
        >>> angle, dist = Displacement.from_rotation_translation(Q, [3.0, 4.0, 0.0]).magnitude()
        >>> float(np.degrees(angle)), float(dist)
        (90.0, 5.0)
        >>> Displacement.identity(2).magnitude()
        (array([0., 0.]), array([0., 0.]))
        """
        _, alpha, _, _ = _so3.log_rotation_flat(self._real.reshape(-1, 3, 3))
        return alpha.reshape(self.shape), np.asarray(K.norm(self.translation))


def sclerp(a: Displacement, b: Displacement, t: Any) -> Displacement:
    """Screw linear interpolation a (a⁻¹ b)^t: follows the screw from a (t = 0) to b (t = 1).

    Parameters
    ----------
    a, b : Displacement, batch shapes broadcast
    t : array_like, broadcast against the batch shape

    Examples
    --------
    >>> a = Displacement.identity()
    >>> b = Displacement.exp(DualVector([0.0, 0.0, 1.0], [0.0, 0.0, 2.0]))
    >>> mid = sclerp(a, b, 0.5)
    >>> print(mid.log().real, mid.log().dual)
    [0.  0.  0.5] [0. 0. 1.]
    """
    if not isinstance(a, Displacement) or not isinstance(b, Displacement):
        raise TypeError("sclerp: a and b must be Displacement")
    return a @ (a.inv() @ b).power(t)
