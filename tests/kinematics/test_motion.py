"""Motion: velocity/acceleration tensors, twists, ISA, twists from samples (docs/theory.md,
seed eq. 32–38).

Reference values come from analytic motions written with 4×4 matrices and
``scipy.linalg.expm``, from modern_robotics (spatial twist [Ṫ T⁻¹], body
twist [T⁻¹ Ṫ]) and from finite differences of point trajectories — never
from the library's own motion code.
"""

from __future__ import annotations

import numpy as np
import pytest

import dualkin as dk
from strategies import assert_close, over_shapes

mr = pytest.importorskip("modern_robotics")
expm = pytest.importorskip("scipy.linalg").expm

# ----------------------------------------------------------------- helpers


def se3(w, v):
    """4×4 se(3) matrices [[w̃, v], [0, 0]] of shape (..., 4, 4)."""
    w, v = np.asarray(w, float), np.asarray(v, float)
    out = np.zeros(np.broadcast_shapes(w.shape, v.shape)[:-1] + (4, 4))
    out[..., 0, 1], out[..., 0, 2], out[..., 1, 2] = -w[..., 2], w[..., 1], -w[..., 0]
    out[..., 1, 0], out[..., 2, 0], out[..., 2, 1] = w[..., 2], -w[..., 1], w[..., 0]
    out[..., :3, 3] = v
    return out


def hat(a):
    a = np.asarray(a, float)
    out = np.zeros(a.shape[:-1] + (3, 3))
    out[..., 0, 1], out[..., 0, 2], out[..., 1, 2] = -a[..., 2], a[..., 1], -a[..., 0]
    out[..., 1, 0], out[..., 2, 0], out[..., 2, 1] = a[..., 2], -a[..., 1], a[..., 0]
    return out


class TwoScrewMotion:
    """T(t) = expm(f(t) X1) expm(g(t) X2) T0 with f = sin(2t) + t, g = t²/2 − cos t.

    Ṫ and T̈ are exact (X commutes with expm(X)); everything is batched over
    the parameters' shape.
    """

    def __init__(self, rng, shape, scale=1.0):
        self.shape = shape
        self.X1 = se3(rng.normal(size=shape + (3,)), scale * rng.normal(size=shape + (3,)))
        self.X2 = se3(rng.normal(size=shape + (3,)), scale * rng.normal(size=shape + (3,)))
        self.T0 = dk.Displacement.random(rng, shape, translation_scale=scale).as_matrix()

    @staticmethod
    def fg(t):
        f = (np.sin(2 * t) + t, 2 * np.cos(2 * t) + 1, -4 * np.sin(2 * t))
        g = (0.5 * t * t - np.cos(t), t + np.sin(t), 1 + np.cos(t))
        return f, g

    def T(self, t):
        (f, _, _), (g, _, _) = self.fg(t)
        return expm(f * self.X1) @ expm(g * self.X2) @ self.T0

    def derivatives(self, t):
        (f, fd, fdd), (g, gd, gdd) = self.fg(t)
        E1, E2 = expm(f * self.X1), expm(g * self.X2)
        X1, X2, T0 = self.X1, self.X2, self.T0
        T = E1 @ E2 @ T0
        Td = (fd * X1 @ E1 @ E2 + gd * E1 @ X2 @ E2) @ T0
        Tdd = (fdd * X1 @ E1 @ E2 + fd * fd * X1 @ X1 @ E1 @ E2 + 2 * fd * gd * X1 @ E1 @ X2 @ E2
               + gdd * E1 @ X2 @ E2 + gd * gd * E1 @ X2 @ X2 @ E2) @ T0
        return T, Td, Tdd

    def dk_at(self, t):
        """(R, R_dot, R_ddot) built with the library's helpers from the exact 4×4 derivatives."""
        T, Td, Tdd = self.derivatives(t)
        R = dk.Displacement.from_matrix(T)
        Rd = dk.kinematics.displacement_rate(R, Td[..., :3, :3], Td[..., :3, 3])
        Rdd = dk.kinematics.displacement_acceleration(R, Td[..., :3, :3], Td[..., :3, 3],
                                           Tdd[..., :3, :3], Tdd[..., :3, 3])
        return R, Rd, Rdd


