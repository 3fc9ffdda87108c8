"""Twist derivatives of sampled motion (twists_from_displacements(..., order=k))."""

from __future__ import annotations

import numpy as np
import pytest

import dualkin as dk
from dualkin.kinematics import MotionJet

T = np.arange(0.0, 2.0, 0.01)  # 100 Hz
A = [0.1, 1.0, -0.8, 0.3, -0.05]  # angle, a quartic in t (rad)
D = [5.0, 20.0, -3.0, 1.0, 0.2]  # slide (mm)
U = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
P = np.array([10.0, 20.0, -5.0])


def _poly_derivative(c: list[float], t: np.ndarray, m: int) -> np.ndarray:
    out = np.zeros_like(t)
    for i, ci in enumerate(c):
        if i >= m:
            f = np.prod(np.arange(i - m + 1, i + 1)) if m else 1
            out = out + f * ci * t ** (i - m)
    return out


def _fixed_axis_motion() -> dk.Displacement:
    S = dk.DualVector(U, np.cross(P, U))
    E = dk.DualVector(np.zeros(3), U)
    return dk.Displacement.exp(S * _poly_derivative(A, T, 0) + E * _poly_derivative(D, T, 0))


def test_fixed_screw_axis_with_polynomial_angle_and_slide_is_exact():
    R = _fixed_axis_motion()
    tw = dk.twists_from_displacements(R, T, smoothing=6.0, order=3)
    assert isinstance(tw, list) and len(tw) == 3
    for j in (0, 1, 2):
        th, sl = _poly_derivative(A, T, j + 1), _poly_derivative(D, T, j + 1)
        er = np.abs(tw[j].real - th[:, None] * U).max(axis=1)
        ed = np.abs(tw[j].dual - (th[:, None] * np.cross(P, U) + sl[:, None] * U)).max(axis=1)
        err = np.maximum(er, ed)
        assert err[20:-20].max() <= 1e-9, j
        assert err.max() <= 1e-8, j
    # order 1 is unchanged: one DualVector, equal to the first item
    one = dk.twists_from_displacements(R, T, smoothing=6.0)
    assert isinstance(one, dk.DualVector)
    np.testing.assert_array_equal(one.real, tw[0].real)


def test_body_frame_derivatives_are_those_of_the_body_twist():
    R = _fixed_axis_motion()
    sp = dk.twists_from_displacements(R, T, smoothing=6.0, order=2)
    body = dk.twists_from_displacements(R, T, smoothing=6.0, order=2, frame="body")
    # d/dt (R⁻¹ ξ) = R⁻¹ ξ̇ exactly (the bracket ξ × ξ vanishes)
    want = dk.kinematics.spatial_to_body(R, sp[1])
    np.testing.assert_allclose(body[1].real, want.real, atol=1e-9)
    np.testing.assert_allclose(body[1].dual, want.dual, atol=1e-8)


def test_general_motion_body_second_derivative_against_the_bracket_formula():
    # ξ_b″ = R⁻¹(ξ″ − ξ × ξ′): compare with a jet built from the spatial estimates
    rng = np.random.default_rng(4)
    c = rng.normal(size=(3, 6)) * 0.3
    xs = sum(c[i] * (T[:, None] - 1.0) ** i for i in range(3))
    R = dk.Displacement.exp(dk.DualVector(xs[:, :3], xs[:, 3:]))
    sp = dk.twists_from_displacements(R, T, smoothing=3.0, order=3)
    body = dk.twists_from_displacements(R, T, smoothing=3.0, order=3, frame="body")
    k = 100
    want = dk.kinematics.spatial_to_body(R[k], sp[2][k] - sp[0][k].cross(sp[1][k]))
    np.testing.assert_allclose(body[2][k].real, want.real, atol=1e-6)
    # and the jet of the estimates drives MotionJet
    jet = MotionJet.from_twists(R, sp)
    assert jet.order == 3 and jet.shape == (T.size,)


def test_noise_unbiased_and_spread_predicted_by_the_public_weights():
    rng = np.random.default_rng(7)
    n_rep, s = 400, 1e-3
    R = _fixed_axis_motion()
    eta = rng.normal(size=(T.size, n_rep, 6)) * s
    noisy = dk.Displacement.exp(dk.DualVector(eta[..., :3], eta[..., 3:])) @ R[:, None]
    fc = 5.0
    tw = dk.twists_from_displacements(noisy, T, smoothing=fc, order=3)
    k = 100
    for j in (1, 2):
        th = _poly_derivative(A, T, j + 1)[k]
        est = tw[j].real[k]  # (n_rep, 3)
        _idx, g = dk.derivative_weights(T, k, smoothing=fc, order=j + 1)
        sd = s * np.sqrt(np.sum(g**2))
        bias = est.mean(axis=0) - th * U
        assert np.all(np.abs(bias) < 4 * sd / np.sqrt(n_rep)), (j, bias, sd)
        spread = est.std(axis=0, ddof=1)
        assert np.all(np.abs(spread / sd - 1) < 0.2), (j, spread / sd)


def test_derivative_weights_orders():
    t = np.arange(40) * 0.01
    _i1, g1 = dk.derivative_weights(t, 20, smoothing=8.0)
    _i2, g2 = dk.derivative_weights(t, 20, smoothing=8.0, order=1)
    np.testing.assert_array_equal(g1, g2)
    for order in (2, 3, 4):
        idx, g = dk.derivative_weights(t, 20, smoothing=8.0, order=order)
        x = t[idx] - t[20]
        # the weights differentiate polynomials of degree ≤ 4 exactly
        for p in range(5):
            want = np.prod(np.arange(p - order + 1, p + 1)) * 0.0 ** (p - order) if p >= order \
                else 0.0
            assert abs(g @ x**p - want) <= 1e-6 * max(1, abs(want)), (order, p)
    with pytest.raises(ValueError, match="needs smoothing"):
        dk.derivative_weights(t, 20, order=2)
    with pytest.raises(ValueError, match="order must be 1"):
        dk.derivative_weights(t, 20, smoothing=8.0, order=5)


def test_order_needs_smoothing():
    R = _fixed_axis_motion()
    with pytest.raises(ValueError, match="needs smoothing"):
        dk.twists_from_displacements(R, T, order=2)
    with pytest.raises(ValueError, match="order must be 1"):
        dk.twists_from_displacements(R, T, smoothing=5.0, order=0)
    with pytest.raises(TypeError):
        dk.twists_from_displacements(R, T, smoothing=5.0, order=2.0)
