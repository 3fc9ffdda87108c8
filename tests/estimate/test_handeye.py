"""Hand-eye calibration: conventions, exactness, invariances, noise, degeneracy, outliers.

OpenCV (``cv2``) is a test-only oracle: its ``calibrateHandEye`` fixes which transform is
which (gripper2base, target2cam → cam2gripper), and on noisy data the maximum-likelihood
estimate must beat its best method.  The statistical tests are small and seeded; the
50-trial figures are in ``benchmarks/bench_handeye.py``.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import dualkin as dk
from dualkin.demo import simulate_hand_eye
from dualkin.estimate.handeye import api, covariance, inputs, model, robust

CHI2_6_95 = 12.591587243743977


def xi_error(true: dk.Displacement, est: dk.Displacement) -> np.ndarray:
    """ξ = log(true ∘ est⁻¹) as (ω, v), the coordinates of the covariances."""
    return np.asarray((true @ est.inv()).as_exp_coords())


def rot_deg(true: dk.Displacement, est: dk.Displacement) -> float:
    return float(np.degrees(np.linalg.norm(xi_error(true, est)[:3])))


def trans_err(true: dk.Displacement, est: dk.Displacement) -> float:
    return float(np.linalg.norm(np.asarray(true.translation) - np.asarray(est.translation)))


def quiet(**kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", dk.errors.DegenerateMotionWarning)
        return dk.calibrate_hand_eye(**kw)


# ------------------------------------------------------------------ conventions
def test_exports_and_warning_class() -> None:
    assert issubclass(dk.errors.DegenerateMotionWarning, UserWarning)
    for name in ("calibrate_hand_eye", "solve_ax_xb", "solve_ax_zb", "HandEyeResult"):
        assert name in dk.__all__ and name in dk.estimate.__all__
    for name in ("align_streams", "AlignedStreams"):
        assert name in dk.estimate.__all__
    for name in ("DegenerateMotionWarning", "LoopClosureWarning"):
        assert name in dk.errors.__all__


def test_which_transform_is_which_eye_in_hand() -> None:
    """base←target = Gᵢ X Cᵢ: X = cam2gripper, Z = target2base."""
    d = simulate_hand_eye(8, rotation_sigma=0, translation_sigma=0, seed=4)
    res = dk.calibrate_hand_eye(d.robot, d.camera)
    assert res.X.allclose(d.X, atol=1e-9) and res.Z.allclose(d.Z, atol=1e-9)
    loop = d.robot @ res.X @ d.camera
    assert loop.allclose(res.Z.broadcast_to(8), atol=1e-9)


def test_which_transform_is_which_eye_to_hand() -> None:
    """Gᵢ Z = X Cᵢ: X = cam2base, Z = target2gripper."""
    d = simulate_hand_eye(8, setup="eye-to-hand", rotation_sigma=0, translation_sigma=0,
                          seed=5)
    res = dk.calibrate_hand_eye(d.robot, d.camera, setup="eye-to-hand")
    assert res.X.allclose(d.X, atol=1e-9) and res.Z.allclose(d.Z, atol=1e-9)
    assert (d.robot @ res.Z).allclose(res.X @ d.camera, atol=1e-9)
    assert res.setup == "eye-to-hand" and "cam2base" in res.summary()


def test_matches_opencv_conventions() -> None:
    cv2 = pytest.importorskip("cv2")
    d = simulate_hand_eye(10, rotation_sigma=0, translation_sigma=0, seed=6)
    G, C = d.robot.as_matrix(), d.camera.as_matrix()
    R, t = cv2.calibrateHandEye(list(G[:, :3, :3]), list(G[:, :3, 3:]), list(C[:, :3, :3]),
                                list(C[:, :3, 3:]), method=cv2.CALIB_HAND_EYE_PARK)
    res = dk.calibrate_hand_eye(G, C)
    np.testing.assert_allclose(np.asarray(res.X.rotation), R, atol=1e-8)
    np.testing.assert_allclose(np.asarray(res.X.translation), t.ravel(), atol=1e-8)
    # eye-to-hand: OpenCV's recipe passes base2gripper and returns cam2base
    e = simulate_hand_eye(10, setup="eye-to-hand", rotation_sigma=0, translation_sigma=0,
                          seed=7)
    Gi, C2 = e.robot.inv().as_matrix(), e.camera.as_matrix()
    R2, t2 = cv2.calibrateHandEye(list(Gi[:, :3, :3]), list(Gi[:, :3, 3:]),
                                  list(C2[:, :3, :3]), list(C2[:, :3, 3:]))
    res2 = dk.calibrate_hand_eye(e.robot, e.camera, setup="eye-to-hand")
    np.testing.assert_allclose(np.asarray(res2.X.rotation), R2, atol=1e-8)
    np.testing.assert_allclose(np.asarray(res2.X.translation), t2.ravel(), atol=1e-8)


# ------------------------------------------------------------------ exactness
@settings(max_examples=25)
@given(seed=st.integers(0, 2**31 - 1), n=st.integers(3, 12),
       setup=st.sampled_from(["eye-in-hand", "eye-to-hand"]))
def test_noise_free_general_stations_are_exact(seed: int, n: int, setup: str) -> None:
    rng = np.random.default_rng(seed)
    X, Z = dk.Displacement.random(rng), dk.Displacement.random(rng)
    G = dk.Displacement.random(rng, (n,))
    C = X.inv() @ G.inv() @ Z if setup == "eye-in-hand" else X.inv() @ G @ Z
    res = dk.calibrate_hand_eye(G, C, setup=setup)
    assert np.abs(xi_error(X, res.X)).max() < 1e-9
    assert np.abs(xi_error(Z, res.Z)).max() < 1e-9
    assert not res.degenerate


def test_matrix_and_displacement_inputs_agree() -> None:
    d = simulate_hand_eye(12, seed=8)
    a = dk.calibrate_hand_eye(d.robot, d.camera)
    b = dk.calibrate_hand_eye(d.robot.as_matrix(), d.camera.as_matrix())
    assert np.abs(xi_error(a.X, b.X)).max() < 1e-12


# ------------------------------------------------------------------ invariances
def test_millimetres_and_metres_agree() -> None:
    m = simulate_hand_eye(15, seed=9)
    mm = simulate_hand_eye(15, seed=9, scale=1000.0)
    a, b = dk.calibrate_hand_eye(m.robot, m.camera), dk.calibrate_hand_eye(mm.robot, mm.camera)
    np.testing.assert_allclose(np.asarray(b.X.rotation), np.asarray(a.X.rotation), atol=1e-9)
    np.testing.assert_allclose(np.asarray(b.Z.rotation), np.asarray(a.Z.rotation), atol=1e-9)
    np.testing.assert_allclose(np.asarray(b.X.translation), 1000 * np.asarray(a.X.translation),
                               rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(b.translation_sigma, 1000 * a.translation_sigma, rtol=1e-7)
    np.testing.assert_allclose(b.X_covariance[:3, :3], a.X_covariance[:3, :3], rtol=1e-6,
                               atol=1e-15)
    assert a.degenerate == b.degenerate


@pytest.mark.parametrize("setup", ["eye-in-hand", "eye-to-hand"])
@pytest.mark.parametrize("robust, seed", [(False, 10), (False, 11), (True, 12), (True, 13)])
def test_base_change_changes_only_z(setup: str, robust: bool, seed: int) -> None:
    """Noisy data (with outliers for robust=True): a new base frame B moves Z (eye-in-hand)
    or X (eye-to-hand) only — the noise levels are estimated too, and the estimate is a
    function of the data, not of where the iterations stopped."""
    d = simulate_hand_eye(15 if not robust else 25, setup=setup, seed=seed,
                          outliers=0.2 if robust else 0.0)
    B = dk.Displacement.exp(dk.DualVector([0.3, 1.0, -0.4], [2.0, -1.0, 0.5]))
    a = quiet(robot=d.robot, camera=d.camera, setup=setup, robust=robust)
    b = quiet(robot=B @ d.robot, camera=d.camera, setup=setup, robust=robust)
    np.testing.assert_array_equal(a.inliers, b.inliers)
    if setup == "eye-in-hand":
        assert np.abs(xi_error(a.X, b.X)).max() < 1e-9
        assert np.abs(xi_error(B @ a.Z, b.Z)).max() < 1e-9
    else:  # X is then cam2base: it moves with the base; Z (target on the gripper) does not
        assert np.abs(xi_error(a.Z, b.Z)).max() < 1e-9
        assert np.abs(xi_error(B @ a.X, b.X)).max() < 1e-9


def test_target_frame_change_changes_only_z() -> None:
    # a rotated target frame: exact on noisy data (the noise model is about the target origin)
    d = simulate_hand_eye(15, seed=11)
    Tr = dk.Displacement.from_rotation_translation(
        np.asarray(dk.Displacement.random(np.random.default_rng(2)).rotation), np.zeros(3))
    a = dk.calibrate_hand_eye(d.robot, d.camera)
    b = dk.calibrate_hand_eye(d.robot, d.camera @ Tr)
    assert np.abs(xi_error(a.X, b.X)).max() < 1e-9
    assert np.abs(xi_error(a.Z @ Tr, b.Z)).max() < 1e-9
    # any target frame on noise-free data
    e = simulate_hand_eye(10, rotation_sigma=0, translation_sigma=0, seed=12)
    T = dk.Displacement.random(np.random.default_rng(3))
    c = dk.calibrate_hand_eye(e.robot, e.camera @ T)
    assert np.abs(xi_error(e.X, c.X)).max() < 1e-9
    assert np.abs(xi_error(e.Z @ T, c.Z)).max() < 1e-9


# ------------------------------------------------------------------ accuracy and noise
def test_noise_levels_are_estimated() -> None:
    d = simulate_hand_eye(60, seed=13)
    res = dk.calibrate_hand_eye(d.robot, d.camera)
    assert res.noise_estimated == (True, True)
    np.testing.assert_allclose(res.rotation_sigma, np.radians(0.5), rtol=0.2)
    np.testing.assert_allclose(res.translation_sigma, 1e-3, rtol=0.3)
    assert res.dof == 6 * 60 - 12


def test_precise_robot_and_noisy_camera_are_told_apart() -> None:
    """Real robots are far more precise than the camera: the rotation noise of each is
    estimated on its own (the robot's swings the target through the lever arm), which
    makes the estimate better and keeps the 95 % ellipsoid honest.  Sharing one value
    between robot and camera (the old model, fixed here as given noise levels) is worse."""
    sr, st_ = (np.radians(0.02), np.radians(0.5)), (1e-4, 1e-3)
    est, shared, cover = [], [], []
    for k in range(30):
        d = simulate_hand_eye(20, rotation_sigma=sr, translation_sigma=st_, seed=400 + k)
        res = dk.calibrate_hand_eye(d.robot, d.camera)
        if k == 0:
            assert res.noise_estimated == (True, True)
            assert res.rotation_sigma[0] < 0.3 * res.rotation_sigma[1]
            np.testing.assert_allclose(res.rotation_sigma[1], sr[1], rtol=0.3)
        xi = xi_error(d.X, res.X)
        cover.append(xi @ np.linalg.solve(res.X_covariance, xi) < CHI2_6_95)
        one = dk.calibrate_hand_eye(d.robot, d.camera, rotation_sigma=np.radians(0.35),
                                    translation_sigma=7e-4)
        est.append((rot_deg(d.X, res.X), trans_err(d.X, res.X)))
        shared.append((rot_deg(d.X, one.X), trans_err(d.X, one.X)))
    me, ms = np.median(est, axis=0), np.median(shared, axis=0)
    assert me[0] < 0.8 * ms[0] and me[1] < 0.8 * ms[1]
    assert np.mean(cover) >= 0.85


def _loop_rms(G: dk.Displacement, C: dk.Displacement, X: dk.Displacement,
              Z: dk.Displacement | None) -> tuple[float, float]:
    """RMS rotation (rad) and translation of the loops Z⁻¹GᵢXCᵢ; without a Z, the one that
    closes them best for this X (chordal mean rotation, mean translation)."""
    Zs = G @ X @ C
    if Z is None:
        U, _, Vt = np.linalg.svd(np.asarray(Zs.rotation).sum(axis=0))
        Rz = U @ np.diag([1.0, 1.0, np.linalg.det(U @ Vt)]) @ Vt
        Z = dk.Displacement.from_rotation_translation(Rz, np.asarray(Zs.translation).mean(0))
    E = Z.inv() @ Zs
    w = np.asarray(E.as_exp_coords())[:, :3]
    return (float(np.sqrt(np.mean(np.sum(w ** 2, axis=1)))),
            float(np.sqrt(np.mean(np.sum(np.asarray(E.translation) ** 2, axis=1)))))


@pytest.mark.parametrize("kind", ["general", "translations"])
def test_no_opencv_solver_closes_the_loops_better_on_both(kind: str) -> None:
    """A precise robot and a noisy camera in millimetres (what real set-ups look like, many
    pure translations among them): no OpenCV solver has both loop residuals (RMS rotation
    and translation) below dualkin's, and the stations are not flagged."""
    cv2 = pytest.importorskip("cv2")
    methods = [cv2.CALIB_HAND_EYE_TSAI, cv2.CALIB_HAND_EYE_PARK, cv2.CALIB_HAND_EYE_HORAUD,
               cv2.CALIB_HAND_EYE_ANDREFF, cv2.CALIB_HAND_EYE_DANIILIDIS]
    for k in range(8):
        d = simulate_hand_eye(30, kind=kind, scale=1000, seed=500 + k,
                              rotation_sigma=(np.radians(0.02), np.radians(0.3)),
                              translation_sigma=(1e-4, 1e-3))
        with warnings.catch_warnings():
            warnings.simplefilter("error", dk.errors.DegenerateMotionWarning)
            res = dk.calibrate_hand_eye(d.robot, d.camera)
        assert not res.degenerate
        ours = _loop_rms(d.robot, d.camera, res.X, res.Z)
        G, C = d.robot.as_matrix(), d.camera.as_matrix()
        for m in methods:
            R, t = cv2.calibrateHandEye(list(G[:, :3, :3]), list(G[:, :3, 3:]),
                                        list(C[:, :3, :3]), list(C[:, :3, 3:]), method=m)
            Xo = dk.Displacement.from_rotation_translation(R, t.ravel(), tol=1e-4)
            theirs = _loop_rms(d.robot, d.camera, Xo, None)
            assert not (theirs[0] < ours[0] and theirs[1] < ours[1]), (k, m, ours, theirs)


def test_robot_and_camera_rotation_noise_tied_when_the_lever_arm_vanishes() -> None:
    """Eye-to-hand with the target at the gripper origin: a robot rotation error no longer
    moves the target, so nothing tells it from a camera rotation error.  The two are then
    estimated as one value (not an arbitrary split), and the estimate stays right."""
    rng = np.random.default_rng(1)
    n = 30
    G = dk.Displacement.exp(dk.DualVector(rng.normal(scale=1.0, size=(n, 3)),
                                          rng.normal(scale=0.2, size=(n, 3))))
    X = dk.Displacement.exp(dk.DualVector([0.3, -0.2, 0.1], [0.0, 0.1, 1.2]))
    Z = dk.Displacement.from_rotation_translation(
        dk.Displacement.exp(dk.DualVector([1.0, 0.5, -0.3], [0.0, 0.0, 0.0])).rotation,
        [0.0, 0.0, 0.0])
    C = X.inv() @ G @ Z

    def noisy(P: dk.Displacement) -> dk.Displacement:
        E = dk.Displacement.exp(dk.DualVector(rng.normal(scale=np.radians(0.5), size=(n, 3)),
                                              np.zeros((n, 3))))
        return dk.Displacement.from_rotation_translation(
            np.asarray((E @ P).rotation), np.asarray(P.translation)
            + rng.normal(scale=1e-3, size=(n, 3)))

    res = dk.calibrate_hand_eye(noisy(G), noisy(C), setup="eye-to-hand")
    assert res.rotation_sigma[0] == pytest.approx(res.rotation_sigma[1], rel=1e-12)
    assert res.rotation_sigma[0] == pytest.approx(np.radians(0.5), rel=0.25)
    xi = xi_error(X, res.X)
    assert np.all(np.isfinite(res.X_covariance))
    assert xi @ np.linalg.solve(res.X_covariance, xi) < 22.46       # 99.9 %
    # eye-in-hand stations tell them apart, and two levels are kept only when the data show
    # them to differ: equal noise gives one value, a precise robot two
    d = simulate_hand_eye(20, seed=3)
    r = dk.calibrate_hand_eye(d.robot, d.camera)
    assert r.rotation_sigma[0] == pytest.approx(r.rotation_sigma[1], rel=1e-12)
    d = simulate_hand_eye(20, seed=3, rotation_sigma=(np.radians(0.02), np.radians(0.5)))
    r = dk.calibrate_hand_eye(d.robot, d.camera)
    assert r.rotation_sigma[0] < 0.3 * r.rotation_sigma[1]


def test_stations_that_do_not_move_are_an_error_not_a_zero_bound() -> None:
    d = simulate_hand_eye(6, seed=2)
    G = d.robot[np.zeros(6, dtype=int)]
    C = d.camera[np.zeros(6, dtype=int)]
    with pytest.raises(dk.errors.DegenerateMotionError, match="all 6 robot poses are the same"):
        dk.calibrate_hand_eye(G, C)
    with pytest.raises(dk.errors.DegenerateMotionError, match="motions A are the identity"):
        dk.solve_ax_xb(dk.Displacement.identity((3,)), dk.Displacement.identity((3,)))
    with pytest.raises(dk.errors.DegenerateMotionError, match="poses A are the same"):
        dk.solve_ax_zb(G, C.inv())


def test_absurd_translations_are_refused_by_name() -> None:
    d = simulate_hand_eye(8, seed=2)
    G = d.robot.as_matrix()
    G[:, :3, 3] *= 1e150
    with pytest.raises(ValueError, match=r"robot: a translation of .* too large"):
        dk.calibrate_hand_eye(G, d.camera)


@pytest.mark.parametrize("seed", range(4))
def test_two_motions_about_different_axes_determine_x_without_a_warning(seed: int) -> None:
    """AX = XB from two motions (the minimum): exact with every method, and not mistaken for
    planar motion (two motions share no axis; two *stations* would)."""
    X = dk.Displacement.exp(dk.DualVector([0.3, -0.1, 0.2], [0.1, 0.0, -0.05]))
    A = dk.Displacement.random(np.random.default_rng(seed), (2,))
    B = X.inv() @ A @ X
    for method in ("ml", "dual-tensor", "lines"):
        with warnings.catch_warnings():
            warnings.simplefilter("error", dk.errors.DegenerateMotionWarning)
            Xh = dk.solve_ax_xb(A, B, method=method)
        assert np.abs(xi_error(X, Xh)).max() < 1e-9, method


def test_ax_xb_warnings_speak_of_motions_not_of_a_robot() -> None:
    X = dk.Displacement.exp(dk.DualVector([0.3, -0.1, 0.2], [0.1, 0.0, -0.05]))
    w = np.zeros((4, 3))
    w[:, 2] = [0.3, 0.7, -0.5, 1.1]                        # all about one axis
    A = dk.Displacement.exp(dk.DualVector(w, np.random.default_rng(0).normal(size=(4, 3))))
    B = X.inv() @ A @ X
    with pytest.warns(dk.errors.DegenerateMotionWarning) as rec:
        dk.solve_ax_xb(A, B)
    text = " ".join(str(r.message) for r in rec)
    assert "motions A" in text and "robot" not in text and "Z" not in text


def test_given_noise_levels_that_do_not_fit_are_said() -> None:
    """0.5 meant as degrees but read as radians (28.6°), or levels far too small: a
    DataWarning says the loops disagree with them; levels that fit say nothing."""
    d = simulate_hand_eye(20, seed=1)
    with pytest.warns(dk.errors.DataWarning, match="rotations .* × what they predict.*radians"):
        with pytest.warns(dk.errors.LoopClosureWarning, match="with the noise levels estimated"):
            quiet(robot=d.robot, camera=d.camera, rotation_sigma=0.5, translation_sigma=1e-3)
    with pytest.warns(dk.errors.DataWarning, match="translations"):
        quiet(robot=d.robot, camera=d.camera, rotation_sigma=np.radians(0.5),
              translation_sigma=1e-6)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        dk.calibrate_hand_eye(d.robot, d.camera, rotation_sigma=np.radians(0.5),
                              translation_sigma=1e-3)
    # one level given, the other estimated: the given one is still tested
    with pytest.warns(dk.errors.DataWarning, match="translations"):
        quiet(robot=d.robot, camera=d.camera, translation_sigma=1e-5)
    with pytest.warns(dk.errors.DataWarning, match="rotations"):
        quiet(robot=d.robot, camera=d.camera, rotation_sigma=np.radians(0.05))


@pytest.mark.parametrize("n", [3, 4, 5])
def test_robust_keeps_at_least_three_stations(n: int) -> None:
    for seed in range(6):
        d = simulate_hand_eye(n, seed=seed)
        res = quiet(robot=d.robot, camera=d.camera, robust=True)
        assert res.inliers.sum() >= 3


def test_too_many_stations_are_refused_before_any_work(monkeypatch) -> None:
    monkeypatch.setattr(inputs, "MAX_STATIONS", 10)
    d = simulate_hand_eye(25, seed=2)
    with pytest.raises(ValueError, match=r"25 stations is more than the 10.*keep one in 3"):
        dk.calibrate_hand_eye(d.robot, d.camera)


def test_given_noise_levels_are_used() -> None:
    d = simulate_hand_eye(20, seed=14)
    a = dk.calibrate_hand_eye(d.robot, d.camera, rotation_sigma=np.radians(0.5),
                              translation_sigma=1e-3)
    b = dk.calibrate_hand_eye(d.robot, d.camera, rotation_sigma=(np.radians(0.5),) * 2,
                              translation_sigma=(1e-3, 1e-3))
    assert a.noise_estimated == (False, False)
    np.testing.assert_allclose(a.rotation_sigma, np.radians(0.5))
    np.testing.assert_allclose(a.X_covariance, b.X_covariance, rtol=1e-12, atol=1e-20)
    # doubling both noise levels doubles the standard deviations, same estimate
    c = dk.calibrate_hand_eye(d.robot, d.camera, rotation_sigma=np.radians(1.0),
                              translation_sigma=2e-3)
    assert np.abs(xi_error(a.X, c.X)).max() < 1e-9
    np.testing.assert_allclose(c.X_covariance, 4 * a.X_covariance, rtol=1e-6, atol=1e-20)
    # one given, the other estimated
    e = dk.calibrate_hand_eye(d.robot, d.camera, rotation_sigma=np.radians(0.5))
    assert e.noise_estimated == (False, True)


def test_covariance_is_symmetric_positive_and_consistent() -> None:
    d = simulate_hand_eye(20, seed=15)
    res = dk.calibrate_hand_eye(d.robot, d.camera)
    for C in (res.X_covariance, res.Z_covariance, res.covariance):
        np.testing.assert_allclose(C, C.T, atol=1e-15)
        assert np.linalg.eigvalsh(C).min() > 0
    np.testing.assert_array_equal(res.covariance[:6, :6], res.X_covariance)
    rot, trans = res.bounds()
    np.testing.assert_allclose(rot, 1.959963984540054 * np.sqrt(np.diag(res.X_covariance)[:3]))
    assert np.all(trans > 0)


def test_simulated_geometry_follows_spread_and_distance() -> None:
    """The simulator's camera–target distance and viewpoint spread are what they say."""
    def geometry(**kw):
        d = simulate_hand_eye(400, **kw)
        C = d.camera_true.inv()                    # target←cam: where the camera is
        eye = np.asarray(C.translation)
        r = np.linalg.norm(eye, axis=1)
        tilt = np.degrees(np.arccos(np.clip(eye[:, 2] / r, -1, 1)))
        return r, tilt
    r, tilt = geometry()
    assert 0.4 <= r.min() and r.max() <= 0.8
    r2, tilt2 = geometry(spread=1.0, distance=(1.0, 2.0))
    assert 1.0 <= r2.min() and r2.max() <= 2.0
    assert 10 < np.median(tilt) < 25 and 40 < np.median(tilt2) < 70
    with pytest.raises(ValueError, match="spread"):
        simulate_hand_eye(5, spread=float("nan"))
    with pytest.raises(ValueError, match="distance"):
        simulate_hand_eye(5, distance=(0.8, 0.4))


def _rodrigues(w: np.ndarray) -> np.ndarray:
    """exp of a rotation vector, written out here (independent of dualkin)."""
    th = float(np.linalg.norm(w))
    K = np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])
    if th < 1e-12:
        return np.eye(3) + K
    return np.eye(3) + np.sin(th) / th * K + (1 - np.cos(th)) / th ** 2 * K @ K


