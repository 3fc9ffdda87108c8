"""Helical axes from marker trajectories (dualkin.helical).

Synthetic clusters move by known screws; the noise study treats independent
trials as frame pairs of one long (vectorised) recording.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import dualkin as dk
from strategies import assert_close

R_SPREAD = 50.0  # mm
SIGMA = 0.5  # mm
#: regular tetrahedron: isotropic inertia, RMS distance from the centroid = R_SPREAD
TETRA = np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]], float) / np.sqrt(3) * R_SPREAD


def _unit(v):
    v = np.asarray(v, float)
    return v / np.linalg.norm(v)


def _screw_motion(axis_point, axis_dir, angles, slide=0.0):
    """Displacements exp(θ (u + ε (p × u)) + ε d u) for each angle θ (slide d per radian)."""
    line = dk.DualVector.from_line(axis_point, axis_dir)
    th = np.asarray(angles, float)[:, None]
    return dk.Displacement.exp(dk.DualVector(th * line.real, th * (line.dual + slide * line.real)))


def _line_angle(u, v):
    """Angle between lines (sign-free), shape (...)."""
    c = np.abs(np.sum(u * v, axis=-1))
    s = np.linalg.norm(np.cross(u, v), axis=-1)
    return np.arctan2(s, c)


def _hinge_trials(rng, angle_deg, n_trials, axis_point):
    """Alternating frames 0, α, 0, α, …: every consecutive pair is one noisy trial."""
    u = _unit([0.3, -0.5, 0.8])
    a = np.asarray(axis_point, float)
    a = a - (a @ u) * u
    al = np.radians(angle_deg)
    th = np.where(np.arange(2 * n_trials) % 2 == 1, al, 0.0)
    markers = _screw_motion(a, u, th)[:, None].apply(TETRA)
    markers = markers + SIGMA * rng.standard_normal(markers.shape)
    return markers, u, a, al


# ---------------------------------------------------------- Woltring theory
@pytest.mark.parametrize("axis_point", [(0.0, 0.0, 0.0), (40.0, 25.0, 0.0)], ids=["D0", "D40"])
def test_fha_scatter_matches_woltring(rng, axis_point):
    """RMS direction and position scatter of the FHA vs fha_error, 5° … 90° (within 20%)."""
    rows = []
    for deg in (5.0, 10.0, 45.0, 90.0):
        markers, u, a, al = _hinge_trials(rng, deg, 3000, axis_point)
        fha = dk.finite_helical_axes(markers, mode="step", min_angle=0.5 * al, sigma=SIGMA)
        v = fha.valid
        assert v.sum() >= 5990  # every frame but the last has its partner
        uh = fha.direction[v]
        dir_rms = np.sqrt(np.mean(_line_angle(uh, u) ** 2))
        # position: where each estimated axis crosses the plane through a normal to u
        uh = uh * np.sign(uh @ u)[:, None]
        p = fha.point[v]
        x = p + (((a - p) @ u) / (uh @ u))[:, None] * uh
        pos_rms = np.sqrt(np.mean(np.sum((x - a) ** 2, axis=1)))
        D = np.linalg.norm(a)  # the cluster centroid is at the origin at angle 0
        want_dir, want_pos = dk.biomech.fha_error(SIGMA, 4, R_SPREAD, al, distance=D)
        rows.append((deg, dir_rms, float(want_dir), pos_rms, float(want_pos)))
        assert abs(dir_rms / want_dir - 1.0) < 0.2, (deg, dir_rms, want_dir)
        assert abs(pos_rms / want_pos - 1.0) < 0.2, (deg, pos_rms, want_pos)
        # the per-axis estimates reported by finite_helical_axes agree with the formula
        assert abs(np.median(fha.direction_error[v]) / want_dir - 1.0) < 0.05
        assert abs(np.median(fha.position_error[v]) / want_pos - 1.0) < 0.1
        if deg == 10.0:  # and so does the noise estimated from the data (sigma=None)
            est = dk.finite_helical_axes(markers, mode="step", min_angle=0.5 * al)
            assert abs(est.sigma[0] / SIGMA - 1.0) < 0.05
    deg, d_rms, _, _, _ = map(np.array, zip(*rows, strict=True))
    # 1/angle law: scatter × 2 sin(α/2) is constant (≈ α for small angles)
    scaled = d_rms * 2 * np.sin(np.radians(deg) / 2)
    assert np.ptp(scaled) / scaled.mean() < 0.2
    assert abs(d_rms[0] / d_rms[1] - 2.0) < 0.4  # 5° is twice as bad as 10°


def test_fha_error_formula():
    al = np.radians([1.0, 5.0, 45.0, 90.0])
    d, p = dk.biomech.fha_error(0.5, 4, 50.0, al)
    assert_close(d, np.sqrt(6) * 0.5 / (2 * 50.0 * 2 * np.sin(al / 2)), rtol=1e-14)
    assert_close(p, 0.5 / (2 * np.sin(al / 2)), rtol=1e-14)  # σ/(√m sin(α/2)), m = 4
    # small-angle limit: Woltring's √6 σ/(√m r α)
    d1, _ = dk.biomech.fha_error(0.5, 4, 50.0, 1e-4)
    assert abs(d1 / (np.sqrt(6) * 0.5 / (2 * 50.0 * 1e-4)) - 1) < 1e-8
    # distance and slide add in quadrature
    _, pD = dk.biomech.fha_error(0.5, 4, 50.0, al, distance=100.0)
    assert_close(pD, p * np.sqrt(1 + 0.75 * 4), rtol=1e-14)
    _, pd = dk.biomech.fha_error(0.5, 4, 50.0, al, slide=10.0)
    assert np.all(pd > p)
    with pytest.warns(dk.errors.DualkinDeprecationWarning, match="slide="):
        _, old = dk.biomech.fha_error(0.5, 4, 50.0, al, translation=10.0)
    np.testing.assert_array_equal(old, pd)
    with pytest.warns(dk.errors.DualkinDeprecationWarning), \
            pytest.raises(TypeError, match="not also translation"):  # never one silently
        dk.biomech.fha_error(0.5, 4, 50.0, al, slide=10.0, translation=5.0)


def test_marker_spread():
    assert abs(float(dk.biomech.marker_spread(TETRA)) - R_SPREAD) < 1e-12
    m = np.stack([TETRA, TETRA * 2])
    m[1, 0] = np.nan  # ignored
    got = dk.biomech.marker_spread(m)
    want = np.sqrt(np.mean(np.sum((m[1, 1:] - m[1, 1:].mean(0)) ** 2, axis=1)))
    assert_close(got, [R_SPREAD, want], rtol=1e-12)
    with pytest.raises(ValueError, match="shape"):
        dk.biomech.marker_spread(np.zeros((4, 2)))


# ------------------------------------------------------------ finite axes
def test_fha_reference_mode_exact(rng):
    """Noise-free: each frame's axis is the generating screw; small angles are flagged."""
    u = _unit([1.0, 2.0, -0.5])
    a = np.array([10.0, -20.0, 5.0])
    th = np.radians([0.0, 1.0, 3.0, 10.0, 30.0, 60.0, 120.0])
    R = _screw_motion(a, u, th, slide=2.0)
    G0 = dk.Displacement.random(rng, translation_scale=100.0)  # pose of the template
    markers = (R @ G0)[:, None].apply(TETRA)
    fha = dk.finite_helical_axes(markers, times=np.arange(7) * 0.01)
    np.testing.assert_array_equal(fha.small_angle, th < np.radians(5))
    np.testing.assert_array_equal(fha.valid, th >= np.radians(5))
    np.testing.assert_array_equal(fha.start, 0)
    np.testing.assert_array_equal(fha.end, np.arange(7))
    assert_close(fha.times, np.arange(7) * 0.01, rtol=1e-15)
    assert_close(fha.angle, th, 1.0, 1e-12)
    v = fha.valid
    assert_close(fha.direction[v], np.broadcast_to(u, (v.sum(), 3)), 1.0, 1e-12)
    assert_close(fha.slide[v], 2.0 * th[v], 1.0, 1e-10)
    assert_close(fha.pitch[v], np.full(v.sum(), 2.0), 1.0, 1e-10)
    assert np.all(fha.screws[v].distance_to(a) < 1e-9)
    # the 1° and 3° axes are reported (not NaN), flagged
    assert np.isfinite(fha.direction[1:3]).all()
    assert not fha.gap.any()


