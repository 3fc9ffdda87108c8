"""Poses from lines and from marker sets (dualkin.estimate).

Expected values come from the generating displacement (exact data), from a
reference Kabsch written here (np.linalg.svd per trial, in a loop) and from
scipy's ``Rotation.align_vectors``.
"""

from __future__ import annotations

import warnings
import zlib
from typing import Any

import numpy as np
import pytest

import dualkin as dk
from dualkin.estimate.points import PoseStatus
from strategies import BATCH_SHAPES, assert_close

Rotation = pytest.importorskip("scipy.spatial.transform").Rotation


def _moved(R: dk.Displacement, p: np.ndarray) -> np.ndarray:
    """R applied to marker sets p of shape R.shape + (n, 3)."""
    return R[..., None].apply(p) if R.shape else R.apply(p)


def _cloud(rng: np.random.Generator, shape: tuple[int, ...], n: int,
           scale: float = 1.0) -> np.ndarray:
    return scale * rng.standard_normal((*shape, n, 3))


def _rot_err(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Angle of A Bᵀ, shape (...)."""
    M = A @ np.swapaxes(B, -1, -2)
    c = np.clip(0.5 * (np.trace(M, axis1=-2, axis2=-1) - 1.0), -1.0, 1.0)
    s = 0.5 * np.linalg.norm(
        np.stack([M[..., 2, 1] - M[..., 1, 2], M[..., 0, 2] - M[..., 2, 0],
                  M[..., 1, 0] - M[..., 0, 1]], axis=-1), axis=-1)
    return np.arctan2(s, c)


def _reference_kabsch(p0: np.ndarray, p1: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Textbook Kabsch for one frame (loop-free reference, unweighted)."""
    c0, c1 = p0.mean(axis=0), p1.mean(axis=0)
    H = (p0 - c0).T @ (p1 - c1)
    U, _, Vt = np.linalg.svd(H)
    d = np.sign(np.linalg.det(Vt.T @ U.T))
    Q = Vt.T @ np.diag([1.0, 1.0, d]) @ U.T
    return Q, c1 - Q @ c0


def _det(Q: np.ndarray) -> np.ndarray:
    return np.linalg.det(Q)


# ----------------------------------------------------------- exact recovery
@pytest.mark.parametrize("method", ["svd", "lines"])
@pytest.mark.parametrize("n", [3, 4, 7])
def test_points_exact_recovery(batch_shape, rng, method, n):
    R = dk.Displacement.random(rng, batch_shape)
    p0 = _cloud(rng, batch_shape, n)
    est = dk.estimate.displacement_from_points(p0, _moved(R, p0), method=method)
    assert est.shape == batch_shape
    assert_close(est.rotation, R.rotation, 1.0, 1e-12, "Q")
    assert_close(est.translation, R.translation, 1.0 + np.abs(R.translation), 1e-12, "rho")
    assert_close(_det(est.rotation), np.ones(batch_shape), 1.0, 1e-12, "det")


@pytest.mark.parametrize("n", [3, 5])
def test_lines_exact_recovery(batch_shape, rng, n):
    R = dk.Displacement.random(rng, batch_shape)
    pts = rng.standard_normal((*batch_shape, n, 3))
    dirs = rng.standard_normal((*batch_shape, n, 3))
    lines0 = dk.DualVector.from_line(pts, dirs)
    lines1 = R[..., None] @ lines0 if batch_shape else R @ lines0
    est = dk.estimate.displacement_from_lines(lines0, lines1)
    assert est.shape == batch_shape
    assert_close(est.rotation, R.rotation, 1.0, 1e-12, "Q")
    assert_close(est.translation, R.translation, 1.0 + np.abs(R.translation), 1e-12, "rho")


def test_lines_labelled_equal_unit(rng):
    """Labels (λ = a + ε a0, a > 0) do not change the result: lines are normalised."""
    R = dk.Displacement.random(rng, (4,))
    lines0 = dk.DualVector.from_line(rng.standard_normal((4, 3, 3)), rng.standard_normal((4, 3, 3)))
    lines1 = R[:, None] @ lines0
    lab = dk.DualNumber(rng.uniform(0.5, 3.0, (4, 3)), rng.standard_normal((4, 3)))
    lab1 = dk.DualNumber(rng.uniform(0.5, 3.0, (4, 3)), rng.standard_normal((4, 3)))
    est = dk.estimate.displacement_from_lines(lines0 * lab, lines1 * lab1)
    assert est.allclose(R, rtol=1e-11, atol=1e-11)


def test_lines_and_svd_agree_on_exact_data(rng):
    R = dk.Displacement.random(rng, (3, 1, 2), translation_scale=100.0)
    p0 = _cloud(rng, (3, 1, 2), 5, scale=50.0)
    p1 = _moved(R, p0)
    a = dk.estimate.displacement_from_points(p0, p1, method="svd")
    b = dk.estimate.displacement_from_points(p0, p1, method="lines")
    assert_close(a.rotation, b.rotation, 1.0, 1e-12)
    assert_close(a.translation, b.translation, 100.0, 1e-12)


def test_broadcast_template_against_trajectory(rng):
    """One reference set (n, 3) against (T, n, 3): equals the per-frame calls."""
    R = dk.Displacement.random(rng, (6,))
    p0 = _cloud(rng, (), 4)
    p1 = R[:, None].apply(p0) + 0.01 * rng.standard_normal((6, 4, 3))
    est = dk.estimate.displacement_from_points(p0, p1)
    for k in range(6):
        one = dk.estimate.displacement_from_points(p0, p1[k])
        assert_close(est.rotation[k], one.rotation, 1.0, 1e-13)
        assert_close(est.translation[k], one.translation, 1.0, 1e-13)


# ----------------------------------------------------------------- noise
def test_svd_is_kabsch_and_no_worse_than_lines(rng):
    """Noisy markers, many trials: the svd pose equals scipy's and a reference Kabsch,
    and its error is no larger (on average) than the lines construction's."""
    trials, n = 400, 5
    R = dk.Displacement.random(rng, (trials,), translation_scale=0.2)
    p0 = _cloud(rng, (trials,), n, scale=0.05)
    sigma = 5e-4
    noisy0 = p0 + sigma * rng.standard_normal(p0.shape)
    noisy1 = R[:, None].apply(p0) + sigma * rng.standard_normal(p0.shape)
    svd = dk.estimate.displacement_from_points(noisy0, noisy1)
    lines = dk.estimate.displacement_from_points(noisy0, noisy1, method="lines")
    err_svd = _rot_err(svd.rotation, R.rotation)
    err_lines = _rot_err(lines.rotation, R.rotation)
    ref_err = np.empty(trials)
    for k in range(trials):
        Qk, rk = _reference_kabsch(noisy0[k], noisy1[k])
        assert_close(svd.rotation[k], Qk, 1.0, 1e-10, "vs reference Kabsch")
        assert_close(svd.translation[k], rk, 1.0, 1e-10, "vs reference Kabsch (rho)")
        c0, c1 = noisy0[k].mean(axis=0), noisy1[k].mean(axis=0)
        rot, _ = Rotation.align_vectors(noisy1[k] - c1, noisy0[k] - c0)
        assert_close(svd.rotation[k], rot.as_matrix(), 1.0, 1e-9, "vs scipy")
        ref_err[k] = _rot_err(Qk, R.rotation[k])
    assert np.all(err_svd <= ref_err + 1e-12)
    assert np.sqrt(np.mean(err_svd**2)) <= np.sqrt(np.mean(err_lines**2))
    # both are proper everywhere
    assert_close(_det(svd.rotation), np.ones(trials), 1.0, 1e-12)
    assert_close(_det(lines.rotation), np.ones(trials), 1.0, 1e-12)


def test_lines_noisy_three_projected_to_proper(rng):
    """n = 3 noisy lines: the exact tensor is not orthogonal; the result is its projection."""
    R = dk.Displacement.random(rng, (50,))
    lines0 = dk.DualVector.from_line(rng.standard_normal((50, 3, 3)),
                                     rng.standard_normal((50, 3, 3)))
    lines1 = R[:, None] @ lines0
    noisy = dk.DualVector(lines1.real + 1e-3 * rng.standard_normal(lines1.real.shape),
                          lines1.dual + 1e-3 * rng.standard_normal(lines1.dual.shape))
    est = dk.estimate.displacement_from_lines(lines0, noisy)
    Q = est.rotation
    assert_close(Q @ np.swapaxes(Q, -1, -2), np.broadcast_to(np.eye(3), Q.shape), 1.0, 1e-12)
    assert_close(_det(Q), np.ones(50), 1.0, 1e-12)
    assert np.median(_rot_err(Q, R.rotation)) < 1e-2  # random triples can be ill-conditioned
    # the projection: Q is the polar factor of Re(f_i ⊗ e^i), ρ = vect(Du · Qᵀ)
    u0, u1 = lines0.normalized(), noisy.normalized()
    T = dk.DualTensor.from_basis_images([u0[:, i] for i in range(3)],
                                        [u1[:, i] for i in range(3)])
    U, _, Vt = np.linalg.svd(T.real)
    assert_close(Q, U @ Vt, 1.0, 1e-10)  # det(U Vᵀ) = +1 here (small noise)
    M = T.dual @ np.swapaxes(Q, -1, -2)
    rho = 0.5 * np.stack([M[:, 2, 1] - M[:, 1, 2], M[:, 0, 2] - M[:, 2, 0],
                          M[:, 1, 0] - M[:, 0, 1]], axis=-1)
    assert_close(est.translation, rho, 1.0 + np.abs(rho), 1e-10)


# --------------------------------------------------------------- weights
def test_weights_zero_ignores_outlier(rng):
    R = dk.Displacement.random(rng, (3,))
    p0 = _cloud(rng, (3,), 5)
    p1 = R[:, None].apply(p0)
    p1[:, 4] += 10.0  # a wild marker
    w = np.array([1.0, 1.0, 1.0, 1.0, 0.0])
    for method in ("svd", "lines"):
        est = dk.estimate.displacement_from_points(p0, p1, weights=w, method=method)
        assert est.allclose(R, rtol=1e-11, atol=1e-11), method
    fit = dk.fit_displacement(p0, p1, weights=w)
    np.testing.assert_array_equal(fit.n_used, [4, 4, 4])


def test_weight_two_equals_duplicate_marker(rng):
    p0 = _cloud(rng, (), 4)
    p1 = dk.Displacement.random(rng).apply(p0) + 0.05 * rng.standard_normal((4, 3))
    a = dk.estimate.displacement_from_points(p0, p1, weights=[2.0, 1.0, 1.0, 1.0])
    b = dk.estimate.displacement_from_points(np.vstack([p0, p0[:1]]), np.vstack([p1, p1[:1]]))
    assert a.allclose(b, rtol=1e-12, atol=1e-12)


def test_lines_weights(rng):
    """Weighted least squares on lines: a zero weight removes a corrupted line."""
    R = dk.Displacement.random(rng, (2,))
    lines0 = dk.DualVector.from_line(rng.standard_normal((2, 5, 3)), rng.standard_normal((2, 5, 3)))
    lines1 = R[:, None] @ lines0
    bad = dk.DualVector(lines1.real.copy(), lines1.dual.copy() + np.array([0, 0, 0, 0, 1.0])[
        None, :, None])
    w = np.array([1.0, 2.0, 1.0, 0.5, 0.0])
    est = dk.estimate.displacement_from_lines(lines0, bad, weights=w)
    assert est.allclose(R, rtol=1e-11, atol=1e-11)
    with pytest.raises(ValueError, match="weights"):
        dk.estimate.displacement_from_lines(lines0, lines1, weights=[1.0, -1.0, 1.0, 1.0, 1.0])


def test_bad_weights_raise(rng):
    p = _cloud(rng, (), 4)
    with pytest.raises(ValueError, match="weights"):
        dk.estimate.displacement_from_points(p, p, weights=[1.0, np.nan, 1.0, 1.0])
    with pytest.raises(ValueError, match="broadcast"):
        dk.estimate.displacement_from_points(p, p, weights=[1.0, 1.0])


# ------------------------------------------------------------ reflection
def test_planar_markers_proper(rng):
    """Coplanar markers: H has rank 2, the det fix must still give the exact rotation."""
    R = dk.Displacement.random(rng, (20,))
    p0 = _cloud(rng, (20,), 5)
    p0[..., 2] = 0.0
    for method in ("svd", "lines"):
        est = dk.estimate.displacement_from_points(p0, R[:, None].apply(p0), method=method)
        assert_close(_det(est.rotation), np.ones(20), 1.0, 1e-12)
        assert est.allclose(R, rtol=1e-10, atol=1e-10), method


def test_mirrored_markers_give_best_proper_rotation(rng):
    """A mirrored set has no rigid fit; the result is the best *proper* rotation."""
    p0 = _cloud(rng, (), 6)
    p1 = p0 * np.array([1.0, 1.0, -1.0])  # a reflection
    est = dk.estimate.displacement_from_points(p0, p1)
    assert abs(_det(est.rotation) - 1.0) < 1e-12
    c0, c1 = p0.mean(axis=0), p1.mean(axis=0)
    rot, _ = Rotation.align_vectors(p1 - c1, p0 - c0)
    assert_close(est.rotation, rot.as_matrix(), 1.0, 1e-9)
    est_l = dk.estimate.displacement_from_points(p0, p1, method="lines")
    assert abs(_det(est_l.rotation) - 1.0) < 1e-12


# ------------------------------------------------------------- degenerate
def _frames(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, dk.Displacement]:
    """Eight frames of 4 markers with defects at known frames."""
    R = dk.Displacement.random(rng, (8,))
    p0 = _cloud(rng, (), 4)
    p1 = R[:, None].apply(p0).copy()
    p1[1, 0] = np.nan  # one missing: still fine (3 left)
    p1[2, :2] = np.nan  # two left
    p1[3] = np.nan  # all missing
    line = np.array([[0.0, 0, 0], [1, 1, 1], [2, 2, 2], [3, 3, 3]])
    p1[5] = line  # collinear in the second set
    return p0, p1, R


def test_degenerate_frames_report(rng):
    p0, p1, R = _frames(rng)
    fit = dk.fit_displacement(p0, p1)
    np.testing.assert_array_equal(fit.valid, [1, 1, 0, 0, 1, 0, 1, 1])
    np.testing.assert_array_equal(fit.n_used, [4, 3, 2, 0, 4, 4, 4, 4])
    np.testing.assert_array_equal(
        fit.reason, [0, 0, PoseStatus.TOO_FEW_MARKERS, PoseStatus.NO_MARKERS, 0,
                     PoseStatus.COLLINEAR, 0, 0])
    assert np.isnan(fit.displacement.rotation[[2, 3, 5]]).all()
    assert np.isnan(fit.rms[[2, 3, 5]]).all()
    good = fit.valid
    assert fit.displacement[good].allclose(R[good], rtol=1e-11, atol=1e-11)
    assert np.all(fit.rms[good] < 1e-12)
    assert fit.n_invalid == 3
    text = fit.describe()
    assert "3 of 8 frames" in text and "(2,)" in text and "(3,)" in text and "(5,)" in text


def test_missing_marker_equals_fit_without_it(rng):
    p0 = _cloud(rng, (), 5)
    p1 = dk.Displacement.random(rng).apply(p0) + 0.05 * rng.standard_normal((5, 3))
    q1 = p1.copy()
    q1[2] = np.nan
    a = dk.estimate.displacement_from_points(p0, q1)
    b = dk.estimate.displacement_from_points(np.delete(p0, 2, axis=0), np.delete(p1, 2, axis=0))
    assert a.allclose(b, rtol=1e-12, atol=1e-12)
    q0 = p0.copy()
    q0[2] = np.nan  # missing in the first set counts the same
    assert dk.estimate.displacement_from_points(q0, p1).allclose(b, rtol=1e-12, atol=1e-12)


def test_on_invalid_modes(rng):
    p0, p1, _ = _frames(rng)
    with pytest.warns(dk.estimate.DegenerateFramesWarning, match=r"3 of 8 frames.*\(5,\)"):
        out = dk.estimate.displacement_from_points(p0, p1)
    assert np.isnan(out.translation[3]).all()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        dk.estimate.displacement_from_points(p0, p1, on_invalid="nan")
    with pytest.raises(dk.errors.DegenerateMarkersError, match=r"\(2,\), \(3,\), \(5,\)"):
        dk.estimate.displacement_from_points(p0, p1, on_invalid="raise")
    with pytest.raises(ValueError, match="on_invalid"):
        dk.estimate.displacement_from_points(p0, p1, on_invalid="ignore")
    assert issubclass(dk.estimate.DegenerateFramesWarning, UserWarning)


@pytest.mark.parametrize("scale", [1e-3, 1.0, 1e3])
def test_collinear_test_is_scale_free(rng, scale):
    base = np.array([[0.0, 0, 0], [1, 0, 0], [2, 0, 0], [3, 0, 0]])
    off = np.array([[0.0, 0, 0], [0, 0, 0], [0, 1, 0], [0, 0, 0]])
    # s2/s1 ≈ 0.27·eps_off: collinear below 1e-3, fine above
    near = scale * (base + 1e-5 * off)
    fine = scale * (base + 0.5 * off)
    fit = dk.fit_displacement(np.stack([near, fine]), np.stack([near, fine]))
    np.testing.assert_array_equal(fit.reason, [PoseStatus.COLLINEAR, 0])
    fit = dk.fit_displacement(near, near, collinear_tol=1e-8)
    assert bool(fit.valid)


def test_all_nan_batch_unbatched(rng):
    p = _cloud(rng, (), 4)
    with pytest.warns(dk.estimate.DegenerateFramesWarning, match="1 of 1"):
        out = dk.estimate.displacement_from_points(p, np.full((4, 3), np.nan))
    assert out.shape == () and np.isnan(out.rotation).all()


def test_min_markers(rng):
    p0 = _cloud(rng, (), 5)
    p1 = p0.copy()
    p1[0] = np.nan
    fit = dk.fit_displacement(p0, p1, min_markers=5)
    assert fit.reason == PoseStatus.TOO_FEW_MARKERS and "fewer than 5" in fit.describe()
    with pytest.raises(ValueError, match="min_markers"):
        dk.fit_displacement(p0, p1, min_markers=2)
    with pytest.raises(dk.errors.DegenerateMarkersError, match="min_markers"):
        dk.fit_displacement(p0, p1, min_markers=6)


# ----------------------------------------------------------- shape errors
def test_shape_errors(rng):
    a = _cloud(rng, (), 4)
    with pytest.raises(ValueError, match=r"\(4, 3\).*\(5, 3\)"):
        dk.estimate.displacement_from_points(a, _cloud(rng, (), 5))
    with pytest.raises(ValueError, match=r"\(2, 4, 3\).*\(3, 4, 3\)"):
        dk.estimate.displacement_from_points(_cloud(rng, (2,), 4), _cloud(rng, (3,), 4))
    with pytest.raises(ValueError, match=r"\(4, 2\)"):
        dk.estimate.displacement_from_points(a[:, :2], a[:, :2])
    with pytest.raises(dk.errors.DegenerateMarkersError, match="at least 3"):
        dk.estimate.displacement_from_points(a[:2], a[:2])
    with pytest.raises(ValueError, match="method"):
        dk.estimate.displacement_from_points(a, a, method="quaternion")


def test_lines_errors(rng):
    e = dk.DualVector.from_line(np.zeros((3, 3)), np.eye(3))
    with pytest.raises(ValueError, match="at least 3"):
        dk.estimate.displacement_from_lines(e[:2], e[:2])
    with pytest.raises(ValueError, match="different numbers"):
        dk.estimate.displacement_from_lines(
            e, dk.DualVector.from_line(np.zeros((4, 3)), np.ones((4, 3))))
    with pytest.raises(TypeError):
        dk.estimate.displacement_from_lines(np.eye(3), e)
    # coplanar directions (three lines): no dual basis, the batch index is named
    good = dk.DualVector.from_line(rng.standard_normal((3, 3)), rng.standard_normal((3, 3)))
    flat = dk.DualVector.from_line(rng.standard_normal((3, 3)),
                                   [[1.0, 0, 0], [0, 1.0, 0], [1.0, 1.0, 0]])
    batch = dk.DualVector(np.stack([good.real, flat.real]), np.stack([good.dual, flat.dual]))
    with pytest.raises(dk.errors.DegenerateBasisError, match=r"\(1,\)"):
        dk.estimate.displacement_from_lines(batch, batch)
    # parallel directions (least squares, n > 3)
    par = dk.DualVector.from_line(rng.standard_normal((2, 4, 3)),
                                  np.broadcast_to([0.0, 0.0, 1.0], (2, 4, 3)))
    par = dk.DualVector(np.stack([rng.standard_normal((4, 3)), par.real[1]]),
                        np.zeros((2, 4, 3)))
    with pytest.raises(dk.errors.DegenerateBasisError, match=r"parallel.*\(1,\)"):
        dk.estimate.displacement_from_lines(par, par)
    zero = dk.DualVector(np.zeros((3, 3)), np.eye(3))
    with pytest.raises(dk.errors.DegenerateBasisError, match="zero direction"):
        dk.estimate.displacement_from_lines(zero, zero)


def test_lines_nan_propagates(rng):
    R = dk.Displacement.random(rng, (3,))
    lines0 = dk.DualVector.from_line(rng.standard_normal((3, 4, 3)), rng.standard_normal((3, 4, 3)))
    lines1 = R[:, None] @ lines0
    real = lines1.real.copy()
    real[1, 2] = np.nan
    est = dk.estimate.displacement_from_lines(lines0, dk.DualVector(real, lines1.dual))
    assert np.isnan(est.rotation[1]).all()
    assert est[[0, 2]].allclose(R[[0, 2]], rtol=1e-11, atol=1e-11)


def test_batch_equals_loop(rng):
    """A broadcast batch result equals the per-element results."""
    shape = BATCH_SHAPES[-1]
    R = dk.Displacement.random(rng, shape)
    p0 = _cloud(rng, shape, 4)
    p1 = _moved(R, p0) + 0.01 * rng.standard_normal(p0.shape)
    est = dk.estimate.displacement_from_points(p0, p1)
    for idx in np.ndindex(*shape):
        one = dk.estimate.displacement_from_points(p0[idx], p1[idx])
        assert_close(est.rotation[idx], one.rotation, 1.0, 1e-13)
        assert_close(est.translation[idx], one.translation, 1.0, 1e-13)


def test_rms_residual_matches_noise(rng):
    """E Σ‖r‖² = 2σ²(3n − 6) for noise σ in both sets: rms² ≈ 2σ²(3n − 6)/n."""
    n, sigma, trials = 6, 1e-3, 4000
    p0 = _cloud(rng, (), n, scale=0.05)
    R = dk.Displacement.random(rng, (trials,))
    a = p0 + sigma * rng.standard_normal((trials, n, 3))
    b = R[:, None].apply(p0) + sigma * rng.standard_normal((trials, n, 3))
    fit = dk.fit_displacement(a, b)
    want = np.sqrt(2 * sigma**2 * (3 * n - 6) / n)
    assert abs(np.sqrt(np.mean(fit.rms**2)) / want - 1.0) < 0.03


@pytest.mark.parametrize("tol", [float("nan"), float("inf"), -1.0, 0.0])
def test_fits_refuse_a_bad_tolerance(tol: float) -> None:
    p0 = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])
    with pytest.raises(ValueError, match="collinear_tol must be a finite number > 0"):
        dk.fit_displacement(p0, p0, collinear_tol=tol)
    with pytest.raises(ValueError, match="collinear_tol must be"):
        dk.segment_poses(np.stack([p0, p0]), collinear_tol=tol)
    lines = dk.DualVector(np.eye(3), np.zeros((3, 3)))
    with pytest.raises(ValueError, match="displacement_from_lines: tol must be"):
        dk.estimate.displacement_from_lines(lines, lines, tol=tol)