def _vee_log(R: np.ndarray) -> np.ndarray:
    """log of a rotation close to the identity (first order is all a Jacobian needs)."""
    return 0.5 * np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])


@pytest.mark.parametrize("setup", ["eye-in-hand", "eye-to-hand"])
def test_covariance_is_the_cramer_rao_bound_of_the_full_model(setup: str) -> None:
    """An independent Cramér–Rao bound: the errors-in-variables model written out here
    (unknowns X, Z and every true robot pose; measured: every robot and camera pose, each
    with R <- exp(w)R, t <- t + e), its Jacobian by central differences, its Fisher
    information inverted.  The X block must equal ``X_covariance`` (noise levels given)."""
    n, sr, st_ = 8, np.radians(0.5), 1e-3
    d = simulate_hand_eye(n, setup=setup, seed=21)
    with pytest.warns(dk.errors.DataWarning, match="scatter unlike the given noise"):
        res = dk.calibrate_hand_eye(d.robot_true, d.camera_true, setup=setup,  # noise-free
                                    rotation_sigma=sr, translation_sigma=st_)
    RG, tG = np.asarray(d.robot_true.rotation), np.asarray(d.robot_true.translation)
    RX, tX = np.asarray(d.X.rotation), np.asarray(d.X.translation)
    RZ, tZ = np.asarray(d.Z.rotation), np.asarray(d.Z.translation)

    def measured(th: np.ndarray) -> np.ndarray:
        # left perturbations of the rotations, additive ones of the translations
        RXp, tXp = _rodrigues(th[:3]) @ RX, tX + th[3:6]
        RZp, tZp = _rodrigues(th[6:9]) @ RZ, tZ + th[9:12]
        out = []
        for i in range(n):
            di = th[12 + 6 * i:18 + 6 * i]
            RGi, tGi = _rodrigues(di[:3]) @ RG[i], tG[i] + di[3:]
            if setup == "eye-in-hand":       # C = X^-1 G^-1 Z
                RGX, tGX = RGi @ RXp, RGi @ tXp + tGi
                RC, tC = RGX.T @ RZp, RGX.T @ (tZp - tGX)
            else:                            # C = X^-1 G Z
                RC, tC = RXp.T @ RGi @ RZp, RXp.T @ (RGi @ tZp + tGi - tXp)
            out.append((RGi, tGi, RC, tC))
        return out

    base = measured(np.zeros(12 + 6 * n))

    def whitened(th: np.ndarray) -> np.ndarray:
        v = []
        for (RGi, tGi, RC, tC), (RG0, tG0, RC0, tC0) in zip(measured(th), base, strict=True):
            v += [_vee_log(RGi @ RG0.T) / sr, (tGi - tG0) / st_,
                  _vee_log(RC @ RC0.T) / sr, (tC - tC0) / st_]
        return np.concatenate(v)

    m, h = 12 + 6 * n, 1e-6
    J = np.empty((12 * n, m))
    for k in range(m):
        e = np.zeros(m)
        e[k] = h
        J[:, k] = (whitened(e) - whitened(-e)) / (2 * h)
    C = np.linalg.inv(J.T @ J)[:6, :6]               # of (w, dt) of X
    # dualkin's xi = (w, v) of a left perturbation: dt = v + w x t, so v = dt - w x t
    M = np.eye(6)
    M[3:, :3] = np.array([[0.0, -tX[2], tX[1]], [tX[2], 0.0, -tX[0]], [-tX[1], tX[0], 0.0]])
    np.testing.assert_allclose(res.X_covariance, M @ C @ M.T, rtol=1e-5,
                               atol=1e-7 * np.abs(C).max())