def test_fha_step_search_matches_brute_force(rng):
    """j = first later frame whose rotation from k is ≥ min_angle (vs a plain loop)."""
    T = 300
    th = np.cumsum(rng.uniform(-0.5, 2.0, T))  # degrees, wandering
    R = _screw_motion([0.0, 0, 0], [0, 0, 1.0], np.radians(th))
    markers = R[:, None].apply(TETRA)
    markers[50:53] = np.nan  # poses missing: never a partner
    fha = dk.finite_helical_axes(markers, mode="step", min_angle=np.radians(10), rate=100.0)
    Q = dk.segment_poses(markers).poses.rotation
    ok = np.isfinite(Q).all(axis=(1, 2))
    for k in range(T):
        want = -1
        if ok[k]:
            for j in range(k + 1, T):
                c = 0.5 * (np.trace(Q[k].T @ Q[j]) - 1)
                if ok[j] and c <= np.cos(np.radians(10)):
                    want = j
                    break
        assert fha.end[k] == want, k
    v = fha.valid
    assert np.all(fha.angle[v] >= np.radians(10) - 1e-12)
    assert np.all(fha.small_angle[fha.end < 0])
    assert np.isnan(fha.times[fha.end < 0]).all()
    assert_close(fha.times[v], (fha.start[v] + fha.end[v]) / 200.0, rtol=1e-14)
    # steps that bridge the missing frames are flagged as gaps
    bridged = v & (fha.start < 53) & (fha.end >= 50)
    assert bridged.any() and np.all(fha.gap[bridged]) and not fha.gap[v & ~bridged].any()
    # max_step bounds the search
    short = dk.finite_helical_axes(markers, mode="step", min_angle=np.radians(10), max_step=3)
    assert np.all((short.end[short.end >= 0] - np.arange(T)[short.end >= 0]) <= 3)
    fixed = dk.finite_helical_axes(markers, mode="step", step=4)
    np.testing.assert_array_equal(fixed.end, np.where(np.arange(T) + 4 < T, np.arange(T) + 4, -1))


