"""Conversions of :class:`~dualkin.Displacement` to and from other representations.

Dual quaternions, quaternion + translation, exponential coordinates and scipy's
``RigidTransform``: the ``from_*`` constructors and ``as_*`` exporters, as a mixin of
:class:`~dualkin.Displacement` (kept apart so that the class's own module holds its
algebra: construction, checks, exp/log, composition).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from .. import _kernels as K
from .. import _so3
from .._base import as_float_array, result_dtype
from .._validate import check_core_shape, raise_at_worst
from ..algebra.vector import DualVector
from ._checks import _refuse_infinite, _tol_for

if TYPE_CHECKING:
    from .displacement import Displacement

__all__ = ["DisplacementConversions"]


class DisplacementConversions:
    """The ``from_*``/``as_*`` conversions of :class:`~dualkin.Displacement` (a mixin)."""

    __slots__ = ()

    @classmethod
    def from_dual_quaternion(cls: type[Displacement], dq: Any, *, scalar_first: bool = True,  # type: ignore[misc]
                             tol: float | None = None) -> Displacement:
        """From unit dual quaternions q_r + ε q_d, shape (..., 8).

        Layout: the real (rotation) quaternion, then the dual one, each
        ``(w, x, y, z)`` if ``scalar_first`` else ``(x, y, z, w)``.  The
        translation is t = 2 vec(q_d q_r*), i.e. q_d = ½ (0, t) q_r — the
        convention of scipy's ``RigidTransform.from_dual_quat`` and of
        pytransform3d's ``transform_from_dual_quaternion``.

        NaN entries stay per element (the pose is NaN).

        Raises
        ------
        NotOrthogonalError
            If ‖q_r‖ differs from 1 or q_r · q_d from 0 by more than ``tol``, or
            an entry is infinite.
        ValueError
            A ``tol`` that is not a finite number > 0.

        Examples
        --------
        >>> R = dk.Displacement.from_dual_quaternion([1.0, 0, 0, 0, 0, 0.5, 1.0, 1.5])  # q_r = 1
        >>> R.translation
        array([1., 2., 3.])
        >>> c = np.sqrt(0.5)  # 90° about z, no translation, in scipy's (x, y, z, w) order
        >>> R = dk.Displacement.from_dual_quaternion([0, 0, c, c, 0, 0, 0, 0], scalar_first=False)
        >>> print(np.array2string(R.apply([1.0, 0.0, 0.0]), precision=6, suppress_small=True))
        [0. 1. 0.]
        """
        a = as_float_array(dq)
        if a.ndim < 1 or a.shape[-1] != 8:
            raise ValueError(f"from_dual_quaternion: expected shape (..., 8), got {a.shape}")
        qr, qd = a[..., :4], a[..., 4:]
        if not scalar_first:
            qr = np.roll(qr, 1, axis=-1)
            qd = np.roll(qd, 1, axis=-1)
        t = _tol_for(a.dtype, tol, "from_dual_quaternion")
        _refuse_infinite("from_dual_quaternion", (a, 1))
        with np.errstate(over="ignore", invalid="ignore"):  # huge entries: refused below
            nr = np.sqrt(K.dot4(qr, qr))
            dot = K.dot4(qr, qd)
            ortho = np.abs(dot) / (1.0 + np.sqrt(K.dot4(qd, qd)))
            dev = np.fmax(np.abs(nr - 1.0), ortho)
            bad = dev > t
        raise_at_worst(bad, dev, lambda w, at: (
            f"from_dual_quaternion: not a unit dual quaternion {at}; worst at index {w}: "
            f"|q_r| = {float(nr[w]):.6g}, q_r·q_d = {float(dot[w]):.3g} (need |q_r| = 1, "
            f"q_r·q_d = 0 within tol {t:g})"))
        qr = qr / nr[..., None]
        conj = qr * np.array([1, -1, -1, -1], dtype=qr.dtype)
        rho = 2.0 * _so3.quat_mul(qd, conj)[..., 1:]
        return cls._new(_so3.matrix_from_quat(qr), rho)

    @classmethod
    def from_quaternion_translation(cls: type[Displacement], quaternion: Any, translation: Any, *,  # type: ignore[misc]
                                    scalar_first: bool = True,
                                    tol: float | None = None) -> Displacement:
        """From unit quaternions (..., 4) and translations (..., 3): x ↦ Q x + ρ.

        ``scalar_first`` selects (w, x, y, z) (default; pytransform3d's "pq" order after
        the position) or (x, y, z, w) (scipy's default).

        NaN entries stay per element.

        Raises
        ------
        NotOrthogonalError
            If a quaternion's norm differs from 1 by more than ``tol``, or an entry
            is infinite.
        ValueError
            A ``tol`` that is not a finite number > 0.

        Examples
        --------
        >>> c = np.sqrt(0.5)  # 90° about z
        >>> R = dk.Displacement.from_quaternion_translation([c, 0.0, 0.0, c], [1.0, 2.0, 3.0])
        >>> print(np.array2string(R.apply([1.0, 0.0, 0.0]), precision=6, suppress_small=True))
        [1. 3. 3.]
        >>> dk.Displacement.from_quaternion_translation([0.0, 0.0, c, c], [1.0, 2.0, 3.0],
        ...                                          scalar_first=False).allclose(R)
        True
        """
        dt = result_dtype(quaternion, translation)
        q = as_float_array(quaternion, dt)
        rho = as_float_array(translation, dt)
        check_core_shape(q, (4,), "from_quaternion_translation: quaternion")
        check_core_shape(rho, (3,), "from_quaternion_translation: translation")
        if not scalar_first:
            q = np.roll(q, 1, axis=-1)
        t = _tol_for(dt, tol, "from_quaternion_translation")
        _refuse_infinite("from_quaternion_translation", (q, 1), (rho, 1))
        with np.errstate(over="ignore", invalid="ignore"):
            nq = np.sqrt(K.dot4(q, q))
            dq = np.abs(nq - 1.0)
            bad = dq > t
        raise_at_worst(bad, dq, lambda w, at: (
            f"from_quaternion_translation: not a unit quaternion {at}; worst at index {w}: "
            f"|q| = {float(nq[w]):.6g} (tol {t:g})"))
        return cls._new(_so3.matrix_from_quat(q / nq[..., None]), rho, copy=True)

    @classmethod
    def from_exp_coords(cls: type[Displacement], coords: Any) -> Displacement:  # type: ignore[misc]
        """From SE(3) exponential coordinates (ω, v), shape (..., 6): ``exp(ω + ε v)``.

        The layout of scipy's ``RigidTransform.from_exp_coords`` and of
        modern_robotics' ``se3ToVec``; the inverse of :meth:`as_exp_coords`.

        Examples
        --------
        >>> R = dk.Displacement.from_exp_coords([0.0, 0.0, np.pi / 2, 0.0, 0.0, 1.0])
        >>> print(np.array2string(R.as_matrix(), precision=6, suppress_small=True))  # 90°, 1 up
        [[ 0. -1.  0.  0.]
         [ 1.  0.  0.  0.]
         [ 0.  0.  1.  1.]
         [ 0.  0.  0.  1.]]
        >>> dk.Displacement.from_exp_coords([0, 0, 0, 1.0, 2.0, 3.0]).translation  # ω = 0: ρ = v
        array([1., 2., 3.])
        """
        x = as_float_array(coords)
        if x.ndim < 1 or x.shape[-1] != 6:
            raise ValueError(f"from_exp_coords: expected shape (..., 6), got {x.shape}")
        return cls.exp(DualVector._new(np.ascontiguousarray(x[..., :3]),
                                       np.ascontiguousarray(x[..., 3:])))

    @classmethod
    def from_scipy(cls: type[Displacement], transform: Any) -> Displacement:  # type: ignore[misc]
        """From a ``scipy.spatial.transform.RigidTransform`` (single or batched).

        Examples
        --------
        >>> from scipy.spatial.transform import RigidTransform, Rotation
        >>> rot = Rotation.from_euler("z", 90, degrees=True)
        >>> R = dk.Displacement.from_scipy(RigidTransform.from_components([1.0, 2.0, 3.0], rot))
        >>> print(np.array2string(R.apply([1.0, 0.0, 0.0]), precision=6, suppress_small=True))
        [1. 3. 3.]
        """
        try:
            m = transform.as_matrix()
        except AttributeError:
            raise TypeError(
                f"from_scipy: expected a scipy RigidTransform, got {type(transform).__name__}"
            ) from None
        return cls.from_matrix(m)

    def as_dual_quaternion(self: Displacement, *, scalar_first: bool = True) -> np.ndarray:  # type: ignore[misc]
        """Unit dual quaternions (q_r, q_d), shape (..., 8), canonical with w_r ≥ 0.

        q_d = ½ (0, ρ) q_r; see :meth:`from_dual_quaternion` for the layout.

        Examples
        --------
        >>> R = dk.Displacement.from_rotation_translation(np.eye(3), [1.0, 2.0, 3.0])
        >>> R.as_dual_quaternion()  # q_r = (1, 0, 0, 0), q_d = ½ (0, ρ)
        array([1. , 0. , 0. , 0. , 0. , 0.5, 1. , 1.5])
        >>> R.as_dual_quaternion(scalar_first=False)
        array([0. , 0. , 0. , 1. , 0.5, 1. , 1.5, 0. ])
        >>> dk.Displacement.from_dual_quaternion(R.as_dual_quaternion()) == R
        True
        """
        qr = _so3.quat_from_matrix(self._real)
        rho = self.translation
        t = np.concatenate([np.zeros_like(rho[..., :1]), rho], axis=-1)
        qd = 0.5 * _so3.quat_mul(t, qr)
        if not scalar_first:
            qr = np.roll(qr, -1, axis=-1)
            qd = np.roll(qd, -1, axis=-1)
        return np.concatenate([qr, qd], axis=-1)

    def as_quaternion_translation(self: Displacement, *, scalar_first: bool = True  # type: ignore[misc]
                                  ) -> tuple[np.ndarray, np.ndarray]:
        """(unit quaternions (..., 4) with w ≥ 0, translations (..., 3)).

        Examples
        --------
        >>> c = np.sqrt(0.5)  # -q is the same rotation (90° about z) as q
        >>> R = dk.Displacement.from_quaternion_translation([-c, 0.0, 0.0, -c], [1.0, 2.0, 3.0])
        >>> q, t = R.as_quaternion_translation()
        >>> bool(np.allclose(q, [c, 0.0, 0.0, c])), t  # returned with w ≥ 0
        (True, array([1., 2., 3.]))
        """
        q = _so3.quat_from_matrix(self._real)
        if not scalar_first:
            q = np.roll(q, -1, axis=-1)
        return q, np.array(self.translation)

    def as_exp_coords(self: Displacement) -> np.ndarray:  # type: ignore[misc]
        """SE(3) exponential coordinates (ω, v) = log, shape (..., 6) (scipy's layout).

        Examples
        --------
        >>> dk.Displacement.from_rotation_translation(np.eye(3), [1.0, 2.0, 3.0]).as_exp_coords()
        array([0., 0., 0., 1., 2., 3.])
        >>> R = dk.Displacement.from_exp_coords([0.0, 0.0, 0.5, 0.0, 0.0, 1.0])
        >>> print(np.array2string(R.as_exp_coords(), precision=6, suppress_small=True))
        [0.  0.  0.5 0.  0.  1. ]
        """
        psi = self.log()
        return np.concatenate([psi.real, psi.dual], axis=-1)

    def as_scipy(self: Displacement) -> Any:  # type: ignore[misc]
        """The same displacements as a ``scipy.spatial.transform.RigidTransform`` (scipy ≥ 1.16).

        Examples
        --------
        >>> tf = dk.Displacement.from_rotation_translation(np.eye(3), [1.0, 2.0, 3.0]).as_scipy()
        >>> type(tf).__name__, tf.apply([0.0, 0.0, 0.0])
        ('RigidTransform', array([1., 2., 3.]))
        >>> dk.Displacement.identity(4).as_scipy().single
        False
        """
        try:
            from scipy.spatial.transform import RigidTransform
        except ImportError as exc:  # pragma: no cover - scipy < 1.16
            raise ImportError("as_scipy needs scipy >= 1.16 (RigidTransform)") from exc
        return RigidTransform.from_matrix(self.as_matrix())
