"""Rigid motion: velocity and acceleration dual tensors, twists, the instantaneous screw axis.

Seed section 5, eq. 32–38, Theorem 7.  A motion is a time-dependent
displacement R(t) = Q(t) + ε ρ̃(t) Q(t).  A line attached to the body moves
as h(t) = R(t) h0, so dh/dt = Φ h with the *velocity dual
tensor*

    Φ = Ṙ Rᵀ = ω̃ + ε ṽ,

skew, whose vector Φ.vect() = ω + ε v is the (spatial) twist: ω is the
angular velocity and v = ρ̇ − ω × ρ the velocity of the body point that is at
the origin.  Theorem 1 on the twist gives the instantaneous screw axis (ISA).
The acceleration dual tensor is Ψ = R̈ Rᵀ = Φ̇ + Φ².

Time derivatives of a displacement are plain :class:`~dualkin.DualTensor`
objects: Ṙ = Q̇ + ε d/dt(ρ̃ Q) (build one with :func:`displacement_rate`).
Sampled motion is differentiated on the group by :func:`twists_from_displacements`.

Conventions
-----------
Spatial twist ω + ε v: both vectors in the fixed (world) frame, v the velocity
of the body point at the world origin (modern_robotics' spatial twist
[V_s] = Ṫ T⁻¹).  Body twist ω_b + ε v_b = R⁻¹ (ω + ε v): ω_b = Qᵀω and
v_b = Qᵀρ̇, the velocity of the body-frame origin, both in body coordinates
(modern_robotics' [V_b] = T⁻¹ Ṫ).  Spatial = R @ body (the adjoint).
"""


from typing import Any, Literal

import numpy as np

from .. import _kernels as K
from .._base import as_float_array, result_dtype
from ..algebra.tensor import DualTensor
from ..algebra.vector import DualVector
from .displacement import Displacement
from .screw import InstantaneousScrew

__all__ = [
    "acceleration_tensor",
    "acceleration_tensor_from_velocity",
    "body_to_spatial",
    "body_twist",
    "displacement_acceleration",
    "displacement_rate",
    "instantaneous_screw",
    "point_acceleration",
    "point_velocity",
    "spatial_to_body",
    "spatial_twist",
    "velocity_tensor",
]

Frame = Literal["spatial", "body"]


# ----------------------------------------------------------------- helpers
def _as_displacement(R: Any, name: str = "R") -> Displacement:
    if isinstance(R, Displacement):
        return R
    if isinstance(R, DualTensor):
        return Displacement.from_tensor(R)
    raise TypeError(f"{name} must be a Displacement (or a DualTensor), got {type(R).__name__}")


def _as_tensor(T: Any, name: str) -> DualTensor:
    if not isinstance(T, DualTensor):
        raise TypeError(f"{name} must be a DualTensor, got {type(T).__name__}")
    return T


def _as_twist(twist: Any, name: str = "twist") -> DualVector:
    if not isinstance(twist, DualVector):
        raise TypeError(f"{name} must be a DualVector (ω + ε v), got {type(twist).__name__}")
    return twist


def _as_points(points: Any, like: np.ndarray, name: str) -> np.ndarray:
    p = as_float_array(points, result_dtype(like, points))
    if p.ndim < 1 or p.shape[-1] != 3:
        raise ValueError(f"{name}: points must have shape (..., 3), got {p.shape}")
    return p


def _vec(a: Any, name: str, like: np.ndarray) -> np.ndarray:
    a = as_float_array(a, result_dtype(like, a))
    if a.ndim < 1 or a.shape[-1] != 3:
        raise ValueError(f"{name} must have shape (..., 3), got {a.shape}")
    return a


def _mat(a: Any, name: str, like: np.ndarray) -> np.ndarray:
    a = as_float_array(a, result_dtype(like, a))
    if a.ndim < 2 or a.shape[-2:] != (3, 3):
        raise ValueError(f"{name} must have shape (..., 3, 3), got {a.shape}")
    return a


def _product_transposed(A: DualTensor, R: Displacement) -> DualTensor:
    """A Rᵀ for a dual tensor A and a displacement R (Rᵀ = Qᵀ + ε (ρ̃Q)ᵀ)."""
    Qt = np.swapaxes(R.rotation, -1, -2)
    Dt = np.swapaxes(R.dual, -1, -2)
    return DualTensor._new(K.matmul(A.real, Qt), K.matmul(A.real, Dt) + K.matmul(A.dual, Qt))