def mr_twists(T, Td):
    """modern_robotics' spatial and body twists, (ω, v) each of shape (..., 3), by a loop."""
    shape = T.shape[:-2]
    Vs = np.empty(shape + (6,))
    Vb = np.empty(shape + (6,))
    for i in np.ndindex(shape):
        Vs[i] = mr.se3ToVec(Td[i] @ mr.TransInv(T[i]))
        Vb[i] = mr.se3ToVec(mr.TransInv(T[i]) @ Td[i])
    return (Vs[..., :3], Vs[..., 3:]), (Vb[..., :3], Vb[..., 3:])


def stencil2(fun, t, d):
    """Fourth-order central second derivative of fun at t (fun returns arrays)."""
    return (-fun(t + 2 * d) + 16 * fun(t + d) - 30 * fun(t) + 16 * fun(t - d)
            - fun(t - 2 * d)) / (12 * d * d)


def stencil1(fun, t, d):
    """Fourth-order central first derivative."""
    return (-fun(t + 2 * d) + 8 * fun(t + d) - 8 * fun(t - d) + fun(t - 2 * d)) / (12 * d)


def rms(x):
    return float(np.sqrt(np.mean(np.sum(np.asarray(x) ** 2, axis=-1))))


# ------------------------------------------------------ velocity tensor, twists
@over_shapes
def test_velocity_tensor_matches_modern_robotics(shape, rng):
    m = TwoScrewMotion(rng, shape, scale=2.0)
    t = 0.37
    T, Td, _ = m.derivatives(t)
    R, Rd, _ = m.dk_at(t)
    Phi = dk.kinematics.velocity_tensor(R, Rd)
    assert isinstance(Phi, dk.DualTensor) and Phi.shape == shape
    (ws, vs), (wb, vb) = mr_twists(T, Td)
    ref = 1 + np.abs(ws).max() + np.abs(vs).max()
    # Φ is skew: ω̃ + ε ṽ
    assert_close(Phi.real, -np.swapaxes(Phi.real, -1, -2), ref, 1e-13, "Re Φ skew")
    assert_close(Phi.dual, -np.swapaxes(Phi.dual, -1, -2), ref, 1e-13, "Du Φ skew")
    assert_close(Phi.real, hat(ws), ref, 1e-13, "Re Φ = ω̃")
    assert_close(Phi.dual, hat(vs), ref, 1e-13, "Du Φ = ṽ")
    tw = dk.kinematics.spatial_twist(R, Rd)
    assert_close(tw.real, ws, ref, 1e-13, "ω")
    assert_close(tw.dual, vs, ref, 1e-13, "v")
    # v = ρ̇ − ω × ρ, the velocity of the body point at the origin
    assert_close(tw.dual, Td[..., :3, 3] - np.cross(ws, T[..., :3, 3]), ref, 1e-13, "ρ̇ − ω×ρ")
    bt = dk.kinematics.body_twist(R, Rd)
    assert bt.shape == shape
    assert_close(bt.real, wb, ref, 1e-13, "ω_b")
    assert_close(bt.dual, vb, ref, 1e-13, "v_b")
    assert_close(bt.dual, np.einsum("...ji,...j->...i", T[..., :3, :3], Td[..., :3, 3]),
                 ref, 1e-13, "v_b = Qᵀρ̇")
    # adjoint: spatial = R @ body, and back
    s2 = dk.kinematics.body_to_spatial(R, bt)
    assert_close(s2.real, ws, ref, 1e-13, "R @ body (ω)")
    assert_close(s2.dual, vs, ref, 1e-13, "R @ body (v)")
    b2 = dk.kinematics.spatial_to_body(R, tw)
    assert_close(b2.real, wb, ref, 1e-13, "R⁻¹ @ spatial (ω)")
    assert_close(b2.dual, vb, ref, 1e-13, "R⁻¹ @ spatial (v)")


def test_displacement_rate_is_derivative_of_dual_part(rng):
    """Du(Ṙ) = d/dt(ρ̃Q), checked by a finite difference of the library-free dual part."""
    m = TwoScrewMotion(rng, (4,))
    t = 0.81

    def dual_part(s):
        T = m.T(s)
        return hat(T[..., :3, 3]) @ T[..., :3, :3]

    _, Rd, Rdd = m.dk_at(t)
    want = stencil1(dual_part, t, 1e-3)
    assert_close(Rd.dual, want, 1 + np.abs(want).max(), 1e-9, "d/dt(ρ̃Q)")
    want2 = stencil2(dual_part, t, 1e-3)
    assert_close(Rdd.dual, want2, 1 + np.abs(want2).max(), 1e-7, "d²/dt²(ρ̃Q)")
    assert_close(Rd.real, m.derivatives(t)[1][..., :3, :3], 1.0, 1e-15, "Re Ṙ = Q̇")