# ----------------------------------------------------- the QCP solver itself
@pytest.mark.parametrize("n_markers", [3, 4, 8])
@pytest.mark.parametrize("angle", [0.0, 1e-9, 1e-4, 1.0, np.pi - 1e-8, np.pi])
@pytest.mark.parametrize("noise", [0.0, 1e-3, 30.0])
def test_qcp_equals_kabsch(n_markers: int, angle: float, noise: float,
                           rng: np.random.Generator) -> None:
    """The QCP rotation is the SVD's (to rounding, scaled by the conditioning s₂/s₁) at the edge
    angles, with 3 markers and with noise as large as the cluster."""
    tpl = rng.standard_normal((n_markers, 3)) * 30.0
    axis = np.array([0.3, -0.8, 0.52]) / np.linalg.norm([0.3, -0.8, 0.52])
    R = dk.Displacement.exp(dk.DualVector(axis * angle, [5.0, -3.0, 2.0]))
    p1 = R.apply(tpl) + noise * rng.standard_normal(tpl.shape)
    fit = dk.fit_displacement(tpl, p1)
    Qk, rk = _reference_kabsch(tpl, p1)
    assert bool(fit.valid)
    s = np.linalg.svd(tpl - tpl.mean(0), compute_uv=False)
    tol = 1e-13 * s[0] / s[1]
    np.testing.assert_allclose(fit.displacement.rotation, Qk, atol=tol)
    np.testing.assert_allclose(fit.displacement.translation, rk, atol=tol * 100)
    if noise == 0.0:
        np.testing.assert_allclose(fit.displacement.rotation, R.rotation, atol=1e-12)