def test_statistics_accuracy_and_coverage() -> None:
    """40 seeded trials, N = 20, 0.5° / 1 mm: the ML estimate beats OpenCV's best method, and
    the 95 % ellipsoid covers the truth about 95 % of the time (loose bounds, failing-able)."""
    cv2 = pytest.importorskip("cv2")
    methods = [cv2.CALIB_HAND_EYE_TSAI, cv2.CALIB_HAND_EYE_PARK, cv2.CALIB_HAND_EYE_HORAUD,
               cv2.CALIB_HAND_EYE_DANIILIDIS]
    ours, ocv, cover_given, cover_est = [], [], [], []
    for k in range(40):
        d = simulate_hand_eye(20, seed=100 + k)
        res = dk.calibrate_hand_eye(d.robot, d.camera)
        giv = dk.calibrate_hand_eye(d.robot, d.camera, rotation_sigma=np.radians(0.5),
                                    translation_sigma=1e-3)
        ours.append((rot_deg(d.X, res.X), trans_err(d.X, res.X)))
        for cov, r in ((cover_est, res), (cover_given, giv)):
            xi = xi_error(d.X, r.X)
            cov.append(xi @ np.linalg.solve(r.X_covariance, xi) < CHI2_6_95)
        G, C = d.robot.as_matrix(), d.camera.as_matrix()
        row = []
        for m in methods:
            R, t = cv2.calibrateHandEye(list(G[:, :3, :3]), list(G[:, :3, 3:]),
                                        list(C[:, :3, :3]), list(C[:, :3, 3:]), method=m)
            Xo = dk.Displacement.from_rotation_translation(R, t.ravel())
            row.append((rot_deg(d.X, Xo), trans_err(d.X, Xo)))
        ocv.append(row)
    ours_med = np.median(ours, axis=0)
    ocv_best = np.median(np.array(ocv), axis=0).min(axis=0)
    assert ours_med[0] < 0.97 * ocv_best[0]
    assert ours_med[1] < 0.95 * ocv_best[1]
    assert 0.85 <= np.mean(cover_given) <= 1.0
    assert 0.85 <= np.mean(cover_est) <= 1.0