def test_velocity_tensor_accepts_dual_tensor_and_checks_types(rng):
    m = TwoScrewMotion(rng, ())
    R, Rd, _ = m.dk_at(0.2)
    plain = dk.DualTensor(R.real, R.dual)
    assert dk.kinematics.velocity_tensor(plain, Rd).allclose(dk.kinematics.velocity_tensor(R, Rd),
                                                             1e-13, 1e-13)
    with pytest.raises(TypeError, match="R_dot"):
        dk.kinematics.velocity_tensor(R, Rd.real)
    with pytest.raises(TypeError, match="Displacement"):
        dk.kinematics.velocity_tensor(R.as_matrix(), Rd)
    with pytest.raises(TypeError, match="DualVector"):
        dk.kinematics.point_velocity(np.zeros(6), np.zeros(3))
    with pytest.raises(ValueError, match=r"\(\.\.\., 3\)"):
        dk.kinematics.point_velocity(dk.DualVector(np.zeros(3)), np.zeros(2))


@over_shapes
def test_point_velocity_matches_trajectory(shape, rng):
    m = TwoScrewMotion(rng, shape)
    t = 0.6
    x0 = rng.normal(size=shape + (5, 3))  # five body points per pose, body coordinates

    def x(s):
        T = m.T(s)
        return np.einsum("...ij,...nj->...ni", T[..., :3, :3], x0) + T[..., None, :3, 3]

    R, Rd, _ = m.dk_at(t)
    tw = dk.kinematics.spatial_twist(R, Rd)
    got = dk.kinematics.point_velocity(tw.reshape(shape + (1,)), x(t))
    assert got.shape == shape + (5, 3)
    want = stencil1(x, t, 1e-3)
    assert_close(got, want, 1 + np.abs(want).max(), 1e-9, "ẋ = v + ω × x")


# --------------------------------------------------------------- accelerations
@over_shapes
def test_acceleration_tensor_both_ways_and_point_acceleration(shape, rng):
    m = TwoScrewMotion(rng, shape)
    t = 0.45
    R, Rd, Rdd = m.dk_at(t)
    Psi = dk.kinematics.acceleration_tensor(R, Rdd)
    assert isinstance(Psi, dk.DualTensor) and Psi.shape == shape

    # Ψ = Φ̇ + Φ², with Φ̇ from a finite difference of Φ(t)
    def phi(s):
        Rs, Rds, _ = m.dk_at(s)
        P = dk.kinematics.velocity_tensor(Rs, Rds)
        return np.stack([P.real, P.dual])

    Pd = stencil1(phi, t, 1e-3)
    Phi = dk.kinematics.velocity_tensor(R, Rd)
    Psi2 = dk.kinematics.acceleration_tensor_from_velocity(Phi, dk.DualTensor(Pd[0], Pd[1]))
    ref = 1 + np.abs(Psi.real).max() + np.abs(Psi.dual).max()
    assert_close(Psi2.real, Psi.real, ref, 1e-9, "Re(Φ̇ + Φ²) = Re R̈Rᵀ")
    assert_close(Psi2.dual, Psi.dual, ref, 1e-9, "Du(Φ̇ + Φ²) = Du R̈Rᵀ")
    # vect Ψ is the twist rate (Φ² is symmetric)
    assert_close(Psi.vect().real, dk.DualTensor(Pd[0], Pd[1]).vect().real, ref, 1e-9, "α")
    assert_close(Psi.vect().dual, dk.DualTensor(Pd[0], Pd[1]).vect().dual, ref, 1e-9, "v̇")

    # accelerations of body points vs the trajectories x(t) = Q x0 + ρ
    x0 = rng.normal(size=shape + (4, 3))

    def x(s):
        T = m.T(s)
        return np.einsum("...ij,...nj->...ni", T[..., :3, :3], x0) + T[..., None, :3, 3]

    got = dk.kinematics.point_acceleration(Psi.reshape(shape + (1,)),
                                           Phi.vect().reshape(shape + (1,)), x(t))
    assert got.shape == shape + (4, 3)
    want = stencil2(x, t, 1e-3)
    assert_close(got, want, 1 + np.abs(want).max(), 1e-7, "ẍ from Ψ")