def test_fha_relative_to_moving_reference(rng):
    """Both segments carried by a common random motion: the relative axes are unchanged."""
    T = 40
    u = _unit([0.2, 1.0, 0.1])
    a = np.array([0.0, 0.0, 30.0])
    th = np.radians(np.linspace(0, 80, T))
    rel_motion = _screw_motion(a, u, th)
    carrier = dk.Displacement.exp(dk.DualVector(rng.standard_normal((T, 3)),
                                                100 * rng.standard_normal((T, 3))))
    ref_tpl = TETRA[:3] * 2.0 + np.array([0.0, 200.0, 0.0])
    seg = (carrier @ rel_motion)[:, None].apply(TETRA)
    ref = carrier[:, None].apply(ref_tpl)
    rel = dk.segment_poses(seg, ref)
    C0 = carrier[0]
    want = C0 @ rel_motion @ C0.inv()  # relative motion in the reference frame's coordinates
    assert rel.poses.allclose(want, rtol=1e-9, atol=1e-9)
    fha = dk.finite_helical_axes(seg, ref)
    v = fha.valid
    want_axis = C0 @ dk.DualVector.from_line(a, u)
    assert_close(fha.direction[v], np.broadcast_to(want_axis.real, (v.sum(), 3)), 1.0, 1e-9)
    assert np.all(fha.screws[v].distance_to(want_axis.line_point()) < 1e-7)
    assert fha.sigma[1] < 1e-9  # noise-free reference


