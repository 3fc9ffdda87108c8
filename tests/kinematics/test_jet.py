"""MotionJet: acceleration dual tensors of any order, against 40-digit Taylor arithmetic."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import dualkin as dk
from dualkin.kinematics import MotionJet, planar_invariants

mpjet = pytest.importorskip("mpjet", reason="tests/mpjet.py (needs mpmath)")

ANGLES = [0.0, 1e-12, 1e-8, 1.0, 2.5, np.pi - 1e-8, np.pi]


def _jet(m: mpjet.Motion, order: int) -> MotionJet:
    Q, r = m.pose()
    R = dk.Displacement.from_rotation_translation(Q, r)
    return MotionJet.from_twists(R, [dk.DualVector(w, v) for w, v in m.twists(order)])


def _rel(a: tuple[np.ndarray, np.ndarray], b: tuple[np.ndarray, np.ndarray]) -> float:
    ref = max(np.abs(b[0]).max(), np.abs(b[1]).max())
    return max(np.abs(a[0] - b[0]).max(), np.abs(a[1] - b[1]).max()) / ref


@pytest.fixture(scope="module")
def motions() -> list[tuple[str, mpjet.Motion]]:
    rng = np.random.default_rng(20261222)
    out = []
    for ang in ANGLES:
        out.append((f"angle {ang:.3g}", mpjet.Motion(mpjet.random_coeffs(rng, 4, ang), 8)))
    big = mpjet.random_coeffs(rng, 3, 1e-8, translation=1e3)  # large translation, tiny turn
    out.append(("tiny turn, large translation", mpjet.Motion(big, 8)))
    a = mpjet.Motion(mpjet.random_coeffs(rng, 2, 0.7), 8)
    b = mpjet.Motion(mpjet.random_coeffs(rng, 3, np.pi - 1e-8), 8)
    out.append(("product of two motions", a @ b))
    return out


def test_tensor_and_derivative_match_taylor_arithmetic(motions):
    for name, m in motions:
        jet = _jet(m, 8)
        for k in range(1, 9):
            P = jet.tensor(k)
            assert _rel((P.real, P.dual), m.tensor(k)) <= 1e-13, (name, k)
            D = jet.derivative(k)
            assert _rel((D.real, D.dual), m.derivative(k)) <= 1e-13, (name, k)


def test_from_derivatives_recovers_the_twists(motions):
    for name, m in motions:
        Q, r = m.pose()
        R = dk.Displacement.from_rotation_translation(Q, r)
        jet = MotionJet.from_derivatives(R, [dk.DualTensor(*m.derivative(k))
                                             for k in range(1, 9)])
        assert jet.order == 8
        for j, (w, v) in enumerate(m.twists(8)):
            A, B = m.tensor(j + 1)
            scale = max(np.abs(A).max(), np.abs(B).max())
            tw = jet.twist(j)
            err = max(np.abs(tw.real - w).max(), np.abs(tw.dual - v).max())
            assert err <= 1e-13 * scale, (name, j)


def test_point_derivatives(motions):
    rng = np.random.default_rng(3)
    for name, m in motions:
        jet = _jet(m, 6)
        p = rng.normal(size=(4, 3)) * 2
        for k in range(1, 7):
            got = np.stack([jet.point_derivative(x, k) for x in p])
            ref = np.stack([m.point_derivative(x, k) for x in p])
            assert np.abs(got - ref).max() <= 1e-12 * np.abs(ref).max(), (name, k)
        # (m, 3) points against a jet of batch shape (): one more axis
        many = jet[None].point_derivative(p[None], 3)
        assert many.shape == (1, 4, 3)
        np.testing.assert_allclose(many[0], np.stack([jet.point_derivative(x, 3) for x in p]),
                                   rtol=0, atol=1e-12 * np.abs(many).max())


def test_poles_have_zero_derivative(motions):
    for name, m in motions:
        jet = _jet(m, 3)
        for k in (2, 3):
            assert bool(jet.pole_exists(k)), (name, k)
            x = jet.pole(k)
            ref = m.point_derivative(x, k)
            A, b = jet._affine(k)
            scale = np.abs(A).max() * (1 + np.abs(x).max()) + np.abs(b).max()
            assert np.abs(ref).max() <= 1e-12 * scale, (name, k)
        assert np.isnan(jet.pole(1)).all() and not bool(jet.pole_exists(1))


def test_constant_twist_closed_forms():
    rng = np.random.default_rng(5)
    for _ in range(5):
        w, v = rng.normal(size=3), rng.normal(size=3) * 3
        xi = dk.DualVector(w, v)
        R = dk.Displacement.random(rng)
        zero = dk.DualVector(np.zeros(3), np.zeros(3))
        jet = MotionJet.from_twists(R, [xi] + [zero] * 7)
        S = dk.dual.spin(xi)  # ξ̃ as a dual tensor
        S2 = S @ S
        ww = -xi.dot(xi)  # −ξ·ξ = −ω·ω − 2ε ω·v
        for k in range(0, 4):
            odd = S * (ww ** k) if k else S
            even = S2 * (ww ** (k - 1)) if k else None
            got = jet.tensor(2 * k + 1)
            scale = max(np.abs(odd.real).max(), np.abs(odd.dual).max())
            assert _rel((got.real, got.dual), (odd.real, odd.dual)) <= 1e-13 * max(1, scale)
            if even is not None:
                got = jet.tensor(2 * k)
                assert _rel((got.real, got.dual), (even.real, even.dual)) <= 1e-13


def _wheel(radius: float, speed: float, accel: float = 0.0) -> MotionJet:
    """A wheel of radius r rolling along +x on the line y = 0, centre now at (0, r)."""
    om = -speed / radius  # rolling to +x turns clockwise about +z
    al = -accel / radius
    c = np.array([0.0, radius, 0.0])
    w, wd = np.array([0, 0, om]), np.array([0, 0, al])
    # velocity of the body point at the origin: v = ċ − ω × c, and its rate
    cd, cdd = np.array([speed, 0, 0]), np.array([accel, 0, 0])
    v = cd - np.cross(w, c)
    vd = cdd - np.cross(wd, c) - np.cross(w, cd)
    return MotionJet.from_twists(dk.Displacement.identity(),
                                 [dk.DualVector(w, v), dk.DualVector(wd, vd)])


def test_rolling_wheel():
    jet = _wheel(0.3, 2.0)
    assert not bool(jet.pole_exists(2)) and np.isnan(jet.pole(2)).all()
    axle = np.array([[0.0, 0.3, z] for z in (-1.0, 0.0, 2.0)])
    np.testing.assert_allclose(jet.point_derivative(axle, 2), 0, atol=1e-12)
    inv = planar_invariants(jet)
    np.testing.assert_allclose(inv.velocity_pole, [0, 0], atol=1e-12)
    np.testing.assert_allclose(inv.acceleration_pole, [0, 0.3], atol=1e-12)
    np.testing.assert_allclose(inv.inflection_center, [0, 0.15], atol=1e-12)
    np.testing.assert_allclose(inv.inflection_radius, 0.15, atol=1e-12)
    assert np.isinf(inv.bresse_radius) and np.isnan(inv.bresse_center).all()
    # accelerating: both circles pass through the velocity and the acceleration poles
    inv = planar_invariants(_wheel(0.3, 2.0, 1.5))
    for c, r in ((inv.inflection_center, inv.inflection_radius),
                 (inv.bresse_center, inv.bresse_radius)):
        for p in (inv.velocity_pole, inv.acceleration_pole):
            assert abs(np.linalg.norm(p - c) - r) <= 1e-12


def test_cardan_motion_inflection_circle_is_the_moving_circle():
    # a circle of radius r rolls inside one of radius 2r (centre O): its centre C turns
    # about O at rate φ̇, the circle itself turns at −φ̇ (absolute): every point of it moves
    # on a line through O, so the moving circle is the inflection circle
    r, phi, phid, phidd = 0.4, 0.7, 1.3, -0.6
    C = r * np.array([np.cos(phi), np.sin(phi), 0.0])
    Cd = r * phid * np.array([-np.sin(phi), np.cos(phi), 0.0])
    Cdd = (r * phidd * np.array([-np.sin(phi), np.cos(phi), 0.0])
           - r * phid**2 * np.array([np.cos(phi), np.sin(phi), 0.0]))
    w, wd = np.array([0, 0, -phid]), np.array([0, 0, -phidd])
    v = Cd - np.cross(w, C)
    vd = Cdd - np.cross(wd, C) - np.cross(w, Cd)
    jet = MotionJet.from_twists(dk.Displacement.identity(),
                                [dk.DualVector(w, v), dk.DualVector(wd, vd)])
    inv = planar_invariants(jet)
    np.testing.assert_allclose(inv.inflection_center, C[:2], atol=1e-12)
    np.testing.assert_allclose(inv.inflection_radius, r, atol=1e-12)
    # the contact point with the fixed circle is the velocity pole
    np.testing.assert_allclose(inv.velocity_pole, 2 * C[:2], atol=1e-12)


def test_planar_invariants_refuse_spatial_motion():
    xi = dk.DualVector([0, 0, 1.0], [0, 0, 0.5])  # a screw with pitch
    jet = MotionJet.from_twists(dk.Displacement.identity(), [xi, 0 * xi])
    with pytest.raises(ValueError, match="not planar"):
        planar_invariants(jet)


def test_relative_motion_and_composition():
    rng = np.random.default_rng(11)
    A = mpjet.Motion(mpjet.random_coeffs(rng, 3, 1.2), 6)
    B = mpjet.Motion(mpjet.random_coeffs(rng, 3, 2.9), 6)
    rel = mpjet.inverse(A) @ B
    ja, jb = _jet(A, 6), _jet(B, 6)
    got = jb.relative_to(ja)
    for k in range(1, 7):
        P = got.tensor(k)
        assert _rel((P.real, P.dual), rel.tensor(k)) <= 1e-12, k
    back = ja.compose(got)
    for k in range(1, 7):
        P, Q = back.tensor(k), jb.tensor(k)
        assert _rel((P.real, P.dual), (Q.real, Q.dual)) <= 1e-12, k


def test_taylor_error_shrinks_as_s_to_the_n_plus_1():
    rng = np.random.default_rng(2)
    c = mpjet.random_coeffs(rng, 3, 0.8)

    def exact(s: float) -> dk.Displacement:
        xi = sum(c[i] * s**i for i in range(c.shape[0]))
        return dk.Displacement.exp(dk.DualVector(xi[:3], xi[3:]))

    m = mpjet.Motion(c, 4)
    for n in (1, 2, 3):
        jet = _jet(m, n)
        errs = []
        for s in (2e-2, 2e-3):
            e = (jet.taylor(s) @ exact(s).inv()).log()
            errs.append(max(np.abs(e.real).max(), np.abs(e.dual).max()))
        ratio = errs[0] / errs[1]
        assert 10 ** (n + 1) / 3 < ratio < 10 ** (n + 1) * 3, (n, errs)


def _isa(w: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return w / np.linalg.norm(w), np.cross(w, v) / (w @ w)


def test_isa_striction_point_is_the_limit_of_the_common_normal():
    rng = np.random.default_rng(8)
    for _ in range(3):
        c = mpjet.random_coeffs(rng, 3, 0.5)
        jet = _jet(mpjet.Motion(c, 3), 3)
        isa = jet.isa_motion()
        h = 1e-5
        lines = []
        for sgn in (-1, 1):
            (w, v), = mpjet.Motion(mpjet.shifted(c, sgn * h), 1).twists(1)
            lines.append(_isa(w, v))
        (u1, p1), (u2, p2) = lines
        # feet of the common normal of the two lines
        n = np.cross(u1, u2)
        d = p2 - p1
        t1 = np.cross(d, u2) @ n / (n @ n)
        t2 = np.cross(d, u1) @ n / (n @ n)
        mid = 0.5 * ((p1 + t1 * u1) + (p2 + t2 * u2))
        # the midpoint moves with the ISA by O(h): project it onto the ISA at t0
        u0, p0 = isa.direction, isa.point
        foot = p0 + ((mid - p0) @ u0) * u0
        assert np.linalg.norm(foot - isa.striction_point) <= 1e-8 * (1 + np.linalg.norm(p0))
        dist = abs(d @ n) / np.linalg.norm(n)
        angle = np.arcsin(np.linalg.norm(n))
        assert abs(dist / angle - abs(isa.distribution_parameter)) <= 1e-6 * (
            1 + abs(isa.distribution_parameter))


def test_isa_of_a_planar_motion_keeps_its_direction():
    isa = _wheel(0.3, 2.0, 1.0).isa_motion()
    np.testing.assert_allclose(isa.direction_rate, 0, atol=1e-15)
    assert np.isnan(isa.striction_point).all() and np.isnan(isa.distribution_parameter)
    with pytest.raises(ValueError, match="order"):
        MotionJet.from_twists(dk.Displacement.identity(),
                              [dk.DualVector([0, 0, 1.0])]).isa_motion()


@settings(max_examples=20, deadline=None)
@given(st.sampled_from([(), (1,), (3, 1, 2)]), st.integers(0, 2**32 - 1))
def test_batches_equal_the_loop(shape, seed):
    rng = np.random.default_rng(seed)
    R = dk.Displacement.random(rng, shape)
    tw = [dk.DualVector(rng.normal(size=shape + (3,)), rng.normal(size=shape + (3,)))
          for _ in range(4)]
    jet = MotionJet.from_twists(R, tw)
    assert jet.shape == shape
    for idx in np.ndindex(*shape):
        one = MotionJet.from_twists(R[idx], [t[idx] for t in tw])
        for k in range(1, 5):
            a, b = jet.tensor(k)[idx], one.tensor(k)
            np.testing.assert_allclose(a.real, b.real, rtol=1e-14, atol=1e-14)
            np.testing.assert_allclose(a.dual, b.dual, rtol=1e-14, atol=1e-14)
        np.testing.assert_allclose(jet.pole(3)[idx], one.pole(3), rtol=1e-10, atol=1e-12)
        assert jet[idx].tensor(2).allclose(one.tensor(2))
    # the twists broadcast against R
    j2 = MotionJet.from_twists(R, [t[(0,) * len(shape)] for t in tw])
    assert j2.shape == shape


def test_bad_input():
    R = dk.Displacement.identity()
    xi = dk.DualVector([0, 0, 1.0], [1.0, 0, 0])
    jet = MotionJet.from_twists(R, [xi, xi])
    with pytest.raises(ValueError, match="k must be in"):
        jet.tensor(3)
    with pytest.raises(ValueError, match="k must be in"):
        jet.twist(2)
    with pytest.raises(TypeError):
        jet.tensor(1.5)
    with pytest.raises(TypeError, match="DualVector"):
        MotionJet.from_twists(R, [np.zeros(3)])
    with pytest.raises(ValueError, match="at least one"):
        MotionJet.from_twists(R, [])
    with pytest.raises(TypeError):
        MotionJet(R)
    sym = dk.DualTensor(np.eye(3))  # not Ṙ of any displacement at R = I (Ṙ must be skew)
    with pytest.raises(ValueError, match="not the derivative"):
        MotionJet.from_derivatives(R, [sym])
    with pytest.raises(AttributeError):
        jet.order = 3


def test_the_guide_runs():
    import doctest
    from pathlib import Path

    guide = Path(__file__).resolve().parents[2] / "docs" / "higher-order.md"
    res = doctest.testfile(str(guide), module_relative=False,
                           optionflags=doctest.NORMALIZE_WHITESPACE | doctest.ELLIPSIS)
    assert res.attempted > 5 and res.failed == 0


def test_the_compiled_kernel_equals_numpy():
    pytest.importorskip("numba")
    rng = np.random.default_rng(9)
    n = 2100  # at least NUMBA_MIN_BATCH
    R = dk.Displacement.random(rng, (3, n // 3))
    tw = [dk.DualVector(rng.normal(size=(3, n // 3, 3)), rng.normal(size=(3, n // 3, 3)))
          for _ in range(5)]
    ref = MotionJet.from_twists(R, tw)
    dk.set_backend("numba")
    try:
        got = MotionJet.from_twists(R, tw)
        for k in range(1, 6):
            a, b = got.tensor(k), ref.tensor(k)
            assert a.shape == b.shape == (3, n // 3)
            np.testing.assert_allclose(a.real, b.real, rtol=1e-13, atol=1e-13)
            np.testing.assert_allclose(a.dual, b.dual, rtol=1e-13, atol=1e-13)
            np.testing.assert_allclose(got.point_derivative([1.0, 2.0, 3.0], k),
                                       ref.point_derivative([1.0, 2.0, 3.0], k), rtol=1e-13,
                                       atol=1e-12)
    finally:
        dk.set_backend("numpy")