# ---------------------------------------------------------------- analytic motions
def test_constant_screw_motion():
    """R(t) = exp(t ξ): the ISA is the screw axis, pitch d/α, at every t."""
    p, u = np.array([0.3, -1.2, 0.5]), np.array([1.0, 2.0, -2.0]) / 3.0
    alpha, d = 1.7, -0.4  # rad/s and length/s
    xi = dk.DualVector(alpha * u, d * u + alpha * np.cross(p, u))
    t = np.array([0.0, 0.3, 1.1, 2.5])
    R = dk.Displacement.exp(xi * t)
    Rd = dk.dual.spin(xi) @ R  # Ṙ = ξ̃ R
    tw = dk.kinematics.spatial_twist(R, Rd)
    assert_close(tw.real, np.broadcast_to(xi.real, (4, 3)), 1.0, 1e-14, "ω")
    assert_close(tw.dual, np.broadcast_to(xi.dual, (4, 3)), 1.0, 1e-14, "v")
    isa = dk.kinematics.instantaneous_screw(tw)
    foot = p - np.dot(p, u) * u  # point of the axis closest to the origin
    assert_close(isa.direction, np.broadcast_to(u, (4, 3)), 1.0, 1e-14, "direction")
    assert_close(isa.point, np.broadcast_to(foot, (4, 3)), 1.0, 1e-14, "point")
    assert_close(isa.pitch, np.full(4, d / alpha), 1.0, 1e-14, "pitch")
    assert_close(isa.angular_speed, np.full(4, alpha), 1.0, 1e-14, "‖ω‖")
    assert_close(isa.sliding_speed, np.full(4, d), 1.0, 1e-14, "sliding speed")
    # same axis as the finite screw of R(t) for t > 0
    s = R[1:].screw()
    assert_close(s.point, isa.point[1:], 1.0, 1e-12, "finite screw axis")
    # sampled: recovered exactly
    tt = np.cumsum(np.r_[0.0, np.tile([0.01, 0.025, 0.004], 10)])
    est = dk.kinematics.twists_from_displacements(dk.Displacement.exp(xi * tt), tt)
    assert_close(est.real, np.broadcast_to(xi.real, est.real.shape), 1.0, 1e-12, "sampled ω")
    assert_close(est.dual, np.broadcast_to(xi.dual, est.dual.shape), 1.0, 1e-12, "sampled v")


def test_rolling_wheel():
    """A wheel of radius r rolling along x on z = 0: the ISA is the contact line, pitch 0."""
    r = 0.35
    t = np.array([0.0, 0.4, 1.3])
    x, xd, xdd = t + 0.4 * t * t, 1 + 0.8 * t, np.full_like(t, 0.8)
    th, thd, thdd = x / r, xd / r, xdd / r
    c, s = np.cos(th), np.sin(th)
    Q = np.zeros((3, 3, 3))
    Q[:, 0, 0], Q[:, 0, 2], Q[:, 1, 1], Q[:, 2, 0], Q[:, 2, 2] = c, s, 1, -s, c  # Ry(θ)
    Y = hat([0.0, 1.0, 0.0])
    Qd = thd[:, None, None] * Y @ Q
    Qdd = (thdd[:, None, None] * Y + thd[:, None, None] ** 2 * Y @ Y) @ Q
    rho = np.stack([x, 0 * t, r + 0 * t], -1)  # wheel centre (body origin)
    rhod = np.stack([xd, 0 * t, 0 * t], -1)
    rhodd = np.stack([xdd, 0 * t, 0 * t], -1)
    R = dk.Displacement.from_rotation_translation(Q, rho)
    Rd = dk.kinematics.displacement_rate(R, Qd, rhod)
    Rdd = dk.kinematics.displacement_acceleration(R, Qd, rhod, Qdd, rhodd)
    tw = dk.kinematics.spatial_twist(R, Rd)
    isa = dk.kinematics.instantaneous_screw(tw)
    contact = np.stack([x, 0 * t, 0 * t], -1)
    assert_close(isa.direction, np.broadcast_to([0.0, 1.0, 0.0], (3, 3)), 1.0, 1e-14, "axle dir")
    assert_close(isa.distance_to(contact), np.zeros(3), 1.0, 1e-13, "ISA through the contact")
    assert_close(isa.point, contact, 1.0, 1e-13, "ISA point")
    assert_close(isa.pitch, np.zeros(3), 1.0, 1e-14, "pitch")
    assert_close(isa.angular_speed, thd, 1.0, 1e-14, "ω = ẋ/r")
    assert_close(dk.kinematics.point_velocity(tw, contact), np.zeros((3, 3)), 1.0, 1e-13, "no slip")
    top = contact + [0.0, 0.0, 2 * r]
    assert_close(dk.kinematics.point_velocity(tw, top), 2 * rhod, 1.0, 1e-13, "top moves at 2ẋ")
    # the contact point accelerates straight up at r θ̇² (tangential terms cancel)
    Psi = dk.kinematics.acceleration_tensor(R, Rdd)
    acc = dk.kinematics.point_acceleration(Psi, tw, contact)
    want = np.stack([0 * t, 0 * t, r * thd**2], -1)
    assert_close(acc, want, 1.0, 1e-13, "contact acceleration")
    assert_close(dk.kinematics.point_acceleration(Psi, tw, rho), rhodd, 1.0, 1e-13,
                 "centre acceleration")