def test_qcp_batch_matches_per_frame_kabsch(rng: np.random.Generator) -> None:
    R = dk.Displacement.random(rng, 300, translation_scale=50.0)
    tpl = rng.standard_normal((5, 3)) * 40.0
    p1 = R[:, None].apply(tpl) + rng.uniform(0, 5) * rng.standard_normal((300, 5, 3))
    fit = dk.fit_displacement(tpl, p1)
    for k in range(0, 300, 17):
        Qk, rk = _reference_kabsch(tpl, p1[k])
        np.testing.assert_allclose(fit.displacement.rotation[k], Qk, atol=1e-12)
        np.testing.assert_allclose(fit.displacement.translation[k], rk, atol=1e-10)


def test_double_top_eigenvalue_goes_to_the_svd() -> None:
    """A mirrored regular tetrahedron: Horn's top eigenvalue is double (no unique best rotation);
    the frame falls back to the SVD, whose answer is proper and the reference's."""
    from dualkin.estimate.lines import _proper_svd_rotation

    tet = np.array([[1.0, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]])
    mirrored = tet * [1.0, 1.0, -1.0]
    fit = dk.fit_displacement(tet, mirrored)
    assert bool(fit.valid)
    H = tet.T @ mirrored
    np.testing.assert_array_equal(fit.displacement.rotation, _proper_svd_rotation(H))
    assert np.linalg.det(fit.displacement.rotation) == pytest.approx(1.0)


