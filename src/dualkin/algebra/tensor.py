"""Dual tensors T = A + ε A0 built from dyads and dual bases (seed section 3).

A dual tensor is an R-linear map of dual vectors, stored as two 3×3 arrays.
Dyads ``a ⊗ b`` act as ``(a ⊗ b) v = (v · b) a``; every dual tensor is
``T = (T e_i) ⊗ e^i`` for any dual basis ``e_i`` with reciprocal ``e^i``
(Theorem 2, eq. 8).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from .. import _kernels as K
from .._base import DualArray, as_float_array
from .._validate import tolerance as _tolerance
from ..errors import DegenerateBasisError, ZeroDivisorError, format_indices
from .number import DualNumber, divide, scale
from .vector import DualVector, triple

__all__ = ["DualTensor", "dyad", "reciprocal_basis", "spin"]

Basis = Sequence[DualVector]

#: Default relative tolerance of :func:`reciprocal_basis`: the basis is
#: degenerate when |Re⟨e1, e2, e3⟩| <= tol · ‖e1‖‖e2‖‖e3‖ (the sine of the
#: smallest "solid angle" of the real parts).
BASIS_TOL = 1e-10


class DualTensor(DualArray):
    """Batched dual tensors ``real + ε dual`` of shape ``(..., 3, 3)``.

    ``T @ S`` composes tensors, ``T @ v`` applies ``T`` to a :class:`DualVector`.

    Parameters
    ----------
    real : array_like, shape (..., 3, 3)
    dual : array_like, shape (..., 3, 3), optional
        Default 0.

    Examples
    --------
    >>> a = DualVector([1.0, 0.0, 0.0], [0.0, 1.0, 0.0])
    >>> b = DualVector([0.0, 0.0, 1.0])
    >>> D = dyad(a, b)              # (a ⊗ b) v = (v · b) a
    >>> (D @ DualVector([0.0, 0.0, 2.0])).dual
    array([0., 2., 0.])
    >>> D.trace()                   # trace(a ⊗ b) = a · b
    DualNumber(real=0., dual=0.)
    """

    __slots__ = ()
    _core_shape = (3, 3)
    _kind = "dual tensor"

    # ---------------------------------------------------------- constructors
    @classmethod
    def identity(cls, shape: int | tuple[int, ...] = (), dtype: Any = np.float64) -> DualTensor:
        """The identity tensor I (dual part 0), batch shape ``shape``.

        Examples
        --------
        >>> v = DualVector([1.0, 2.0, 3.0], [4.0, 5.0, 6.0])
        >>> (DualTensor.identity() @ v) == v
        True
        >>> DualTensor.identity(4).shape
        (4,)
        """
        shape = (shape,) if isinstance(shape, int) else tuple(shape)
        r = np.broadcast_to(np.eye(3, dtype=dtype), shape + (3, 3))
        return DualTensor._new(r, np.zeros_like(r))

    @classmethod
    def from_basis_images(cls, basis: Basis, images: Basis, *,
                          tol: float = BASIS_TOL) -> DualTensor:
        """The tensor T with T e_i = f_i: T = f_i ⊗ e^i (Theorem 2, eq. 8).

        Parameters
        ----------
        basis : three DualVector, shape (..., 3)
            A dual basis e_1, e_2, e_3.
        images : three DualVector, shape (..., 3)
            Their images f_1, f_2, f_3.
        tol : float
            Degeneracy tolerance of :func:`reciprocal_basis`.

        Raises
        ------
        DegenerateBasisError
            If ``basis`` is not a dual basis.

        Examples
        --------
        >>> e = [DualVector(v) for v in np.eye(3)]
        >>> f = [DualVector(v, [1.0, 0.0, 0.0]) for v in np.eye(3)]
        >>> T = DualTensor.from_basis_images(e, f)
        >>> T.dual
        array([[1., 1., 1.],
               [0., 0., 0.],
               [0., 0., 0.]])
        """
        recip = reciprocal_basis(*_three(basis, "basis"), tol=tol)
        fs = _three(images, "images")
        return dyad(fs[0], recip[0]) + dyad(fs[1], recip[1]) + dyad(fs[2], recip[2])

    @classmethod
    def from_components(cls, components: DualTensor, basis: Basis,
                        *, tol: float = BASIS_TOL) -> DualTensor:
        """T = Tⁱⱼ e_i ⊗ e^j from its components in ``basis`` (inverse of :meth:`components`).

        Examples
        --------
        >>> e = [DualVector([1.0, 0, 0]), DualVector([1.0, 1, 0]),
        ...      DualVector([0, 0, 1.0], [1.0, 0, 0])]  # a dual basis
        >>> T = DualTensor(np.arange(9.0).reshape(3, 3), np.eye(3))
        >>> DualTensor.from_components(T.components(e), e).allclose(T)
        True
        >>> DualTensor.from_components(DualTensor.identity(), e).allclose(DualTensor.identity())
        True
        """
        e = _three(basis, "basis")
        recip = reciprocal_basis(*e, tol=tol)
        C = components
        out: DualTensor | None = None
        for i in range(3):
            for j in range(3):
                cij = DualNumber._new(C.real[..., i, j], C.dual[..., i, j])
                term = dyad(e[i], recip[j]) * cij
                out = term if out is None else out + term
        assert out is not None
        return out

    # -------------------------------------------------------------- algebra
    def __matmul__(self, other: Any) -> Any:
        """``T @ S`` (a DualTensor) or ``T @ v`` (a DualVector)."""
        if isinstance(other, DualTensor):
            return DualTensor._new(
                K.matmul(self._real, other.real),
                K.matmul(self._real, other.dual) + K.matmul(self._dual, other.real),
            )
        if isinstance(other, DualVector):
            return DualVector._new(
                K.matvec(self._real, other.real),
                K.matvec(self._real, other.dual) + K.matvec(self._dual, other.real),
            )
        return NotImplemented

    def __mul__(self, other: Any) -> DualTensor:
        """Product with a dual number or real scalar/array of batch shape."""
        return scale(self, other)

    __rmul__ = __mul__

    def __truediv__(self, other: Any) -> DualTensor:
        """Division by a dual number (raises ZeroDivisorError at zero divisors)."""
        return divide(self, other)

    @property
    def T(self) -> DualTensor:
        """The transpose (Aᵀ + ε A0ᵀ); for a displacement, its inverse."""
        return DualTensor._new(np.swapaxes(self._real, -1, -2), np.swapaxes(self._dual, -1, -2))

    def sym(self) -> DualTensor:
        """Symmetric part ½(T + Tᵀ).

        Examples
        --------
        >>> T = DualTensor([[1.0, 2.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
        >>> T.sym().real
        array([[1., 1., 0.],
               [1., 1., 0.],
               [0., 0., 1.]])
        >>> (T.sym() + T.skew()) == T
        True
        """
        t = self.T
        return DualTensor._new(0.5 * (self._real + t.real), 0.5 * (self._dual + t.dual))

    def skew(self) -> DualTensor:
        """Skew part ½(T − Tᵀ).

        Examples
        --------
        >>> T = DualTensor([[1.0, 2.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
        >>> T.skew().real
        array([[ 0.,  1.,  0.],
               [-1.,  0.,  0.],
               [ 0.,  0.,  0.]])
        >>> T.skew() == spin(T.vect())
        True
        """
        t = self.T
        return DualTensor._new(0.5 * (self._real - t.real), 0.5 * (self._dual - t.dual))

    def vect(self) -> DualVector:
        """The axial dual vector of the skew part: skew T = spin(vect T).

        Examples
        --------
        >>> w = DualVector([1.0, 2.0, 3.0], [4.0, 5.0, 6.0])
        >>> spin(w).vect() == w
        True
        >>> DualTensor([[1.0, 2.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]).vect()  # ½(T21 − T12)
        DualVector(real=[ 0.,  0., -1.], dual=[0., 0., 0.])
        """
        return DualVector._new(K.vee(self._real), K.vee(self._dual))

    def trace(self) -> DualNumber:
        """trace T = (T e_i)·e^i, shape (...).

        Examples
        --------
        >>> DualTensor(np.diag([1.0, 2.0, 4.0]), np.eye(3)).trace()
        DualNumber(real=7., dual=3.)
        >>> a, b = DualVector([1.0, 2.0, 3.0], [0.0, 1.0, 0.0]), DualVector([4.0, 5.0, 6.0])
        >>> dyad(a, b).trace() == a.dot(b)
        True
        """
        return DualNumber._new(
            np.trace(self._real, axis1=-2, axis2=-1), np.trace(self._dual, axis1=-2, axis2=-1)
        )

    def det(self) -> DualNumber:
        """Dual determinant: the triple product of the columns, shape (...).

        Examples
        --------
        >>> DualTensor(np.diag([1.0, 2.0, 4.0]), np.eye(3)).det()  # 8 + ε 8 tr(A⁻¹A0)
        DualNumber(real=8., dual=14.)
        >>> from dualkin import Displacement
        >>> d = Displacement.random(0).det()  # a displacement has det 1 + ε 0
        >>> bool(np.isclose(d.real, 1.0) and np.isclose(d.dual, 0.0))
        True
        """
        cols = [DualVector._new(self._real[..., :, i], self._dual[..., :, i]) for i in range(3)]
        return triple(*cols)

    def inv(self, *, rtol: float = 1e-13) -> DualTensor:
        """The inverse A⁻¹ − ε A⁻¹ A0 A⁻¹.

        Raises
        ------
        ZeroDivisorError
            Where the real part is singular: abs(det A) <= rtol · ‖A‖_F³.

        Examples
        --------
        >>> A = DualTensor(np.diag([1.0, 2.0, 4.0]), np.eye(3))
        >>> np.diag(A.inv().real), np.diag(A.inv().dual)  # 1/a − ε a0/a² on the diagonal
        (array([1.  , 0.5 , 0.25]), array([-1.    , -0.25  , -0.0625]))
        >>> (A @ A.inv()).allclose(DualTensor.identity())
        True
        >>> DualTensor(np.diag([1.0, 1.0, 0.0]), np.eye(3)).inv()
        Traceback (most recent call last):
            ...
        dualkin.errors.ZeroDivisorError: cannot invert a dual tensor with singular real part ...
        """
        rtol = _tolerance(rtol, "rtol", "DualTensor.inv", allow_zero=True)
        det = np.linalg.det(self._real)
        scale = np.linalg.norm(self._real, axis=(-2, -1)) ** 3
        sing = ~(np.abs(det) > rtol * scale) & ~np.isnan(det)
        if np.any(sing):
            raise ZeroDivisorError(
                f"cannot invert a dual tensor with singular real part {format_indices(sing)}"
            )
        ai = np.linalg.inv(self._real)
        return DualTensor._new(ai, -K.matmul(ai, K.matmul(self._dual, ai)))

    def as_block_matrix(self) -> np.ndarray:
        """The real 6×6 matrix [[A, 0], [A0, A]] of T = A + ε A0, shape (..., 6, 6).

        It acts on stacked (real, dual) parts: for a dual vector ω + ε v,
        ``T.as_block_matrix() @ concat(ω, v)`` equals ``concat((T @ x).real,
        (T @ x).dual)``.  The map is an algebra homomorphism (the block matrix of
        ``T @ S`` is the product of the block matrices, of ``T.inv()`` the
        inverse).  For a :class:`~dualkin.Displacement` it is the adjoint
        matrix (``as_adjoint_matrix``); for the SE(3) Jacobians it is the 6×6
        Jacobian acting on (ω, v).  Peers that order twists (v, ω) (Sophus,
        manif, Barfoot) use the block-swapped [[A, A0], [0, A]].

        Examples
        --------
        >>> T = DualTensor(np.eye(3), np.diag([1.0, 2.0, 3.0]))
        >>> M = T.as_block_matrix()
        >>> M.shape, M[3:, :3].diagonal()
        ((6, 6), array([1., 2., 3.]))
        >>> x = DualVector([1.0, 0.0, 0.0], [0.0, 1.0, 0.0])
        >>> M @ np.concatenate([x.real, x.dual]), T @ x
        (array([1., 0., 0., 1., 1., 0.]), DualVector(real=[1., 0., 0.], dual=[1., 1., 0.]))
        """
        out = np.zeros(self.shape + (6, 6), dtype=self.dtype)
        out[..., :3, :3] = self._real
        out[..., 3:, 3:] = self._real
        out[..., 3:, :3] = self._dual
        return out

    def components(self, basis: Basis, *, tol: float = BASIS_TOL) -> DualTensor:
        """Components Tⁱⱼ = e^i · (T e_j) in ``basis`` (eq. 12), as a (..., 3, 3) DualTensor.

        ``DualTensor.from_components(T.components(e), e)`` gives back T.

        Examples
        --------
        >>> e = [DualVector(v) for v in np.eye(3)]
        >>> T = DualTensor(np.arange(9.0).reshape(3, 3))
        >>> bool(np.array_equal(T.components(e).real, T.real))
        True
        """
        e = _three(basis, "basis")
        recip = reciprocal_basis(*e, tol=tol)
        Te = [self @ ej for ej in e]
        re = np.empty(np.broadcast_shapes(self.shape, *(x.shape for x in e)) + (3, 3),
                      dtype=self.dtype)
        du = np.empty_like(re)
        for i in range(3):
            for j in range(3):
                c = recip[i].dot(Te[j])
                re[..., i, j] = c.real
                du[..., i, j] = c.dual
        return DualTensor._new(re, du)


def spin(a: Any) -> DualTensor:
    """The skew dual tensor ã with ã b = a × b, shape (..., 3, 3).

    Examples
    --------
    >>> w = DualVector([0.0, 0.0, 1.0], [1.0, 0.0, 0.0])
    >>> (spin(w) @ DualVector([1.0, 0.0, 0.0])).real
    array([0., 1., 0.])
    """
    a = a if isinstance(a, DualVector) else DualVector(a)
    return DualTensor._new(K.skew(a.real), K.skew(a.dual))


def dyad(a: Any, b: Any) -> DualTensor:
    """The dyad a ⊗ b with (a ⊗ b) v = (v · b) a, shape (..., 3, 3).

    Examples
    --------
    >>> a = DualVector([1.0, 0.0, 0.0], [0.0, 1.0, 0.0])
    >>> dyad(a, [0.0, 0.0, 1.0]) @ DualVector([0.0, 0.0, 2.0])  # (v · b) a = 2 a
    DualVector(real=[2., 0., 0.], dual=[0., 2., 0.])
    >>> dyad([1.0, 2.0, 0.0], [0.0, 0.0, 1.0]).real  # the matrix a bᵀ
    array([[0., 0., 1.],
           [0., 0., 2.],
           [0., 0., 0.]])
    """
    a = a if isinstance(a, DualVector) else DualVector(a)
    b = b if isinstance(b, DualVector) else DualVector(b)
    ar, ad = a.real[..., :, None], a.dual[..., :, None]
    br, bd = b.real[..., None, :], b.dual[..., None, :]
    return DualTensor._new(ar * br, ar * bd + ad * br)


def reciprocal_basis(e1: Any, e2: Any, e3: Any, *,
                     tol: float = BASIS_TOL) -> tuple[DualVector, DualVector, DualVector]:
    """The reciprocal dual basis e^1 = e2×e3/⟨e1,e2,e3⟩ and cyclic (eq. 6).

    Then e_i · e^j = δ_ij.

    Parameters
    ----------
    e1, e2, e3 : DualVector, shape (..., 3)
        Batch shapes broadcast.
    tol : float
        Relative tolerance (finite, > 0): the triple is degenerate where
        abs(Re⟨e1,e2,e3⟩) <= tol · ‖Re e1‖‖Re e2‖‖Re e3‖.

    Returns
    -------
    tuple of three DualVector, shape (...)
        e^1, e^2, e^3.  NaN stays per element: a batch element with a NaN
        or infinite entry (or whose triple product overflows) has no known
        triple product, so it is not tested and its reciprocal vectors are NaN
        (never a basis that looks valid), without a warning; the other elements
        are unaffected.

    Raises
    ------
    DegenerateBasisError
        Where the real parts do not span space, naming the batch indices.
    ValueError
        A ``tol`` that is not a finite number > 0.

    Examples
    --------
    >>> e1 = DualVector([1.0, 0, 0], [0, 0, 1.0])
    >>> e2 = DualVector([1.0, 1.0, 0])
    >>> e3 = DualVector([0, 0, 1.0])
    >>> r = reciprocal_basis(e1, e2, e3)
    >>> [round(float(e1.dot(r[j]).real), 12) for j in range(3)]
    [1.0, 0.0, 0.0]
    """
    tol = _tolerance(tol, "tol", "reciprocal_basis")
    e = [x if isinstance(x, DualVector) else DualVector(x) for x in (e1, e2, e3)]
    with np.errstate(invalid="ignore", over="ignore"):  # inf entries: NaN, see Returns
        t = triple(*e)
        scale = K.norm(e[0].real) * K.norm(e[1].real) * K.norm(e[2].real)
        unknown = ~(np.isfinite(t.real) & np.isfinite(t.dual) & np.isfinite(scale))
        bad = ~(np.abs(t.real) > tol * scale) & ~unknown
    if np.any(bad):
        worst = np.abs(t.real) / np.where(scale == 0, 1.0, scale)
        raise DegenerateBasisError(
            "not a dual basis: the real parts are (nearly) coplanar "
            f"{format_indices(bad)} (|Re<e1,e2,e3>|/(|e1||e2||e3|) = "
            f"{float(np.min(np.where(bad, worst, np.inf))):.3g} <= tol {tol:g})"
        )
    nan = np.array(np.nan, dtype=t.real.dtype)
    safe = DualNumber(np.where(unknown, 1.0, t.real), np.where(unknown, 0.0, t.dual))
    with np.errstate(invalid="ignore", over="ignore"):
        inv_t = safe.inv()
        inv_t = DualNumber(np.where(unknown, nan, inv_t.real), np.where(unknown, nan, inv_t.dual))
        return (
            e[1].cross(e[2]) * inv_t,
            e[2].cross(e[0]) * inv_t,
            e[0].cross(e[1]) * inv_t,
        )


def _three(vs: Basis, name: str) -> list[DualVector]:
    vs = list(vs)
    if len(vs) != 3:
        raise ValueError(f"{name} must be three dual vectors, got {len(vs)}")
    return [v if isinstance(v, DualVector) else DualVector(as_float_array(v)) for v in vs]