# ------------------------------------------------------------------ gaps
def test_gaps_flagged_not_filled(rng):
    T = 30
    th = np.radians(np.linspace(0, 60, T))
    R = _screw_motion([5.0, 0, 0], [0, 0, 1.0], th)
    markers = R[:, None].apply(TETRA).copy()
    markers[10, 2] = np.nan  # one of four missing: pose from 3 markers, flagged
    markers[20, :2] = np.nan  # two missing: no pose
    rel = dk.segment_poses(markers)
    np.testing.assert_array_equal(np.flatnonzero(rel.gap), [10, 20])
    np.testing.assert_array_equal(np.flatnonzero(~rel.valid), [20])
    assert np.isnan(rel.poses.rotation[20]).all()  # not interpolated
    assert rel.poses[10].allclose(R[10], rtol=1e-10, atol=1e-10)
    assert rel.segment.n_used[10] == 3
    fha = dk.finite_helical_axes(markers)
    assert fha.gap[10] and fha.gap[20] and fha.valid[10] and not fha.valid[20]
    assert np.isnan(fha.direction[20]).all()
    isa = dk.instantaneous_helical_axes(markers, rate=100.0)
    # central differences: a missing pose makes its neighbours NaN, nothing is filled
    assert np.isnan(isa.angular_speed[19:22]).all()
    assert not isa.valid[19:22].any()
    assert isa.gap[9:12].all() and isa.gap[19:22].all() and not isa.gap[13:18].any()


def test_reference_frame_fallback(rng):
    R = _screw_motion([0.0, 0, 0], [0, 0, 1.0], np.radians(np.arange(10.0) * 5))
    markers = R[:, None].apply(TETRA).copy()
    markers[:3, 1] = np.nan
    rel = dk.segment_poses(markers, reference_frame=1)
    assert rel.reference_frame == 3  # first frame with all markers
    assert_close(rel.poses.rotation[3], np.eye(3), 1.0, 0.0)
    rel = dk.segment_poses(markers, reference_frame=-2)
    assert rel.reference_frame == 8
    markers[:, 1] = np.nan
    with pytest.raises(dk.errors.DegenerateMarkersError, match="no frame"):
        dk.segment_poses(markers)
    with pytest.raises(ValueError, match="frames"):
        dk.segment_poses(np.zeros((5, 4, 3)), np.zeros((6, 3, 3)))
    with pytest.raises(dk.errors.DegenerateMarkersError, match="3"):
        dk.segment_poses(np.zeros((5, 2, 3)))


# ------------------------------------------------------- instantaneous
@pytest.mark.parametrize("smoothing", [None, 8.0])
def test_isa_constant_screw_equals_axis(rng, smoothing):
    """A constant screw motion of the segment relative to a moving reference."""
    T, rate = 120, 100.0
    t = np.arange(T) / rate
    u = _unit([0.3, 0.4, -1.0])
    a = np.array([20.0, -10.0, 0.0])
    speed, pitch = 2.5, 4.0
    rel_motion = _screw_motion(a, u, speed * t, slide=pitch)
    carrier = dk.Displacement.exp(dk.DualVector(np.outer(t, [0.5, -1.0, 0.3]),
                                                np.outer(t, [30.0, 0.0, 10.0])))
    G0 = dk.Displacement.random(rng, translation_scale=50.0)
    carrier = carrier @ G0
    seg = (carrier @ rel_motion)[:, None].apply(TETRA)
    ref = carrier[:, None].apply(TETRA[:3] + [0.0, 150.0, 0.0])
    isa = dk.instantaneous_helical_axes(seg, ref, times=t, smoothing=smoothing)
    want = G0 @ dk.DualVector.from_line(a, u)  # axis in the reference's k0 coordinates
    assert isa.valid.all()
    assert_close(isa.direction, np.broadcast_to(want.real, (T, 3)), 1.0, 1e-8)
    assert np.all(isa.screws.distance_to(want.line_point()) < 1e-6)
    assert_close(isa.angular_speed, np.full(T, speed), speed, 1e-8)
    assert_close(isa.sliding_speed, np.full(T, speed * pitch), speed * pitch, 1e-7)
    assert_close(isa.pitch, np.full(T, pitch), pitch, 1e-7)
    np.testing.assert_array_equal(isa.start, np.arange(T))
    m = isa.mean()
    assert m.n == T and m.angular_spread < 1e-7 and m.distance_spread < 1e-6