def test_spin_about_fixed_offset_axis_while_sliding():
    """θ(t), d(t) about/along the fixed line through p: ISA = that line, pitch ḋ/θ̇."""
    p, u = np.array([2.0, -1.0, 0.5]), np.array([0.0, 0.6, 0.8])
    t = np.array([0.1, 0.7, 1.9])
    th, thd = 0.5 * t + t**2, 0.5 + 2 * t
    dd = np.cos(t)  # d = sin t
    R = dk.Displacement.from_screw(dk.Screw.from_point_direction(p, u, th, np.sin(t)))
    Q = R.rotation
    Qd = thd[:, None, None] * hat(u) @ Q
    rhod = -np.einsum("kij,j->ki", Qd, p) + dd[:, None] * u  # ρ = (I − Q) p + d u
    tw = dk.kinematics.spatial_twist(R, dk.kinematics.displacement_rate(R, Qd, rhod))
    isa = dk.kinematics.instantaneous_screw(tw)
    assert_close(isa.direction, np.broadcast_to(u, (3, 3)), 1.0, 1e-14, "direction")
    assert_close(isa.distance_to(p), np.zeros(3), 1.0, 1e-13, "through p")
    assert_close(isa.pitch, dd / thd, 1.0, 1e-13, "pitch = ḋ/θ̇")
    assert_close(isa.sliding_speed, dd, 1.0, 1e-13, "sliding speed")
    on_axis = p + 3.0 * u
    assert_close(dk.kinematics.point_velocity(tw, on_axis), dd[:, None] * u, 1.0, 1e-13,
                 "slides along")


# ------------------------------------------------------------------------ ISA
@over_shapes
def test_isa_of_random_twists(shape, rng):
    w = rng.normal(size=shape + (3,))
    v = 3.0 * rng.normal(size=shape + (3,))
    isa = dk.kinematics.instantaneous_screw(dk.DualVector(w, v))
    assert isinstance(isa, dk.InstantaneousScrew) and isa.shape == shape
    nw = np.linalg.norm(w, axis=-1)
    wv = np.einsum("...i,...i->...", w, v)
    assert_close(isa.direction, w / nw[..., None], 1.0, 1e-14, "ω/‖ω‖")
    assert_close(isa.moment, np.cross(w, np.cross(v, w)) / nw[..., None] ** 3, 10.0, 1e-14, "u0")
    assert_close(isa.point, np.cross(w, v) / nw[..., None] ** 2, 10.0, 1e-14, "ω×v/‖ω‖²")
    assert_close(isa.angular_speed, nw, 1.0, 1e-15, "‖ω‖")
    assert_close(isa.sliding_speed, wv / nw, 10.0, 1e-14, "(v·ω)/‖ω‖")
    assert_close(isa.pitch, wv / nw**2, 10.0 / nw**2, 1e-14, "signed pitch")
    # body points on the ISA move along it at speed |p|‖ω‖
    lam = rng.normal(size=shape)
    pts = isa.point + lam[..., None] * isa.direction
    vel = dk.kinematics.point_velocity(dk.DualVector(w, v), pts)
    assert_close(np.linalg.norm(vel, axis=-1), np.abs(isa.pitch) * nw, 10.0, 1e-13, "speed")
    assert_close(vel, isa.sliding_speed[..., None] * isa.direction, 10.0, 1e-13, "along u")
    assert isa.as_twist().allclose(dk.DualVector(w, v), 1e-13, 1e-13)
    assert not np.any(isa.is_translation)