def test_closed_form_method() -> None:
    d = simulate_hand_eye(20, seed=16)
    cf = dk.calibrate_hand_eye(d.robot, d.camera, method="dual-tensor")
    ml = dk.calibrate_hand_eye(d.robot, d.camera)
    assert cf.method == "dual-tensor" and ml.method == "ml"
    assert rot_deg(d.X, cf.X) < 3.0 and trans_err(d.X, cf.X) < 0.03
    e = simulate_hand_eye(6, rotation_sigma=0, translation_sigma=0, seed=17)
    assert dk.calibrate_hand_eye(e.robot, e.camera, method="dual-tensor").X.allclose(
        e.X, atol=1e-9)


# ------------------------------------------------------------------ degeneracy
def test_planar_motion_is_flagged_and_named() -> None:
    d = simulate_hand_eye(20, kind="planar", seed=18)
    with pytest.warns(dk.errors.DegenerateMotionWarning, match="parallel") as rec:
        res = dk.calibrate_hand_eye(d.robot, d.camera)
    assert "not determined" in str(rec[0].message) and "gripper origin" in str(rec[0].message)
    assert res.degenerate and res.unobservable.shape == (1, 6)
    row = res.unobservable[0]
    # the gripper turns about the base's vertical; the gripper's z axis is that vertical
    np.testing.assert_allclose(np.abs(row), [0, 0, 0, 0, 0, 1], atol=0.02)
    assert abs(float(row[3:] @ np.asarray(res.X.translation))) < 1e-12  # set to 0 (reference)
    dt = np.asarray(res.X.translation) - np.asarray(d.X.translation)
    assert np.linalg.norm(dt[:2]) < 0.006 and rot_deg(d.X, res.X) < 1.2
    # the loops are unaffected by the choice
    assert res.translation_residuals.max() < 0.05
    assert any("parallel" in m for m in res.messages) and "degenerate motions" in res.summary()