# ------------------------------------------------------ derivatives of R(t)
def displacement_rate(R: Displacement, rotation_rate: Any, translation_rate: Any) -> DualTensor:
    """Ṙ = Q̇ + ε (ρ̇̃ Q + ρ̃ Q̇), the time derivative of R = Q + ε ρ̃ Q.

    Parameters
    ----------
    R : Displacement, shape (...)
        The displacement x ↦ Q x + ρ at the instant.
    rotation_rate : array_like, shape (..., 3, 3)
        Q̇ (for a 4×4 derivative Ṫ: ``Tdot[..., :3, :3]``).
    translation_rate : array_like, shape (..., 3)
        ρ̇ (``Tdot[..., :3, 3]``).

    Returns
    -------
    DualTensor, shape (...)
        Batch shapes broadcast.

    Examples
    --------
    A body turning at 1 rad/s about z, its origin at (1, 0, 0) at rest:

    >>> R = Displacement.from_rotation_translation(np.eye(3), [1.0, 0.0, 0.0])
    >>> Qdot = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    >>> R_dot = displacement_rate(R, Qdot, [0.0, 0.0, 0.0])
    >>> spatial_twist(R, R_dot)        # ω = e_z, v = ρ̇ − ω × ρ = (0, −1, 0)
    DualVector(real=[0., 0., 1.], dual=[ 0., -1.,  0.])
    """
    R = _as_displacement(R)
    Qd = _mat(rotation_rate, "rotation_rate", R.rotation)
    rd = _vec(translation_rate, "translation_rate", R.rotation)
    dual = K.matmul(K.skew(rd), R.rotation) + K.matmul(K.skew(R.translation), Qd)
    return DualTensor._new(*np.broadcast_arrays(Qd, dual))


def displacement_acceleration(R: Displacement, rotation_rate: Any, translation_rate: Any,
                              rotation_accel: Any, translation_accel: Any) -> DualTensor:
    """R̈ = Q̈ + ε (ρ̈̃ Q + 2 ρ̇̃ Q̇ + ρ̃ Q̈), the second time derivative of R = Q + ε ρ̃ Q.

    Parameters
    ----------
    R : Displacement, shape (...)
    rotation_rate, rotation_accel : array_like, shape (..., 3, 3)
        Q̇ and Q̈.
    translation_rate, translation_accel : array_like, shape (..., 3)
        ρ̇ and ρ̈.

    Returns
    -------
    DualTensor, shape (...)

    Examples
    --------
    >>> R = Displacement.identity()
    >>> Z = np.zeros((3, 3))
    >>> R_ddot = displacement_acceleration(R, Z, [0, 0, 0], Z, [0.0, 0.0, -9.81])
    >>> float(R_ddot.dual[1, 0]), float(R_ddot.dual[0, 1])       # ρ̈̃
    (-9.81, 9.81)
    """
    R = _as_displacement(R)
    like = R.rotation
    Qd = _mat(rotation_rate, "rotation_rate", like)
    rd = _vec(translation_rate, "translation_rate", like)
    Qdd = _mat(rotation_accel, "rotation_accel", like)
    rdd = _vec(translation_accel, "translation_accel", like)
    dual = (K.matmul(K.skew(rdd), R.rotation) + 2.0 * K.matmul(K.skew(rd), Qd)
            + K.matmul(K.skew(R.translation), Qdd))
    return DualTensor._new(*np.broadcast_arrays(Qdd, dual))