def test_isa_special_cases():
    tw = dk.DualVector(
        [[0, 0, 0], [0, 0, 0], [0, 0, 1e-12], [np.nan, 0, 0], [0, 0, 1.0]],
        [[0, 3, 4], [0, 0, 0], [1.0, 0, 0], [0, 0, 0], [0, 0, -2.0]],
    )
    isa = dk.kinematics.instantaneous_screw(tw)
    # pure translation: direction v/|v|, axis through the origin, pitch +inf
    assert_close(isa.direction[0], [0, 0.6, 0.8], 1.0, 1e-15, "translation direction")
    assert np.array_equal(isa.moment[0], np.zeros(3))
    assert isa.sliding_speed[0] == 5.0 and isa.pitch[0] == np.inf
    assert isa.is_translation[0] and not isa.is_rest[0]
    # rest: speeds 0, axis NaN
    assert isa.is_rest[1] and isa.angular_speed[1] == 0 and isa.sliding_speed[1] == 0
    assert np.all(np.isnan(isa.direction[1])) and np.all(np.isnan(isa.point[1]))
    # a tiny rotation keeps its (far) axis
    assert not isa.is_translation[2]
    assert_close(isa.point[2], [0.0, 1e12, 0.0], 1e12, 1e-12, "far axis")
    # NaN in, NaN out
    assert np.all(np.isnan(isa.direction[3])) and np.isnan(isa.angular_speed[3])
    assert np.isnan(isa.sliding_speed[3])
    # negative pitch (left-handed screw)
    assert isa.pitch[4] == -2.0


# ------------------------------------------------------- twists from samples
def varying_motion(rng, shape=()):
    """A motion whose twist changes in time, with its exact spatial twist."""
    xi1 = dk.DualVector(rng.normal(size=shape + (3,)), rng.normal(size=shape + (3,)))
    xi2 = dk.DualVector(rng.normal(size=shape + (3,)), rng.normal(size=shape + (3,)))
    R0 = dk.Displacement.random(rng, shape)
    nb = len(shape)

    def f(t):
        return (np.sin(2 * t) + t).reshape(t.shape + (1,) * nb)

    def fd(t):
        return (2 * np.cos(2 * t) + 1).reshape(t.shape + (1,) * nb)

    def g(t):
        return (0.5 * t * t - np.cos(t)).reshape(t.shape + (1,) * nb)

    def gd(t):
        return (t + np.sin(t)).reshape(t.shape + (1,) * nb)

    def pose(t):
        return dk.Displacement.exp(xi1 * f(t)) @ dk.Displacement.exp(xi2 * g(t)) @ R0

    def twist(t):  # ḟ ξ1 + ġ Ad_{exp(f ξ1)} ξ2
        return xi1 * fd(t) + dk.Displacement.exp(xi1 * f(t)) @ (xi2 * gd(t))

    return pose, twist


def uneven_times(n, t_end=1.0):
    """A fixed uneven pattern (ratios 1 : 2.5 : 1.5) scaled to [0, t_end]."""
    steps = np.resize([1.0, 2.5, 1.5], n - 1)
    return t_end * np.r_[0.0, np.cumsum(steps)] / steps.sum()


@pytest.mark.parametrize("frame", ["spatial", "body"])
@pytest.mark.parametrize("smoothing", [None, 20.0])
def test_constant_twist_recovered_exactly(frame, smoothing, rng):
    xi = dk.DualVector(rng.normal(size=(2, 3)), rng.normal(size=(2, 3)))
    R0 = dk.Displacement.random(rng, (2,))
    t = np.cumsum(rng.uniform(0.002, 0.012, 120))
    R = dk.Displacement.exp(xi * t[:, None]) @ R0
    est = dk.kinematics.twists_from_displacements(R, t, smoothing=smoothing, frame=frame)
    assert est.shape == (120, 2)
    want = xi.broadcast_to((120, 2)) if frame == "spatial" else dk.kinematics.spatial_to_body(R, xi)
    assert_close(est.real, want.real, 1.0, 1e-12, f"{frame} ω")
    assert_close(est.dual, want.dual, 1.0, 1e-12, f"{frame} v")


def test_second_order_convergence_on_varying_twist(rng):
    pose, twist = varying_motion(rng)
    ns = np.array([41, 81, 161, 321, 641])
    err_in, err_end, hs = [], [], []
    for n in ns:
        t = uneven_times(n)
        est = dk.kinematics.twists_from_displacements(pose(t), t)
        ex = twist(t)
        e = np.maximum(np.abs(est.real - ex.real).max(-1), np.abs(est.dual - ex.dual).max(-1))
        err_in.append(e[1:-1].max())
        err_end.append(max(e[0], e[-1]))
        hs.append(np.diff(t).max())
    slope_in = np.polyfit(np.log(hs), np.log(err_in), 1)[0]
    slope_end = np.polyfit(np.log(hs), np.log(err_end), 1)[0]
    print(f"\nconvergence: interior slope {slope_in:.3f}, ends slope {slope_end:.3f}; "
          f"max error {err_in[0]:.2e} (h={hs[0]:.3g}) -> {err_in[-1]:.2e} (h={hs[-1]:.3g})")
    assert 1.9 < slope_in < 2.1
    assert 1.9 < slope_end < 2.1