def test_planar_motion_in_mm_flags_the_same_direction() -> None:
    m = simulate_hand_eye(20, kind="planar", seed=19)
    mm = simulate_hand_eye(20, kind="planar", seed=19, scale=1000.0)
    a = quiet(robot=m.robot, camera=m.camera)
    b = quiet(robot=mm.robot, camera=mm.camera)
    np.testing.assert_allclose(a.unobservable, b.unobservable, atol=1e-9)
    np.testing.assert_allclose(np.asarray(b.X.rotation), np.asarray(a.X.rotation), atol=1e-9)


def test_pure_translations_are_flagged() -> None:
    rng = np.random.default_rng(20)
    X, Z = dk.Displacement.random(rng), dk.Displacement.random(rng)
    R0 = np.asarray(dk.Displacement.random(rng).rotation)
    G = dk.Displacement.from_rotation_translation(np.broadcast_to(R0, (10, 3, 3)),
                                                  rng.normal(size=(10, 3)))
    C = X.inv() @ G.inv() @ Z
    with pytest.warns(dk.errors.DegenerateMotionWarning, match="does not rotate"):
        res = dk.calibrate_hand_eye(G, C)
    assert res.unobservable.shape == (3, 6)
    np.testing.assert_allclose(np.asarray(res.X.rotation), np.asarray(X.rotation), atol=1e-9)
    np.testing.assert_allclose(np.asarray(res.X.translation), 0.0, atol=1e-12)


@pytest.mark.parametrize("seed", [21, 22, 23])
def test_small_rotations_are_never_wrong_without_a_flag(seed: int) -> None:
    d = simulate_hand_eye(20, kind="small", seed=seed)
    res = quiet(robot=d.robot, camera=d.camera)
    if not res.degenerate:
        assert rot_deg(d.X, res.X) < 1.0 and trans_err(d.X, res.X) < 0.01
    else:
        assert len(res.messages) >= 1 and res.unobservable.shape[0] >= 1


@pytest.mark.parametrize("scale", [1.0, 1000.0])
def test_general_and_translation_heavy_stations_are_not_flagged(scale: float) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error", dk.errors.DegenerateMotionWarning)
        for seed in range(24, 30):
            for kind, n in (("general", 10), ("general", 20), ("translations", 40)):
                d = simulate_hand_eye(n, kind=kind, seed=seed, scale=scale)
                res = dk.calibrate_hand_eye(d.robot, d.camera)
                assert not res.degenerate and res.unobservable.shape == (0, 6)


# ------------------------------------------------------------------ outliers
def test_robust_masks_spoiled_stations() -> None:
    errs = []
    for seed in range(30, 36):
        d = simulate_hand_eye(25, outliers=0.2, seed=seed)
        clean = simulate_hand_eye(25, seed=seed)  # same geometry and noise draws are not
        res = dk.calibrate_hand_eye(d.robot, d.camera, robust=True)
        with warnings.catch_warnings():  # the naive fit of spoiled stations: loops open
            warnings.simplefilter("ignore", dk.errors.LoopClosureWarning)
            naive = dk.calibrate_hand_eye(d.robot, d.camera)
        found = ~res.inliers
        assert found[d.outliers].mean() >= 0.6
        assert found[~d.outliers].mean() <= 0.1
        errs.append((rot_deg(d.X, res.X), rot_deg(d.X, naive.X), trans_err(d.X, res.X),
                     trans_err(d.X, naive.X)))
        del clean
    e = np.median(errs, axis=0)
    assert e[0] < 0.5 * e[1] and e[2] < 0.5 * e[3]
    assert e[0] < 1.0 and e[2] < 0.008


def test_robust_on_clean_data_keeps_everything() -> None:
    d = simulate_hand_eye(20, seed=37)
    a = dk.calibrate_hand_eye(d.robot, d.camera, robust=True)
    b = dk.calibrate_hand_eye(d.robot, d.camera)
    assert a.inliers.sum() >= 19
    if a.inliers.all():
        assert np.abs(xi_error(a.X, b.X)).max() < 1e-8


def test_screw_invariant_screen_scores_wrong_camera_poses() -> None:
    """A camera pose from another image breaks "A and B turn by the same angle"."""
    d = simulate_hand_eye(20, seed=38)
    RG, tG = inputs._as_rt(d.robot, "r")
    RC, tC = inputs._as_rt(d.camera, "c")
    RC[[3, 11]], tC[[3, 11]] = RC[[15, 7]], tC[[15, 7]]
    p = model._Problem(RG, tG, RC, tC, model._identity_maps(20), model._identity_maps(20))
    score = robust._screw_screen(p)
    good = np.setdiff1d(np.arange(20), [3, 11])
    assert score[[3, 11]].min() > 3.0 > score[good].max()