def test_fit_is_chunked_and_chunking_changes_nothing(monkeypatch: pytest.MonkeyPatch,
                                                     rng: np.random.Generator) -> None:
    from dualkin import _backend

    R = dk.Displacement.random(rng, 1000)
    tpl = rng.standard_normal((4, 3))
    p1 = R[:, None].apply(tpl) + 0.01 * rng.standard_normal((1000, 4, 3))
    p1[::9, 1] = np.nan
    whole = dk.fit_displacement(tpl, p1)
    monkeypatch.setattr(_backend, "CHUNK", 64)
    chunked = dk.fit_displacement(tpl, p1)
    np.testing.assert_array_equal(whole.displacement.rotation, chunked.displacement.rotation)
    np.testing.assert_array_equal(whole.rms, chunked.rms)
    np.testing.assert_array_equal(whole.reason, chunked.reason)
    psi = R.log()
    monkeypatch.setattr(_backend, "CHUNK", 100000)
    a = (R.log().dual, dk.Displacement.exp(psi).rotation)
    monkeypatch.setattr(_backend, "CHUNK", 7)
    b = (R.log().dual, dk.Displacement.exp(psi).rotation)
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x, y)


# ---------------------------------------- the QCP accuracy bank: thin, flat, near-collinear
def _shaped_cluster(rng: np.random.Generator, sv: tuple[float, ...], n: int = 6,
                    size: float = 100.0) -> np.ndarray:
    """n markers whose centred cloud has exactly the singular values size·sv, in a random pose."""
    x = rng.standard_normal((n, 3))
    x -= x.mean(axis=0)
    U = np.linalg.svd(x, full_matrices=False)[0]  # orthonormal columns, each of mean 0
    R0 = dk.Displacement.random(rng).rotation
    return (U * (size * np.asarray(sv))) @ R0.T + rng.uniform(-500, 500, 3)