def test_smoothing_gain_matches_cutoff():
    """The cutoff f_c is where the gain on sinusoidal motion is 1/√2 (uniform sampling)."""
    fc, fs = 5.0, 200.0
    t = np.arange(0.0, 4.0, 1 / fs)
    gains = []
    for f in (fc / 4, fc, 2 * fc):
        theta = 0.3 * np.sin(2 * np.pi * f * t)
        R = dk.Displacement.exp(dk.DualVector([0.0, 0.0, 1.0], [0.0, 0.0, 0.0]) * theta)
        est = dk.kinematics.twists_from_displacements(R, t, smoothing=fc).real[200:-200, 2]
        true = (0.3 * 2 * np.pi * f * np.cos(2 * np.pi * f * t))[200:-200]
        gains.append(float(est @ true / (true @ true)))
    assert abs(gains[0] - 0.998) < 0.01
    assert abs(gains[1] - 2**-0.5) < 0.03
    assert abs(gains[2] - 0.071) < 0.02


def test_noise_is_reduced_by_smoothing(rng):
    """Marker-level noise (0.5 mm, 0.5° RMS) on a swinging, walking segment at 100 Hz."""
    u = np.array([0.1, 1.0, 0.05]) / np.linalg.norm([0.1, 1.0, 0.05])
    knee = dk.DualVector.from_line([0.0, 0.0, 0.5], u)
    walk = dk.DualVector([0.0, 0.0, 0.0], [1.2, 0.0, 0.0])
    R0 = dk.Displacement.from_rotation_translation(np.eye(3), [0.0, 0.0, 0.3])
    t = np.arange(0.0, 3.0, 0.01)
    w1, w2 = 2 * np.pi, 2 * np.pi * 2.3
    f = 0.5 * np.sin(w1 * t) + 0.2 * np.sin(w2 * t)
    fd = 0.5 * w1 * np.cos(w1 * t) + 0.2 * w2 * np.cos(w2 * t)
    R = dk.Displacement.exp(walk * t) @ dk.Displacement.exp(knee * f) @ R0
    spatial = walk.broadcast_to(t.shape) + dk.Displacement.exp(walk * t) @ (knee * fd)
    exact = dk.kinematics.spatial_to_body(R, spatial)
    noise = dk.Displacement.exp(dk.DualVector(
        rng.normal(size=(t.size, 3)) * np.radians(0.5) / np.sqrt(3),
        rng.normal(size=(t.size, 3)) * 0.5e-3 / np.sqrt(3)))
    Rn = R @ noise  # perturbation about the body origin
    lines = []
    errors = {}
    for sm in (None, 6.0, 10.0):
        est = dk.kinematics.twists_from_displacements(Rn, t, smoothing=sm, frame="body")
        errors[sm] = (rms(est.real - exact.real), rms(est.dual - exact.dual))
        lines.append(f"smoothing={sm}: body ω RMS error {errors[sm][0]:.4f} rad/s, "
                     f"v RMS error {errors[sm][1] * 1e3:.1f} mm/s")
    print("\nnoise 0.5 mm / 0.5° RMS at 100 Hz; signal RMS "
          f"{rms(exact.real):.2f} rad/s, {rms(exact.dual):.2f} m/s\n" + "\n".join(lines))
    assert errors[6.0][0] < errors[None][0] / 4
    assert errors[6.0][1] < errors[None][1] / 3
    assert errors[10.0][0] < errors[None][0] / 2
    assert errors[10.0][1] < errors[None][1] / 2


@pytest.mark.parametrize("smoothing", [None, 8.0])
def test_batch_equals_loop(smoothing, rng):
    shape = (3, 1, 2)
    pose, _ = varying_motion(rng, shape)
    t = uneven_times(120)
    R = pose(t)
    assert R.shape == (120,) + shape
    est = dk.kinematics.twists_from_displacements(R, t, smoothing=smoothing, frame="body")
    assert est.shape == (120,) + shape
    for i in np.ndindex(shape):
        one = dk.kinematics.twists_from_displacements(R[(slice(None),) + i], t, smoothing=smoothing,
                                           frame="body")
        assert_close(est.real[(slice(None),) + i], one.real, 1.0, 1e-13, f"ω at {i}")
        assert_close(est.dual[(slice(None),) + i], one.dual, 1.0, 1e-13, f"v at {i}")