# ------------------------------------------------------------------ lower level
def test_solve_ax_xb_all_methods_exact() -> None:
    rng = np.random.default_rng(40)
    X = dk.Displacement.random(rng)
    A = dk.Displacement.random(rng, (5,))
    B = X.inv() @ A @ X
    for method in ("ml", "dual-tensor", "lines"):
        assert dk.solve_ax_xb(A, B, method=method).allclose(X, atol=1e-9), method
    # two motions are enough when their axes are not parallel
    assert dk.solve_ax_xb(A[:2], B[:2], method="lines").allclose(X, atol=1e-9)
    assert dk.solve_ax_xb(A[:2], B[:2], method="dual-tensor").allclose(X, atol=1e-9)


def test_solve_ax_xb_noisy_matches_opencv_order_of_accuracy() -> None:
    d = simulate_hand_eye(20, seed=41)
    i = np.arange(19)
    A = d.robot[i + 1].inv() @ d.robot[i]
    B = d.camera[i + 1] @ d.camera[i].inv()
    for method in ("ml", "dual-tensor", "lines"):
        X = dk.solve_ax_xb(A, B, method=method)
        assert rot_deg(d.X, X) < 2.0 and trans_err(d.X, X) < 0.02, method


def test_solve_ax_xb_planar_warns() -> None:
    rng = np.random.default_rng(42)
    X = dk.Displacement.random(rng)
    A = dk.Displacement.from_rotation_translation(
        np.asarray(dk.Displacement.exp(dk.DualVector(
            np.stack([np.zeros(6), np.zeros(6), rng.uniform(0.3, 2, 6)], 1),
            np.zeros((6, 3)))).rotation), rng.normal(size=(6, 3)) * [1, 1, 0])
    B = X.inv() @ A @ X
    with pytest.warns(dk.errors.DegenerateMotionWarning):
        dk.solve_ax_xb(A, B)


def _about_parallel_axes(rng: np.random.Generator, angles: list[float], noise: float = 0.0
                        ) -> tuple[np.ndarray, dk.Displacement, dk.Displacement, dk.Displacement]:
    """Motions A about axes parallel to one direction u (through different points, with
    slides along u), B = X⁻¹ A X (noise on B): returns u, X, A, B."""
    u = rng.normal(size=3)
    u /= np.linalg.norm(u)
    X = dk.Displacement.random(rng)
    R = np.asarray(dk.Displacement.exp(dk.DualVector(np.outer(angles, u),
                                                     np.zeros((len(angles), 3)))).rotation)
    c = rng.normal(size=(len(angles), 3))                       # a point of each axis
    t = c - np.einsum("kij,kj->ki", R, c) + np.outer(rng.normal(size=len(angles)), u)
    A = dk.Displacement.from_rotation_translation(R, t)
    B = X.inv() @ A @ X
    if noise:
        B = B @ dk.Displacement.exp(dk.DualVector(rng.normal(scale=noise, size=(len(angles), 3)),
                                                  rng.normal(scale=noise, size=(len(angles), 3))))
    return u, X, A, B


@pytest.mark.parametrize("method", ["ml", "dual-tensor", "lines"])
@pytest.mark.parametrize("n", [2, 3])
def test_every_ax_xb_method_warns_on_motions_about_parallel_axes(method: str, n: int) -> None:
    """Issue 21 item 2: two (or three) motions about parallel axes leave the translation of X
    along them free; every method says so with the same DegenerateMotionWarning as the
    maximum-likelihood path (never a bare LinAlgError, never a silent return) and sets that
    translation to the stated reference (0), the rest exact."""
    u, X, A, B = _about_parallel_axes(np.random.default_rng(44 + n), [0.7, -1.1, 0.4][:n])
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        Xh = dk.solve_ax_xb(A, B, method=method)
    cats = {w.category for w in rec}
    assert cats == {dk.errors.DegenerateMotionWarning}, [str(w.message) for w in rec]
    text = str(rec[0].message)
    assert "parallel to" in text and "is not determined" in text and "sets it to 0" in text
    assert ("method='lines' needs" in text) == (method == "lines")
    np.testing.assert_allclose(np.asarray(Xh.rotation), np.asarray(X.rotation), atol=1e-9)
    t, t0 = np.asarray(Xh.translation), np.asarray(X.translation)
    assert abs(float(u @ t)) < 1e-9                                   # the reference
    np.testing.assert_allclose(t - u * (u @ t), t0 - u * (u @ t0), atol=1e-9)


@pytest.mark.parametrize("method", ["ml", "dual-tensor", "lines"])
def test_every_ax_xb_method_warns_alike_on_noisy_parallel_axes(method: str) -> None:
    u, X, A, B = _about_parallel_axes(np.random.default_rng(47), [0.7, -1.1, 0.4, 1.5], 1e-4)
    with pytest.warns(dk.errors.DegenerateMotionWarning, match="parallel to") as rec:
        Xh = dk.solve_ax_xb(A, B, method=method)
    assert all(issubclass(w.category, dk.errors.DegenerateMotionWarning) for w in rec)
    assert abs(float(u @ np.asarray(Xh.translation))) < 1e-3
    assert rot_deg(X, Xh) < 0.1


def test_lines_with_one_rotating_motion_warn_instead_of_raising() -> None:
    """Fewer than two motions that rotate: the lines method used to raise; now the closed
    form is used and the degeneracy is said, as for the other methods."""
    rng = np.random.default_rng(48)
    u, X, A, _ = _about_parallel_axes(rng, [0.9])
    shift = dk.Displacement.from_rotation_translation(np.eye(3), rng.normal(size=3))
    A2 = dk.Displacement.from_matrix(np.stack([A.as_matrix()[0], shift.as_matrix()]))
    B2 = X.inv() @ A2 @ X
    for method in ("ml", "dual-tensor", "lines"):
        with pytest.warns(dk.errors.DegenerateMotionWarning, match="parallel to"):
            Xh = dk.solve_ax_xb(A2, B2, method=method)
        np.testing.assert_allclose(np.asarray(Xh.rotation), np.asarray(X.rotation), atol=1e-9)
        assert abs(float(u @ np.asarray(Xh.translation))) < 1e-9, method


@pytest.mark.parametrize("method", ["ml", "dual-tensor"])
def test_ax_zb_and_calibration_warn_on_parallel_axes_with_every_method(method: str) -> None:
    """Stations whose gripper turns about one axis only: both solvers warn with every method,
    and X's translation along that axis is the reference (0) in each."""
    d = simulate_hand_eye(12, kind="planar", rotation_sigma=0, translation_sigma=0, seed=49)
    with pytest.warns(dk.errors.DegenerateMotionWarning, match="parallel to"):
        Xa, _ = dk.solve_ax_zb(d.robot, d.camera.inv(), method=method)
    with pytest.warns(dk.errors.DegenerateMotionWarning, match="parallel to"):
        res = dk.calibrate_hand_eye(d.robot, d.camera, method=method)
    assert res.degenerate and res.unobservable.shape == (1, 6)
    u = res.unobservable[0, 3:]
    for Xh in (Xa, res.X):
        assert abs(float(u @ np.asarray(Xh.translation))) < 1e-9
        assert rot_deg(d.X, Xh) < 1e-6