def test_isa_slow_flag_and_time_required():
    t = np.arange(20) * 0.01
    th = np.where(t < 0.1, 0.1 * t, 0.1 * 0.1 + 3.0 * (t - 0.1))  # slow, then fast
    markers = _screw_motion([0.0, 0, 0], [0, 0, 1.0], th)[:, None].apply(TETRA)
    isa = dk.instantaneous_helical_axes(markers, times=t, min_speed=1.0)
    assert isa.slow[:8].all() and not isa.valid[:8].any() and isa.valid[12:].all()
    with pytest.raises(ValueError, match="times"):
        dk.instantaneous_helical_axes(markers)


def test_isa_error_estimate_matches_scatter(rng):
    """ISA of noisy central differences: scatter ≈ fha_error at angle ‖ω‖·2Δt."""
    T, rate, w = 4000, 100.0, 3.0
    t = np.arange(T) / rate
    markers = _screw_motion([20.0, 0, 0], [0, 0, 1.0], w * t)[:, None].apply(TETRA)
    markers = markers + SIGMA * rng.standard_normal(markers.shape)
    isa = dk.instantaneous_helical_axes(markers, rate=rate, sigma=SIGMA)
    v = isa.valid.copy()
    v[:5] = v[-5:] = False
    scatter = np.sqrt(np.mean(_line_angle(isa.direction[v], [0.0, 0, 1]) ** 2))
    want, _ = dk.biomech.fha_error(SIGMA, 4, R_SPREAD, w * 2 / rate)
    assert abs(scatter / want - 1) < 0.2
    assert abs(np.median(isa.direction_error[v]) / want - 1) < 0.1


# -------------------------------------------------------------- mean axis
def test_mean_axis_known_spread(rng):
    K_, sa, sd = 20000, np.radians(3.0), 2.0
    e = _unit([0.2, -0.3, 1.0])
    c = np.array([10.0, 20.0, 30.0])
    b1 = _unit(np.cross(e, [1.0, 0, 0]))
    b2 = np.cross(e, b1)
    g = rng.standard_normal((K_, 2))
    u = e + sa * (g[:, :1] * b1 + g[:, 1:] * b2)
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    h = rng.standard_normal((K_, 2))
    p = c + sd * (h[:, :1] * b1 + h[:, 1:] * b2)  # axis points in the plane through c
    flip = rng.random(K_) < 0.5
    u[flip] *= -1  # axis orientation is irrelevant
    lines = dk.DualVector.from_line(p, u)
    m = dk.mean_axis(lines, at=c)
    assert m.n == K_
    assert _line_angle(m.direction, e) < 1e-3
    assert np.linalg.norm(m.point - c) < 0.1
    # RMS angle of a 2-D normal tilt is σ√2; distance at c: offset ⊕ no lever arm
    assert abs(m.angular_spread / (sa * np.sqrt(2)) - 1) < 0.03
    assert abs(m.angular_spread_deg - np.degrees(m.angular_spread)) < 1e-12
    assert abs(m.distance_spread / (sd * np.sqrt(2)) - 1) < 0.03
    assert m.distance_to(c) < 0.1
    # the line does not depend on `at`; the waist is close to c here
    m2 = dk.mean_axis(lines)
    assert_close(m2.direction, m.direction, 1.0, 1e-12)
    assert float(m.distance_to(m2.point)) < 1e-9
    # orientation rule (the majority of the u) and `orient`
    assert (u @ m.direction).sum() >= 0
    m3 = dk.mean_axis(lines, orient=-e)
    assert_close(m3.direction, -m.direction, 1.0, 1e-12)
    # weights: zero weights drop axes, per-axis arrays are NaN there
    w = np.ones(K_)
    w[:10] = 0.0
    m4 = dk.mean_axis(lines, w)
    assert m4.n == K_ - 10 and np.isnan(m4.angles[:10]).all()