def test_nan_poses_give_local_nans(rng):
    pose, _ = varying_motion(rng, (2,))
    t = uneven_times(80)
    R = pose(t)
    Q, rho = np.array(R.rotation), np.array(R.translation)
    for j in (1, 40, 78):
        rho[j, 0, 1] = np.nan
    Rn = dk.Displacement.from_rotation_translation(Q, rho)
    est = dk.kinematics.twists_from_displacements(Rn, t)
    clean = dk.kinematics.twists_from_displacements(R, t)
    nan = est.isnan()
    want = np.zeros(80, bool)
    want[[0, 1, 2, 39, 40, 41, 77, 78, 79]] = True
    assert np.array_equal(nan[:, 0], want)
    assert not np.any(nan[:, 1])
    assert np.all(np.isnan(est.real[want, 0])) and np.all(np.isnan(est.dual[want, 0]))
    assert est[~want].allclose(clean[~want], 1e-14, 1e-14)
    # the one-sided end formula reaches two samples in
    rho2 = np.array(R.translation)
    rho2[2, 1, 0] = np.nan
    est2 = dk.kinematics.twists_from_displacements(
        dk.Displacement.from_rotation_translation(Q, rho2), t)
    assert np.flatnonzero(est2.isnan()[:, 1]).tolist() == [0, 1, 2, 3]
    assert not np.any(est2.isnan()[:, 0])
    # with smoothing: NaN only at the NaN samples; the gaps are bridged
    sm = dk.kinematics.twists_from_displacements(Rn, t, smoothing=5.0)
    sm_clean = dk.kinematics.twists_from_displacements(R, t, smoothing=5.0)
    want = np.zeros(80, bool)
    want[[1, 40, 78]] = True
    assert np.array_equal(sm.isnan()[:, 0], want)
    assert not np.any(sm.isnan()[:, 1])
    assert sm[:, 1].allclose(sm_clean[:, 1], 1e-14, 1e-14)
    assert sm[~want].allclose(sm_clean[~want], 0.0, 1e-3)  # close to the gap-free estimate


def test_bad_times_raise(rng):
    R = dk.Displacement.random(rng, (6,))
    t = np.arange(6.0)
    with pytest.raises(ValueError, match="1-D"):
        dk.kinematics.twists_from_displacements(R, t[:, None])
    with pytest.raises(ValueError, match="length 5"):
        dk.kinematics.twists_from_displacements(R, t[:5])
    with pytest.raises(ValueError, match=r"times\[3\] = 2\.0 <= times\[2\] = 2\.0"):
        dk.kinematics.twists_from_displacements(R, np.array([0.0, 1, 2, 2, 4, 5]))
    with pytest.raises(ValueError, match=r"times\[4\]"):
        dk.kinematics.twists_from_displacements(R, np.array([0.0, 1, 2, 3, 2.5, 5]))
    with pytest.raises(ValueError, match="index 4"):
        dk.kinematics.twists_from_displacements(R, np.array([0.0, 1, 2, 3, np.nan, 5]))
    with pytest.raises(ValueError, match="at least 3 samples"):
        dk.kinematics.twists_from_displacements(R[:2], t[:2])
    with pytest.raises(ValueError, match="time axis"):
        dk.kinematics.twists_from_displacements(R[0], 0.0)
    with pytest.raises(ValueError, match="frame"):
        dk.kinematics.twists_from_displacements(R, t, frame="world")
    with pytest.raises(ValueError, match="positive cutoff"):
        dk.kinematics.twists_from_displacements(R, t, smoothing=-1.0)
    with pytest.raises(ValueError, match="too high for the sampling"):
        dk.kinematics.twists_from_displacements(R, t, smoothing=1.0)


def test_smoothing_window_must_not_wrap():
    t = np.arange(0.0, 2.0, 0.01)
    spin = dk.DualVector([0.0, 0.0, 25.0], [0.0, 0.0, 0.0])  # 25 rad/s
    R = dk.Displacement.exp(spin * t)
    assert dk.kinematics.twists_from_displacements(R, t).allclose(spin.broadcast_to(t.shape),
                                                                  1e-12, 1e-12)
    with pytest.raises(ValueError, match="turns by up to"):
        dk.kinematics.twists_from_displacements(R, t, smoothing=2.0)