def _mp_kabsch_rotation(p0: np.ndarray, p1: np.ndarray) -> Any:
    """The least-squares rotation of the float64 markers, at 40 digits (Horn's eigenvector)."""
    mpmath = pytest.importorskip("mpmath")
    with mpmath.workdps(40):
        P0, P1 = mpmath.matrix(p0.tolist()), mpmath.matrix(p1.tolist())
        n = p0.shape[0]
        c0 = [mpmath.fsum(P0[j, i] for j in range(n)) / n for i in range(3)]
        c1 = [mpmath.fsum(P1[j, i] for j in range(n)) / n for i in range(3)]
        S = [[mpmath.fsum((P0[j, a] - c0[a]) * (P1[j, b] - c1[b]) for j in range(n))
              for b in range(3)] for a in range(3)]
        (sxx, sxy, sxz), (syx, syy, syz), (szx, szy, szz) = S
        N = mpmath.matrix([[sxx + syy + szz, syz - szy, szx - sxz, sxy - syx],
                           [syz - szy, sxx - syy - szz, sxy + syx, szx + sxz],
                           [szx - sxz, sxy + syx, syy - sxx - szz, syz + szy],
                           [sxy - syx, szx + sxz, syz + szy, szz - sxx - syy]])
        E, V = mpmath.eigsy(N)
        k = max(range(4), key=lambda i: E[i])
        w, x, y, z = (V[i, k] for i in range(4))
        return mpmath.matrix([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                              [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                              [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def _mp_angle(Q: np.ndarray, Qm: Any) -> float:
    """The angle of Qᵀ Q_mp, in mpmath (no float64 rounding of the small difference)."""
    import mpmath

    with mpmath.workdps(40):
        D = mpmath.matrix(Q.tolist()).T * Qm
        c = (D[0, 0] + D[1, 1] + D[2, 2] - 1) / 2
        s = mpmath.sqrt((D[2, 1] - D[1, 2]) ** 2 + (D[0, 2] - D[2, 0]) ** 2
                        + (D[1, 0] - D[0, 1]) ** 2) / 2
        return float(mpmath.atan2(s, c))


#: Noise-free clusters (singular values of the centred cloud, relative; markers): none is
#: flagged collinear at the default COLLINEAR_TOL = 1e-3.
QCP_BANK = {
    "round": ((1.0, 1.0, 1.0), 6),
    "elongated 7:1 (just spread enough to skip the Newton step)": ((1.0, 0.14, 0.14), 6),
    "flat 5.5:1 (just spread enough to skip the Newton step)": ((1.0, 0.18, 0.0), 5),
    "elongated 10:1": ((1.0, 0.1, 0.1), 6),
    "elongated 100:1": ((1.0, 0.01, 0.01), 6),
    "elongated 1000:1": ((1.0, 1.001e-3, 1.001e-3), 6),
    "elongated 1000:1, flat section": ((1.0, 1.001e-3, 2e-4), 6),
    "flat": ((1.0, 1.0, 0.0), 5),
    "flat 100:1": ((1.0, 0.01, 0.0), 5),
    "near-collinear triangle": ((1.0, 1.5e-3, 0.0), 3),
    "near-collinear 4 markers": ((1.0, 1.2e-3, 0.0), 4),
}


@pytest.fixture(params=["numpy", "numba"])
def fit_backend(request: pytest.FixtureRequest, monkeypatch: pytest.MonkeyPatch) -> Any:
    """Each marker-fit path: the numpy one, and the compiled kernel for every batch size."""
    from dualkin import _backend

    if request.param == "numba":
        pytest.importorskip("numba")
        monkeypatch.setattr(_backend, "NUMBA_MIN_BATCH", 1)
        dk.set_backend("numba")
    yield request.param
    dk.set_backend("numpy")


@pytest.mark.parametrize("name", list(QCP_BANK))
def test_qcp_bank_against_mpmath(name: str, fit_backend: str) -> None:
    """Noise-free thin, flat and near-collinear clusters: the fitted rotation is the 40-digit
    least-squares rotation of the same float64 markers to ≤ 1e-12 rad (QCP alone was off by up
    to 3e-5 rad at 1000:1; the Newton step after it brings every case to ~1e-14)."""
    sv, n = QCP_BANK[name]
    rng = np.random.default_rng(zlib.crc32(name.encode()))
    p0 = np.stack([_shaped_cluster(rng, sv, n) for _ in range(4)])
    T = dk.Displacement.random(rng, 4, translation_scale=300.0)
    p1 = T[:, None].apply(p0)
    fit = dk.fit_displacement(p0, p1)
    assert fit.valid.all(), fit.describe()
    for k in range(4):
        err = _mp_angle(fit.displacement.rotation[k], _mp_kabsch_rotation(p0[k], p1[k]))
        assert err <= 1e-12, f"{name}, frame {k}: {err:.3g} rad"
    assert np.all(fit.rms <= 1e-12 * 500)


@pytest.mark.parametrize("shape", ["rod", "strip"])
@pytest.mark.parametrize("side", [1.0 + 1e-4, 1.0 - 1e-4])
def test_collinear_flag_is_exactly_the_singular_value_ratio(shape: str, side: float,
                                                            fit_backend: str) -> None:
    """A frame is flagged iff s₂/s₁ < collinear_tol, to 1e-4 relative of the cut, on thin rods
    (s₂ = s₃, where the old eigenvalues were off by 0.35 % of the ratio) and strips (s₃ = 0)."""
    rng = np.random.default_rng(7)
    tol = dk.estimate.points.COLLINEAR_TOL
    s2 = tol * side
    sv = (1.0, s2, s2) if shape == "rod" else (1.0, s2, 0.0)
    p0 = np.stack([_shaped_cluster(rng, sv, 6) for _ in range(16)])
    p1 = dk.Displacement.random(rng, 16)[:, None].apply(p0)
    s = np.linalg.svd(p0 - p0.mean(axis=-2, keepdims=True), compute_uv=False)
    assert np.all((s[:, 1] / s[:, 0] < tol) == (side < 1))  # the clusters are what they claim
    fit = dk.fit_displacement(p0, p1)
    want = PoseStatus.COLLINEAR if side < 1 else PoseStatus.OK
    assert np.all(fit.reason == want), fit.reason