def test_mean_axis_exact_and_inputs():
    u = _unit([0.0, 1.0, 1.0])
    s = dk.Screw.from_point_direction(np.broadcast_to([1.0, 0, 0], (5, 3)), u, 0.5, 0.0)
    m = dk.mean_axis(s)
    assert m.angular_spread == 0 and m.distance_spread < 1e-15
    assert_close(m.point, [1.0, 0, 0], 1.0, 1e-12)  # parallel axes: the point nearest the origin
    assert m.line.is_unit()
    with pytest.raises(ValueError, match="no usable"):
        dk.mean_axis(s, np.zeros(5))
    with pytest.raises(TypeError):
        dk.mean_axis(np.zeros((5, 3)))
    # two lines crossing at 60°: mean along the bisector, through the crossing point
    c60 = [np.cos(np.pi / 3), np.sin(np.pi / 3), 0.0]
    lines = dk.DualVector.from_line([[0.0, 0, 5], [0.0, 0, 5]], [[1.0, 0, 0], c60])
    m = dk.mean_axis(lines)
    assert_close(m.point, [0.0, 0, 5], 1.0, 1e-12)
    assert_close(m.direction, [np.cos(np.pi / 6), np.sin(np.pi / 6), 0.0], 1.0, 1e-12)
    assert abs(m.angular_spread - np.pi / 6) < 1e-12


def test_helical_axes_mean_uses_valid_only():
    th = np.radians([0.0, 1.0, 20.0, 40.0])
    markers = _screw_motion([3.0, 0, 0], [0, 0, 1.0], th)[:, None].apply(TETRA)
    fha = dk.finite_helical_axes(markers)
    m = fha.mean()
    assert m.n == 2
    assert_close(m.point, [3.0, 0, 0], 1.0, 1e-9)
    assert_close(fha.closest_points([3.0, 0, 7.0])[2:], [[3.0, 0, 7.0]] * 2, 1.0, 1e-9)


def test_mean_axis_robust_leaves_out_outliers(rng):
    e = _unit([0.1, -0.2, 1.0])
    b1 = _unit(np.cross(e, [1.0, 0, 0]))
    b2 = np.cross(e, b1)
    K_, n_out = 300, 30
    g = rng.standard_normal((K_, 2))
    u = e + np.radians(2.0) * (g[:, :1] * b1 + g[:, 1:] * b2)
    p = 5.0 * (rng.standard_normal((K_, 1)) * b1 + rng.standard_normal((K_, 1)) * b2)
    u[:n_out] = rng.standard_normal((n_out, 3))  # outliers: random lines far away
    p[:n_out] += 200.0 * rng.standard_normal((n_out, 3))
    lines = dk.DualVector.from_line(p, u)
    plain = dk.mean_axis(lines)
    rob = dk.mean_axis(lines, robust=True)
    assert not plain.outliers.any()
    assert rob.outliers[:n_out].sum() >= n_out - 2 and rob.outliers[n_out:].sum() <= 15
    assert _line_angle(rob.direction, e) < np.radians(0.5)
    assert _line_angle(rob.direction, e) < _line_angle(plain.direction, e)
    assert rob.n == K_ - int(rob.outliers.sum())
    assert rob.angular_spread < plain.angular_spread
    # outliers keep their (large) angles in the per-axis arrays
    assert np.isfinite(rob.angles[:n_out]).all()
    # clean data: (almost) nothing is left out, and the mean is the plain one
    clean = dk.DualVector.from_line(p[n_out:], u[n_out:])
    rc, pc = dk.mean_axis(clean, robust=True), dk.mean_axis(clean)
    # a 3σ cut of 2-D errors leaves out ~2 × 1.1 % of clean axes (angle or distance)
    assert rc.outliers.sum() <= 15
    assert _line_angle(rc.direction, pc.direction) < np.radians(0.1)