def test_solve_ax_zb_exact_and_same_as_calibration() -> None:
    d = simulate_hand_eye(10, rotation_sigma=0, translation_sigma=0, seed=43)
    X, Z = dk.solve_ax_zb(d.robot, d.camera.inv())
    assert X.allclose(d.X, atol=1e-9) and Z.allclose(d.Z, atol=1e-9)
    Xc, Zc = dk.solve_ax_zb(d.robot, d.camera.inv(), method="dual-tensor")
    assert Xc.allclose(d.X, atol=1e-9) and Zc.allclose(d.Z, atol=1e-9)


# ------------------------------------------------------------------ result object, errors
def test_result_is_frozen_and_reports() -> None:
    d = simulate_hand_eye(12, seed=44)
    res = dk.calibrate_hand_eye(d.robot, d.camera)
    with pytest.raises(AttributeError):
        res.degenerate = True  # type: ignore[misc]
    with pytest.raises(ValueError):
        res.X_covariance[0, 0] = 1.0
    assert res.rotation_residuals.shape == res.translation_residuals.shape == (12,)
    assert res.inliers.dtype == bool and res.inliers.all()
    text = res.summary("m")
    for needle in ("cam2gripper", "target2base", "95 %", "loop residuals", "noise per axis",
                   "every direction of X and Z is determined"):
        assert needle in text
    assert "HandEyeResult(" in repr(res)
    with pytest.raises(ValueError):
        res.bounds("Y")  # type: ignore[arg-type]


@pytest.mark.parametrize("kwargs, match", [
    (dict(setup="eye-on-hand"), "setup"),
    (dict(method="tsai"), "method"),
    (dict(rotation_sigma=-1.0), "rotation_sigma"),
    (dict(translation_sigma=(1.0, 2.0, 3.0)), "translation_sigma"),
])
def test_bad_options(kwargs: dict, match: str) -> None:
    d = simulate_hand_eye(6, seed=45)
    with pytest.raises(ValueError, match=match):
        dk.calibrate_hand_eye(d.robot, d.camera, **kwargs)


def test_bad_inputs() -> None:
    d = simulate_hand_eye(6, seed=46)
    with pytest.raises(ValueError, match="stations"):
        dk.calibrate_hand_eye(d.robot, d.camera[:5])
    with pytest.raises(ValueError, match="at least 3"):
        dk.calibrate_hand_eye(d.robot[:2], d.camera[:2])
    with pytest.raises(ValueError, match=r"\(N, 4, 4\)"):
        dk.calibrate_hand_eye(np.zeros((6, 3, 3)), d.camera)
    T = d.robot.as_matrix()
    T[2, :3, :3] *= 1.1
    with pytest.raises(dk.errors.NotOrthogonalError):
        dk.calibrate_hand_eye(T, d.camera)
    T = d.robot.as_matrix()
    T[3, 0, 3] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        dk.calibrate_hand_eye(T, d.camera)
    with pytest.raises(ValueError, match="motions"):
        dk.solve_ax_xb(d.robot[:1], d.camera[:1])


def test_serially_correlated_stations_widen_the_bounds() -> None:
    """Stations repeated in runs (like consecutive samples of two streams) are not independent:
    the covariance follows the residuals' autocorrelation instead of 1/N."""
    d = simulate_hand_eye(20, seed=47)
    assert dk.calibrate_hand_eye(d.robot, d.camera).correlation_lag == 0
    idx = np.repeat(np.arange(20), 6)
    rng = np.random.default_rng(0)
    jitter = dk.Displacement.exp(dk.DualVector(rng.normal(scale=1e-4, size=(120, 3)),
                                               rng.normal(scale=1e-5, size=(120, 3))))
    res1 = dk.calibrate_hand_eye(d.robot, d.camera)
    res6 = dk.calibrate_hand_eye(jitter @ d.robot[idx], d.camera[idx])
    assert res6.correlation_lag >= 3 and res6.effective_stations < 40
    # six copies of each station carry little more than one: the bounds barely shrink
    r1 = np.sqrt(np.trace(res1.X_covariance[:3, :3]))
    r6 = np.sqrt(np.trace(res6.X_covariance[:3, :3]))
    assert r6 > 0.6 * r1
    assert "correlated along the station sequence" in res6.summary()
    assert res1.effective_stations == 20


def _correlated_stream(seed: int, m: int = 200, rho: float = 0.97):
    """The simulated stream of :func:`simulate_correlated_stream` (time-correlated errors)."""
    from dualkin.estimate.handeye.demo import simulate_correlated_stream

    return simulate_correlated_stream(seed, m, rho)


def test_time_correlated_streams_get_block_dispersion_bounds(monkeypatch) -> None:
    """Stations from a continuous stream with errors correlated over tens of stations: the
    block-dispersion covariance covers the truth (about 95 %, slightly conservative), where
    the autocorrelation sandwich alone is wildly optimistic (≈ 15 %)."""
    def coverage() -> tuple[float, set]:
        hits, how = [], set()
        for k in range(20):
            X, G, C = _correlated_stream(k)
            res = quiet(robot=G, camera=C)
            xi = xi_error(X, res.X)
            hits.append(xi @ np.linalg.solve(res.X_covariance, xi) < CHI2_6_95)
            how.add(res.covariance_method)
        return float(np.mean(hits)), how

    cov_new, how_new = coverage()
    assert how_new == {"block-dispersion"}
    assert cov_new >= 0.85
    monkeypatch.setattr(covariance, "BLOCK_MIN_STATIONS", 10 ** 9)   # the sandwich alone
    cov_old, how_old = coverage()
    assert how_old == {"autocorrelation"} and cov_old <= 0.5
    monkeypatch.undo()
    _, G, C = _correlated_stream(0)
    res = quiet(robot=G, camera=C)
    assert res.block_dispersion.shape == (3,) and np.all(res.block_dispersion > 1.5)
    assert res.effective_stations < 0.25 * res.n_stations
    assert "block-dispersion" in res.summary()
    # independent stations keep the analytic covariance
    d = simulate_hand_eye(200, seed=3)
    res = dk.calibrate_hand_eye(d.robot, d.camera)
    assert res.covariance_method == "information" and res.block_dispersion.size == 0


def test_loops_that_do_not_close_are_said_and_the_convention_named() -> None:
    """A wrong pose convention is never a silent, trustworthy-looking result."""
    from dualkin.demo import simulate_hand_eye

    d = simulate_hand_eye(20, seed=1)
    with pytest.warns(dk.errors.LoopClosureWarning, match="camera poses inverted"), \
            pytest.warns(dk.errors.DegenerateMotionWarning, match="loops do not close"):
        res = dk.calibrate_hand_eye(d.robot, d.camera.inv())
    assert any("do not close" in m for m in res.messages)
    assert "do not close" in res.summary()
    # what the degeneracy analysis says under the wrong convention carries the caveat
    if res.degenerate:
        assert all("wrong pose convention" in m for m in res.messages[:-1])
    with pytest.warns(dk.errors.LoopClosureWarning, match="robot poses inverted"):
        dk.calibrate_hand_eye(d.robot.inv(), d.camera)
    with warnings.catch_warnings():
        warnings.simplefilter("error", dk.errors.LoopClosureWarning)
        good = dk.calibrate_hand_eye(d.robot, d.camera)  # right conventions: no warning
    assert not good.messages


def test_warnings_said_before_an_error_are_not_lost(monkeypatch) -> None:
    def boom(*args, **kwargs):
        warnings.warn("calibrate_hand_eye: something said first", dk.errors.DegenerateMotionWarning,
                      stacklevel=2)
        raise dk.errors.NotConvergedError("calibrate_hand_eye: then it failed")

    monkeypatch.setattr(api, "_run", boom)
    d = simulate_hand_eye(8, seed=2)
    with pytest.warns(dk.errors.DegenerateMotionWarning, match="said first"):
        with pytest.raises(dk.errors.NotConvergedError, match="then it failed"):
            dk.calibrate_hand_eye(d.robot, d.camera)