# ----------------------------------------------------------------- velocity
def velocity_tensor(R: Displacement, R_dot: DualTensor) -> DualTensor:
    """The velocity dual tensor Φ = Ṙ Rᵀ = ω̃ + ε ṽ (seed eq. 32–34).

    Parameters
    ----------
    R : Displacement, shape (...)
        The displacement at the instant (a proper orthogonal DualTensor is
        accepted and checked).
    R_dot : DualTensor, shape (...)
        Its time derivative Q̇ + ε d/dt(ρ̃ Q) (see :func:`displacement_rate`).

    Returns
    -------
    DualTensor, shape (...)
        Φ, skew when R_dot is a true derivative of R.  It is returned as
        computed (not projected): ``Phi.vect()`` — the axial vector of its
        skew part — is the spatial twist ω + ε v with ω the angular velocity
        and v = ρ̇ − ω × ρ the velocity of the body point at the origin
        (modern_robotics' spatial twist of Ṫ T⁻¹).

    Examples
    --------
    A constant screw motion R(t) = exp(t ξ) has Ṙ = ξ̃ R and Φ = ξ̃:

    >>> from dualkin.algebra import spin
    >>> xi = DualVector([0.0, 0.0, 2.0], [1.0, 0.0, 0.5])
    >>> R = Displacement.exp(xi * 0.3)
    >>> Phi = velocity_tensor(R, spin(xi) @ R)
    >>> Phi.vect().allclose(xi)
    True
    """
    R = _as_displacement(R)
    return _product_transposed(_as_tensor(R_dot, "R_dot"), R)


def spatial_twist(R: Displacement, R_dot: DualTensor) -> DualVector:
    """The spatial twist ω + ε v = vect(Ṙ Rᵀ), shape (...).

    ω is the angular velocity and v = ρ̇ − ω × ρ the velocity of the body
    point at the origin, both in the fixed frame.  Equals
    ``velocity_tensor(R, R_dot).vect()``.

    Examples
    --------
    >>> R = Displacement.from_rotation_translation(np.eye(3), [0.0, 0.0, 1.0])
    >>> spatial_twist(R, displacement_rate(R, np.zeros((3, 3)), [2.0, 0.0, 0.0]))
    DualVector(real=[0., 0., 0.], dual=[2., 0., 0.])
    """
    return velocity_tensor(R, R_dot).vect()


def body_twist(R: Displacement, R_dot: DualTensor) -> DualVector:
    """The body twist ω_b + ε v_b = vect(Rᵀ Ṙ), shape (...).

    Convention: ω_b = Qᵀ ω is the angular velocity and v_b = Qᵀ ρ̇ the
    velocity of the origin of the body frame, both expressed in body
    coordinates (modern_robotics' body twist of T⁻¹ Ṫ).  It is the spatial
    twist seen from the body: ``body_twist = spatial_to_body(R, spatial_twist)``.

    Parameters
    ----------
    R : Displacement, shape (...)
    R_dot : DualTensor, shape (...)

    Examples
    --------
    A body at x = 1 turning about the world z axis at 1 rad/s: its origin
    moves at 1 along the body's y axis.

    >>> R = Displacement.from_rotation_translation(np.eye(3), [1.0, 0.0, 0.0])
    >>> Qdot = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    >>> body_twist(R, displacement_rate(R, Qdot, [0.0, 1.0, 0.0]))
    DualVector(real=[0., 0., 1.], dual=[0., 1., 0.])
    """
    R = _as_displacement(R)
    Rd = _as_tensor(R_dot, "R_dot")
    Qt = np.swapaxes(R.rotation, -1, -2)
    Dt = np.swapaxes(R.dual, -1, -2)
    M = DualTensor._new(K.matmul(Qt, Rd.real), K.matmul(Qt, Rd.dual) + K.matmul(Dt, Rd.real))
    return M.vect()


def spatial_to_body(R: Displacement, twist: DualVector) -> DualVector:
    """A spatial twist seen in the body frame: R⁻¹ @ twist (the inverse adjoint).

    Parameters
    ----------
    R : Displacement, shape (...)
        The pose of the body.
    twist : DualVector, shape (...)
        ω + ε v in the fixed frame (v at the world origin).

    Returns
    -------
    DualVector, shape (...)
        Qᵀ ω + ε Qᵀ(v + ρ × ω).

    Examples
    --------
    >>> R = Displacement.from_rotation_translation(np.eye(3), [1.0, 0.0, 0.0])
    >>> spatial_to_body(R, DualVector([0.0, 0.0, 1.0], [0.0, -1.0, 0.0]))
    DualVector(real=[0., 0., 1.], dual=[0., 0., 0.])
    """
    return _as_displacement(R).inv() @ _as_twist(twist)


def body_to_spatial(R: Displacement, twist: DualVector) -> DualVector:
    """A body twist seen in the fixed frame: R @ twist (the adjoint).

    Q ω_b + ε (Q v_b + ρ × Q ω_b), shape (...).

    Examples
    --------
    >>> R = Displacement.from_rotation_translation(np.eye(3), [1.0, 0.0, 0.0])
    >>> body_to_spatial(R, DualVector([0.0, 0.0, 1.0], [0.0, 0.0, 0.0]))
    DualVector(real=[0., 0., 1.], dual=[ 0., -1.,  0.])
    """
    return _as_displacement(R) @ _as_twist(twist)