def test_mean_axis_robust_cut_is_three_sigma_of_a_two_dimensional_error(rng):
    """Angles and distances to the mean axis are sizes of 2-D errors (Rayleigh): the robust
    standard deviation is median / √(2 ln 2), and the 3σ cut leaves out e^(-9/2) = 1.11 % of
    Gaussian axes in angle and as many in distance — not the ~1e-6 of the 1-D MAD factor
    (whose "3σ" is 5.2σ)."""
    e = np.array([0.0, 0.0, 1.0])
    K_ = 20000
    sa, sd = np.radians(1.0), 2.0
    g = rng.standard_normal((K_, 4))
    u = e + sa * np.column_stack([g[:, 0], g[:, 1], np.zeros(K_)])
    p = sd * np.column_stack([g[:, 2], g[:, 3], np.zeros(K_)])
    m = dk.mean_axis(dk.DualVector.from_line(p, u), robust=True)
    frac = m.outliers.mean()
    expected = 1 - (1 - np.exp(-4.5)) ** 2  # 2.2 %
    assert abs(frac - expected) < 0.006, frac
    # the cut itself: the largest kept angle and distance are close to 3σ (the median of the
    # kept axes shrinks a little as the tail goes: within 3 %)
    kept = ~m.outliers
    assert np.nanmax(m.angles[kept]) == pytest.approx(3 * sa, rel=0.03)
    assert np.nanmax(m.distances[kept]) == pytest.approx(3 * sd, rel=0.03)
    # the factor: median of the size of a 2-D isotropic Gaussian of σ = 1
    from dualkin.biomech.mean_axis import _RAYLEIGH_MEDIAN
    r = np.hypot(*rng.standard_normal((2, 200000)))
    assert np.median(r) == pytest.approx(_RAYLEIGH_MEDIAN, rel=0.01)
    assert _RAYLEIGH_MEDIAN == pytest.approx(np.sqrt(2 * np.log(2)), rel=1e-15)


def test_mean_axis_of_one_unbatched_line() -> None:
    line = dk.DualVector.from_line([0.0, 2.0, 0.0], [1.0, 0.0, 0.0])
    m = dk.mean_axis(line)
    assert m.n == 1 and m.angular_spread_deg == 0.0
    np.testing.assert_allclose(m.direction, [1.0, 0.0, 0.0])
    np.testing.assert_allclose(m.point, [0.0, 2.0, 0.0], atol=1e-15)


# ------------------------------------------- small behaviours (docstring examples)
def test_reprs_are_short():
    from dualkin.demo import simulate_joint

    demo = simulate_joint(n_frames=150)
    axes = dk.finite_helical_axes(demo.markers.select("ForearmR*"),
                                  demo.markers.select("ArmR*"), min_angle=np.radians(10))
    text = repr(axes.mean())
    assert text.startswith("MeanAxis(") and "\n" not in text and len(text) < 300


# ------------------------------------------------------ cluster fit residual (issue 9)
def test_fit_residual_flags_a_displaced_marker_in_either_cluster() -> None:
    from dualkin.demo import simulate_joint

    md = simulate_joint(n_frames=150, seed=3).markers
    seg, ref = md.select("ForearmR*"), md.select("ArmR*")
    pts_ref = np.array(ref.points)
    pts_ref[100:110, 2] += [0.0, 30.0, 0.0]  # the reference cluster this time
    rel = dk.segment_poses(seg, pts_ref)
    assert rel.segment_rms.shape == rel.reference_rms.shape == (150,)
    assert rel.segment_rms[rel.reference_frame] < 1e-9
    flag = rel.residual_flag()
    assert np.flatnonzero(flag).tolist() == list(range(100, 110))
    (ms, ts), (mr, tr) = rel.residual_threshold()
    assert ts == pytest.approx(5 * ms) and tr == pytest.approx(5 * mr)
    assert 0.1 < ms < 1.0  # 0.5 mm of noise
    # a looser factor flags fewer frames, never more
    assert not (rel.residual_flag(100.0) & ~flag).any()
    with pytest.raises(ValueError, match="factor must be a finite number > 0"):
        rel.residual_flag(float("nan"))