@pytest.mark.parametrize("n", [6, 10])
def test_base_change_changes_only_z_with_few_stations(n: int) -> None:
    """Few stations: the levels and the estimate converge slowly there, and every decision of
    the iteration (its stopping rule included) is frame-invariant, so X still agrees."""
    B = dk.Displacement.exp(dk.DualVector([0.3, 1.0, -0.4], [2.0, -1.0, 0.5]))
    for seed in range(5):
        d = simulate_hand_eye(n, seed=seed)
        a = quiet(robot=d.robot, camera=d.camera)
        b = quiet(robot=B @ d.robot, camera=d.camera)
        assert np.abs(xi_error(a.X, b.X)).max() < 1e-9


def test_warnings_follow_the_callers_filters_and_point_at_the_caller() -> None:
    """Under the default filter a warning from one line of the caller shows once, however
    often the line runs; its location is the caller's file."""
    d = simulate_hand_eye(20, kind="planar", seed=1)
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("default")
        for _ in range(3):
            dk.calibrate_hand_eye(d.robot, d.camera)
    got = [w for w in rec if issubclass(w.category, dk.errors.DegenerateMotionWarning)]
    assert len(got) == 1
    assert got[0].filename == __file__


def test_closed_form_on_planar_motion_closes_its_loops() -> None:
    """The degeneracy analysis finds the planar robot's axes parallel within the noise, so
    the closed form takes its rotation about them from the translations (its planar
    branch) and sets the translation along them to the reference: its loops close (it used
    to take that rotation from the noise of the axes, and the loops did not close)."""
    d = simulate_hand_eye(20, kind="planar", seed=1)
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        dt = dk.calibrate_hand_eye(d.robot, d.camera, method="dual-tensor")
    assert {w.category for w in rec} == {dk.errors.DegenerateMotionWarning}
    ml = quiet(robot=d.robot, camera=d.camera)
    assert rot_deg(ml.X, dt.X) < 1.0 and trans_err(ml.X, dt.X) < 0.02
    u = dt.unobservable[0, 3:]
    assert abs(float(u @ np.asarray(dt.X.translation))) < 1e-9


def test_loops_that_only_ml_closes_are_told_to_use_ml() -> None:
    """When the closed form's loops do not close and maximum likelihood's do, the note says
    so (the check refits the alternatives by maximum likelihood)."""
    from dualkin.estimate.handeye import diagnosis

    d = simulate_hand_eye(12, seed=2)
    big = np.full(12, np.radians(20.0))
    tC = np.asarray(d.camera.translation)
    note = diagnosis._loop_closure(dk.calibrate_hand_eye, d.robot, d.camera, "eye-in-hand",
                                   False, "dual-tensor", big, big, tC, np.ones(12, bool))
    assert note is not None and "with the maximum-likelihood refinement (method='ml') they "\
        "close" in note


def _orbiting_stations(n: int, seed: int
                       ) -> tuple[dk.Displacement, dk.Displacement, dk.Displacement]:
    """A camera on the gripper that keeps the target in view: it turns about the target's
    origin, over ±50° about one axis and 2° about another (as in ETH ASL's simulated arm),
    its path jittered by 2 cm; precise robot, camera at 0.1° / 0.5 mm."""
    rng = np.random.default_rng(seed)
    X = dk.Displacement.exp(dk.DualVector([1.2, -0.6, 0.5], [0.02, -0.01, 0.05]))
    Z = dk.Displacement.from_rotation_translation(np.eye(3), [0.7, -0.2, 0.0])
    above = dk.Displacement.from_rotation_translation(np.diag([1.0, -1.0, -1.0]), [0, 0, 0.9])
    ang = np.radians(np.stack([rng.uniform(-50, 50, n), rng.normal(0, 2, n),
                               rng.normal(0, 0.1, n)], axis=1))
    cam = dk.Displacement.exp(dk.DualVector(ang, np.zeros((n, 3)))) @ above  # cam in target
    cam = dk.Displacement.from_rotation_translation(cam.rotation,
                                                    cam.translation + rng.normal(0, 0.02, (n, 3)))

    def noisy(P: dk.Displacement, sr: float, st: float) -> dk.Displacement:
        W = dk.Displacement.exp(dk.DualVector(rng.normal(0, sr, (n, 3)), np.zeros((n, 3))))
        return dk.Displacement.from_rotation_translation(W.rotation @ P.rotation,
                                                         P.translation + rng.normal(0, st, (n, 3)))

    return (noisy(Z @ cam @ X.inv(), np.radians(0.005), 5e-5),
            noisy(cam.inv(), np.radians(0.1), 5e-4), X)


def test_a_wrong_convention_whose_loops_look_only_noisy_is_said() -> None:
    """Orbiting motions let a wrong convention close the loops to ~4 cm and 0.3° — under
    the 5° / 10 % test of open loops, but 40× worse than the right one, with X about a metre
    off: the result must not come back with nothing but "poorly determined" notes."""
    G, C, X = _orbiting_stations(80, seed=0)
    with warnings.catch_warnings():
        warnings.simplefilter("error", dk.errors.LoopClosureWarning)
        good = dk.calibrate_hand_eye(G, C)
    assert np.linalg.norm(good.X.translation - X.translation) < 0.01
    assert not good.messages
    for robot, camera, named in ((G, C.inv(), "camera poses inverted"),
                                 (G.inv(), C, "robot poses inverted")):
        with pytest.warns(dk.errors.LoopClosureWarning, match="close far better") as rec, \
                warnings.catch_warnings():
            warnings.simplefilter("ignore", dk.errors.DegenerateMotionWarning)  # said too
            bad = dk.calibrate_hand_eye(robot, camera)
        text = " ".join(str(w.message) for w in rec
                        if issubclass(w.category, dk.errors.LoopClosureWarning))
        assert named in text.split("; also")[0] or "setup='eye-to-hand'" in text
        assert np.degrees(np.sqrt(np.mean(bad.rotation_residuals**2))) < 5  # not grossly open
        assert any("close far better" in m for m in bad.messages)


@pytest.mark.parametrize("who", ["robot", "camera"])
def test_quaternions_read_in_the_wrong_order_are_named(who: str) -> None:
    """x y z w columns read as w x y z (dualkin's default scalar_first=True on a scalar-last
    file): the loops do not close, and the note says which quaternions to re-read — also
    when the camera poses were inverted after the reading (re-reading does not commute with
    inverting)."""
    from dualkin.demo import simulate_hand_eye

    d = simulate_hand_eye(20, seed=4)

    def misread(P: dk.Displacement) -> dk.Displacement:
        q, t = P.as_quaternion_translation(scalar_first=False)  # the file: x y z w
        return dk.Displacement.from_quaternion_translation(q, t)  # read as w x y z

    robot = misread(d.robot) if who == "robot" else d.robot
    camera = misread(d.camera.inv()).inv() if who == "camera" else d.camera
    with pytest.warns(dk.errors.LoopClosureWarning,
                      match=f"with the {who}'s quaternions in the other order"), \
            warnings.catch_warnings():
        warnings.simplefilter("ignore", dk.errors.DegenerateMotionWarning)
        dk.calibrate_hand_eye(robot, camera)