def point_velocity(twist: DualVector, points: Any) -> np.ndarray:
    """Velocity v + ω × p of the body points at positions ``points``.

    Parameters
    ----------
    twist : DualVector, shape (...)
        Spatial twist ω + ε v.
    points : array_like, shape (..., 3)
        Current (world) positions; broadcast against the twist's batch shape.
        For ``n`` points per twist, pass shape ``batch + (n, 3)`` and the twist
        as ``twist.reshape(twist.shape + (1,))``.

    Returns
    -------
    ndarray, shape (..., 3)

    Examples
    --------
    >>> w = DualVector([0.0, 0.0, 1.0], [0.0, 0.0, 0.0])
    >>> point_velocity(w, [[1.0, 0.0, 0.0], [0.0, 2.0, 0.0]])
    array([[ 0.,  1.,  0.],
           [-2.,  0.,  0.]])
    """
    tw = _as_twist(twist)
    p = _as_points(points, tw.real, "point_velocity")
    return tw.dual + K.cross(tw.real, p)


# -------------------------------------------------------------------- ISA
def instantaneous_screw(twist: DualVector) -> InstantaneousScrew:
    """The instantaneous screw axis (ISA) of twists ω + ε v (Theorem 1 on the twist).

    Where ω ≠ 0: direction u = ω/‖ω‖, moment ω×(v×ω)/‖ω‖³ (so the axis point
    closest to the origin is ω×v/‖ω‖²), ``angular_speed`` ‖ω‖,
    ``sliding_speed`` (v·ω)/‖ω‖ (signed, along u) and ``pitch``
    (v·ω)/‖ω‖² (signed).  Body points on the axis move along it at
    ``sliding_speed``; every other point also turns about it.

    Where ω = 0 exactly (``is_translation``): direction v/‖v‖, the axis
    through the origin (moment 0), sliding speed ‖v‖, pitch +inf.  Where the
    twist is zero (``is_rest``): speeds 0, axis and pitch NaN.  A NaN twist
    gives NaN everywhere.  Tiny ω is never rounded to a translation: its axis
    is far away, as it should be.

    Parameters
    ----------
    twist : DualVector, shape (...)
        Spatial twist ω + ε v (for a body twist the axis comes out in body
        coordinates).

    Returns
    -------
    InstantaneousScrew, shape (...)

    Examples
    --------
    Spinning at 2 rad/s about the vertical line through (1, 0, 0) while
    rising at 0.5:

    >>> twist = DualVector([0.0, 0.0, 2.0], [0.0, -2.0, 0.5])
    >>> isa = instantaneous_screw(twist)
    >>> isa.direction, isa.point
    (array([0., 0., 1.]), array([1., 0., 0.]))
    >>> float(isa.angular_speed), float(isa.sliding_speed), float(isa.pitch)
    (2.0, 0.5, 0.25)
    >>> bool(instantaneous_screw(DualVector([0.0, 0.0, 0.0], [0.0, 3.0, 0.0])).is_translation)
    True
    """
    tw = _as_twist(twist)
    w, v = tw.real, tw.dual
    n = K.norm(w)
    rot = n > 0
    safe = np.where(rot, n, 1.0)
    u_rot = w / safe[..., None]
    moment_rot = K.cross(u_rot, K.cross(v, u_rot)) / safe[..., None]
    slide_rot = K.dot(v, u_rot)
    nv = K.norm(v)
    with np.errstate(invalid="ignore", divide="ignore"):
        u_tr = v / nv[..., None]  # NaN at rest
    r3 = rot[..., None]
    u = np.where(r3, u_rot, u_tr)
    u0 = np.where(r3, moment_rot, np.where(np.isnan(u_tr), np.nan, 0.0))
    slide = np.where(rot, slide_rot, nv)
    bad = tw.isnan()
    if np.any(bad):
        u = np.where(bad[..., None], np.nan, u)
        u0 = np.where(bad[..., None], np.nan, u0)
        slide = np.where(bad, np.nan, slide)
        n = np.where(bad, np.nan, n)
    dt = tw.dtype
    return InstantaneousScrew._new(u.astype(dt), u0.astype(dt), n.astype(dt), slide.astype(dt))