def test_fit_residual_of_exact_data_flags_nothing() -> None:
    """Noise-free markers: residuals are rounding noise, the floor keeps them unflagged."""
    from dualkin.demo import simulate_joint

    md = simulate_joint(n_frames=80, seed=0, noise_mm=0.0).markers
    rel = dk.segment_poses(md.select("ForearmR*"), md.select("ArmR*"))
    assert np.nanmax(rel.segment_rms) < 1e-9
    assert not rel.residual_flag().any()
    lab = dk.segment_poses(md.select("ForearmR*"))
    assert lab.reference_rms is None and not lab.residual_flag().any()
    assert np.isnan(lab.residual_threshold()[1][0])


def test_axes_analysis_reports_the_residual() -> None:
    from dualkin.demo import simulate_joint

    md = simulate_joint(n_frames=120, seed=2).markers
    pts = np.array(md.points)
    pts[40:50, md.labels.index("ForearmR3")] += [0.0, 0.0, 40.0]
    data = dk.io.MarkerData(md.labels, pts, md.rate, md.units, first_frame=7)
    res = dk.analyse_axes(data, ["ForearmR*"], ["ArmR*"], bootstrap=0)
    cols = res.columns()
    # rows 40-49 with first_frame 7: the file's frames 48-57 (frame numbers count from 1)
    assert cols["frame"][cols["residual_flag"]].tolist() == list(range(48, 58))
    np.testing.assert_array_equal(cols["segment_rms"], res.rel.segment_rms)
    assert "10 frames above 5 x the median flagged" in res.summary()
    assert res.meta()["fit_residual"]["flagged_frames"] == 10
    assert res.meta()["first_frame"] == 8  # the file's number of the first frame analysed


def test_segment_poses_checks_only_the_template_frame(rng, monkeypatch):
    """A usable reference frame is the only frame checked as a template (no pass over all)."""
    import dualkin.biomech.segments as segments

    tpl = rng.standard_normal((4, 3)) * 50
    R = dk.Displacement.random(rng, 500)
    markers = R[:, None].apply(tpl)
    checked = []
    real = segments._usable

    def spy(seg, ref, frames, tol):
        out = real(seg, ref, frames, tol)
        checked.append(len(out))
        return out

    monkeypatch.setattr(segments, "_usable", spy)
    rel = dk.segment_poses(markers, markers[:, ::-1] * 1.0, reference_frame=17)
    assert rel.reference_frame == 17 and checked == [1]
    checked.clear()
    markers[17, 2] = np.nan  # unusable: the template falls forward to the next usable frame
    markers[:5, 0] = np.nan
    rel = dk.segment_poses(markers, reference_frame=17)
    assert rel.reference_frame == 18
    assert checked[0] == 1 and sum(checked) < 500
    markers[400:, 1] = np.nan  # none usable after k0 = 450: the first usable frame of the trial
    rel = dk.segment_poses(markers, reference_frame=450)
    assert rel.reference_frame == 5


@pytest.mark.parametrize("backend", ["numpy", "numba"])
def test_coincident_markers_are_never_a_template(backend) -> None:
    """All markers at one point (zeros for missing markers): degenerate, never the template."""
    if backend == "numba":
        pytest.importorskip("numba")
    rng = np.random.default_rng(5)
    tpl = rng.normal(size=(4, 3)) * 50
    R = dk.Displacement.exp(dk.DualVector(np.linspace(0, 1, 40)[:, None] * [0, 0, 1.0], 0.0))
    m = R[:, None].apply(tpl).copy()
    m[0] = 0.0
    m[5] = 7.0
    old = dk.get_backend()
    try:
        dk.set_backend(backend)
        fit = dk.fit_displacement(np.zeros((3000, 4, 3)), m[1:2].repeat(3000, 0))
        assert not fit.valid.any()
        assert (fit.reason == dk.estimate.PoseStatus.COLLINEAR).all()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", dk.estimate.DegenerateFramesWarning)
            rel = dk.segment_poses(m, reference_frame=0)
        assert rel.reference_frame == 1  # falls forward to the next usable frame
        assert rel.valid[1:5].all() and not rel.valid[0] and not rel.valid[5]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", dk.estimate.DegenerateFramesWarning)
            rel = dk.segment_poses(m, reference_frame=5)
        assert rel.reference_frame == 6
    finally:
        dk.set_backend(old)