# ------------------------------------------------------------ acceleration
def acceleration_tensor(R: Displacement, R_ddot: DualTensor) -> DualTensor:
    """The acceleration dual tensor Ψ = R̈ Rᵀ, shape (...).

    Ψ = Φ̇ + Φ²: its real part is Q̈ Qᵀ = α̃ + ω̃² (α = ω̇ the angular
    acceleration), ``Psi.vect()`` is the twist rate α + ε v̇ (Φ² is
    symmetric), and with the twist it gives the acceleration of every body
    point (:func:`point_acceleration`).

    Parameters
    ----------
    R : Displacement, shape (...)
    R_ddot : DualTensor, shape (...)
        Q̈ + ε d²/dt²(ρ̃ Q) (see :func:`displacement_acceleration`).

    Examples
    --------
    Uniform rotation about z: Ψ = Φ² = ω̃², the centripetal term.

    >>> from dualkin.algebra import spin
    >>> xi = DualVector([0.0, 0.0, 1.0], [0.0, 0.0, 0.0])
    >>> R = Displacement.exp(xi * 0.7)
    >>> Psi = acceleration_tensor(R, spin(xi) @ spin(xi) @ R)
    >>> bool(np.allclose(Psi.real, [[-1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 0.0]]))
    True
    """
    R = _as_displacement(R)
    return _product_transposed(_as_tensor(R_ddot, "R_ddot"), R)


def acceleration_tensor_from_velocity(Phi: DualTensor, Phi_dot: DualTensor) -> DualTensor:
    """Ψ = Φ̇ + Φ² from the velocity dual tensor and its time derivative, shape (...).

    Examples
    --------
    >>> from dualkin.algebra import spin
    >>> Phi = spin(DualVector([0.0, 0.0, 1.0], [1.0, 0.0, 0.0]))
    >>> Psi = acceleration_tensor_from_velocity(Phi, spin(DualVector([0.0, 0.0, 0.0])))
    >>> Psi.vect()                                   # the twist rate is 0
    DualVector(real=[0., 0., 0.], dual=[0., 0., 0.])
    """
    Phi = _as_tensor(Phi, "Phi")
    Phi_dot = _as_tensor(Phi_dot, "Phi_dot")
    return Phi_dot + Phi @ Phi


def point_acceleration(Psi: DualTensor, twist: DualVector, points: Any) -> np.ndarray:
    """Acceleration of the body points at positions ``points``.

    With x(t) = Q x0 + ρ, ẍ = Q̈Qᵀ(x − ρ) + ρ̈.  In terms of Ψ = R̈Rᵀ and the
    twist ω + ε v:

        ẍ = Re(Ψ) x + a0,   a0 = Du(vect Ψ) + ω × v,

    where Re(Ψ) = Q̈Qᵀ = α̃ + ω̃², Du(vect Ψ) = v̇, and a0 = ρ̈ − Q̈Qᵀρ is the
    acceleration of the body point at the origin.  (The term ω × v is why
    the twist is needed: Ψ alone fixes it only through an eigen-decomposition
    of its symmetric part, which fails as ω → 0.)

    Parameters
    ----------
    Psi : DualTensor, shape (...)
        The acceleration dual tensor (:func:`acceleration_tensor`).
    twist : DualVector, shape (...)
        The spatial twist at the same instant.
    points : array_like, shape (..., 3)
        Current (world) positions of the body points; batch shapes broadcast.

    Returns
    -------
    ndarray, shape (..., 3)

    Examples
    --------
    Uniform rotation at 2 rad/s about z: the centripetal acceleration −ω² p.

    >>> from dualkin.algebra import spin
    >>> twist = DualVector([0.0, 0.0, 2.0], [0.0, 0.0, 0.0])
    >>> Psi = spin(twist) @ spin(twist)
    >>> point_acceleration(Psi, twist, [1.0, 0.0, 0.0]) + 0.0
    array([-4.,  0.,  0.])
    """
    Psi = _as_tensor(Psi, "Psi")
    tw = _as_twist(twist)
    p = _as_points(points, Psi.real, "point_acceleration")
    a0 = K.vee(Psi.dual) + K.cross(tw.real, tw.dual)
    return K.matvec(Psi.real, p) + a0


