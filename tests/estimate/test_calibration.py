"""calibrate_chain: exact recovery, identifiability, honest error bars, robustness, the
camera on the flange, pose selection and the joint lines of single-joint motions."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import dualkin as dk
from dualkin.estimate.calibration.model import adjoint
from robots import SKEWED, robot_path

ARMS = [("panda_description/urdf/panda.urdf", "panda_link0", "panda_hand"),
        ("ur_description/urdf/ur5_robot.urdf", "base_link", "tool0"),
        ("kinova_description/robots/kinova.urdf", "base", "j2s6s200_end_effector")]


def perturbed(chain: dk.Chain, rng: np.random.Generator, rot_deg: float = 0.3,
              trans: float = 1e-3, offset_deg: float = 0.2) -> dk.Chain:
    """The 'real' arm: each joint line moved by ~rot_deg / trans, encoder offsets, home off."""
    S = np.concatenate([chain.screws.real, chain.screws.dual], axis=1)
    out = []
    for j in range(S.shape[0]):
        e = np.concatenate([rng.normal(size=3) * np.radians(rot_deg), rng.normal(size=3) * trans])
        G = dk.Displacement.exp(dk.DualVector(e[:3], e[3:]))
        out.append(adjoint(G.rotation, G.translation) @ S[j])
    S2 = np.array(out)
    M = dk.Displacement.exp(dk.DualVector(rng.normal(size=3) * np.radians(rot_deg),
                                          rng.normal(size=3) * trans)) @ chain.home
    # encoder offsets: q_real = q + o, i.e. the product of exp(o_j S_j) moves the later lines
    off = rng.uniform(0.05, 0.3, S2.shape[0]) * np.radians(1) * rng.choice([-1, 1], S2.shape[0])
    real = dk.Chain.from_screws(dk.DualVector(S2[:, :3], S2[:, 3:]), M, kinds=chain.kinds)
    T0 = dk.Displacement.identity()
    S3 = []
    for j in range(S2.shape[0]):
        s = dk.DualVector(S2[j, :3], S2[j, 3:])
        Sj = T0 @ s
        S3.append(np.concatenate([Sj.real, Sj.dual]))
        T0 = T0 @ dk.Displacement.exp(s * off[j])
    S3 = np.array(S3)
    return dk.Chain.from_screws(dk.DualVector(S3[:, :3], S3[:, 3:]), T0 @ M, kinds=real.kinds)


def _q(chain: dk.Chain, rng: np.random.Generator, n: int) -> np.ndarray:
    lo, hi = chain.limits[:, 0], chain.limits[:, 1]
    lo = np.where(np.isfinite(lo), lo, -np.pi)
    hi = np.where(np.isfinite(hi), hi, np.pi)
    return rng.uniform(lo, hi, (n, chain.dof))


@pytest.mark.parametrize(("rel", "base", "tip"), ARMS, ids=[a[0].split("/")[0] for a in ARMS])
def test_noise_free_measurements_recover_the_true_chain(rel, base, tip):
    nominal = dk.Chain.from_urdf(robot_path(rel), base=base, tip=tip)
    rng = np.random.default_rng(1)
    real = perturbed(nominal, rng)
    B = dk.Displacement.random(rng)  # the tracker frame
    q, qn = _q(nominal, rng, 40), _q(nominal, rng, 25)
    cal = dk.calibrate_chain(nominal, q, B @ real.fk(q), rotation_sigma=1e-7,
                             translation_sigma=1e-7)
    r = sum(k != "prismatic" for k in nominal.kinds)
    assert cal.identifiable.rank == cal.identifiable.expected == 4 * r + 2 * (nominal.dof - r) + 6
    got = (cal.base @ cal.chain.fk(qn)).as_matrix()
    np.testing.assert_allclose(got, (B @ real.fk(qn)).as_matrix(), atol=1e-9)
    # positions only, a point off the last axis
    tp = np.array([0.03, -0.02, 0.08])
    cal = dk.calibrate_chain(nominal, q, (B @ real.fk(q)).apply(tp), kind="position",
                             tool=tp, translation_sigma=1e-7)
    assert cal.identifiable.rank == 4 * r + 2 * (nominal.dof - r) + 3
    got = (cal.base @ cal.chain.fk(qn)).apply(tp)
    np.testing.assert_allclose(got, (B @ real.fk(qn)).apply(tp), atol=1e-9)
    assert cal.chain.joint_names == nominal.joint_names


def test_prismatic_and_skewed_joints():
    nominal = dk.Chain.from_urdf(SKEWED, base="base", tip="tool")
    rng = np.random.default_rng(3)
    real = perturbed(nominal, rng)
    q, qn = _q(nominal, rng, 40), _q(nominal, rng, 10)
    cal = dk.calibrate_chain(nominal, q, real.fk(q), rotation_sigma=1e-7,
                             translation_sigma=1e-7)
    r = sum(k != "prismatic" for k in nominal.kinds)
    assert cal.identifiable.rank == 4 * r + 2 * (nominal.dof - r) + 6
    np.testing.assert_allclose((cal.base @ cal.chain.fk(qn)).as_matrix(),
                               real.fk(qn).as_matrix(), atol=1e-9)


def _small_arm() -> dk.Chain:
    S = dk.DualVector([[0, 0, 1], [0, 1, 0], [0, 1, 0], [1, 0, 0]],
                      [[0, 0, 0], [-0.3, 0, 0], [-0.3, 0, 0.5], [0, 0.3, -0.1]])
    S = dk.DualVector(S.real, np.cross(np.array([[0, 0, 0], [0, 0, 0.3], [0.5, 0, 0.3],
                                                 [0.8, 0, 0.3]]), S.real))
    home = dk.Displacement.from_rotation_translation(np.eye(3), [0.9, 0.0, 0.3])
    return dk.Chain.from_screws(S, home)


def test_a_joint_that_does_not_move():
    nominal = _small_arm()
    rng = np.random.default_rng(5)
    real = perturbed(nominal, rng)
    q = _q(nominal, rng, 30)
    q[:, 2] = 0.4  # joint 3 stays put
    with pytest.warns(dk.errors.DegenerateMotionWarning, match="q3 does not move"):
        cal = dk.calibrate_chain(nominal, q, real.fk(q), rotation_sigma=1e-5,
                                 translation_sigma=1e-5)
    assert cal.identifiable.rank < cal.identifiable.expected
    assert "q3" in cal.identifiable.describe()
    qn = _q(nominal, rng, 6)
    cov = cal.predict_error(qn)  # joint 3 moves there: no precision claimed
    assert np.all(np.isinf(cov))
    qn[:, 2] = 0.4
    cov = cal.predict_error(qn)  # where it is where it was: determined
    assert np.all(np.isfinite(cov))


def _trial(nominal, rng, n_st=40, sigma=3e-5, kind="position", with_real=False):
    real = perturbed(nominal, rng, rot_deg=0.3, trans=1e-3)
    q, qn = _q(nominal, rng, n_st), _q(nominal, rng, 20)
    tp = np.array([0.05, 0.02, 0.1])
    meas = real.fk(q).apply(tp) + rng.normal(size=(n_st, 3)) * sigma
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", dk.errors.DegenerateMotionWarning)
        cal = dk.calibrate_chain(nominal, q, meas, kind="position", tool=tp)
    err = (cal.base @ cal.chain.fk(qn)).apply(tp) - real.fk(qn).apply(tp)
    if with_real:
        return cal, err, cal.predict_error(qn), real
    return cal, err, cal.predict_error(qn)


def _ad(s: np.ndarray) -> np.ndarray:
    """ad of the twist s = (ω, v) on (ω, v): [s, x] = ad_s x."""
    from dualkin._kernels import skew

    out = np.zeros((6, 6))
    out[:3, :3] = skew(s[:3])
    out[3:, :3] = skew(s[3:])
    out[3:, 3:] = skew(s[:3])
    return out


def test_error_bars_hold():
    nominal = _small_arm()
    rng = np.random.default_rng(11)
    inside, sq, pred, lines = [], [], [], []
    for _ in range(200):
        cal, err, cov, real = _trial(nominal, rng, with_real=True)
        m2 = np.einsum("ki,kij,kj->k", err, np.linalg.inv(cov), err)
        inside.append(np.mean(m2 <= 7.815))  # 95 % of χ²(3)
        sq.append(np.mean(np.sum(err**2, axis=1)))
        pred.append(np.mean(np.trace(cov, axis1=1, axis2=2)))
        # each joint line's 6×6 block (measurement frame = the real arm's base frame here):
        # line_true ≈ line_est − ad(line_est) η, so the line's change has covariance
        # ad C adᵀ (rank 4: a line has 4 parameters); the first line is the base's gauge
        AdB = adjoint(cal.base.rotation, cal.base.translation)
        St = np.concatenate([real.screws.real, real.screws.dual], axis=1)
        Se = np.concatenate([cal.chain.screws.real, cal.chain.screws.dual], axis=1)
        for j in range(1, nominal.dof):
            s_e = AdB @ Se[j]
            ad = _ad(s_e)
            C = cal.covariance[6 * j:6 * j + 6, 6 * j:6 * j + 6]
            U, sv, _ = np.linalg.svd(ad @ C @ ad.T)
            assert int(np.sum(sv > 1e-9 * sv[0])) == 4
            d = U[:, :4].T @ (St[j] - s_e)
            lines.append(float(np.sum(d**2 / sv[:4])) <= 9.488)  # 95 % of χ²(4)
    coverage = float(np.mean(inside))
    assert 0.92 <= coverage <= 0.98, coverage
    ratio = np.sqrt(np.mean(sq) / np.mean(pred))
    assert 0.9 <= ratio <= 1.1, ratio  # the held-out error is the Gauss–Markov one
    line_coverage = float(np.mean(lines))
    assert 0.92 <= line_coverage <= 0.98, line_coverage


def test_robust_finds_stations_on_a_wrong_target():
    nominal = _small_arm()
    rng = np.random.default_rng(13)
    real = perturbed(nominal, rng)
    q, qn = _q(nominal, rng, 40), _q(nominal, rng, 20)
    sig = 2e-5
    meas = real.fk(q)
    meas = dk.Displacement.exp(dk.DualVector(rng.normal(size=(40, 3)) * sig,
                                             rng.normal(size=(40, 3)) * sig)) @ meas
    clean = dk.calibrate_chain(nominal, q, meas)
    bad = meas.as_matrix()
    bad[[3, 17, 29], :3, 3] += [0.004, -0.003, 0.002]  # another target, millimetres away
    res = dk.calibrate_chain(nominal, q, bad, robust=True)
    assert not res.inliers[[3, 17, 29]].any()
    assert res.inliers.sum() >= 40 - 3 - 1
    e_clean = np.linalg.norm((clean.base @ clean.chain.fk(qn)).translation
                             - real.fk(qn).translation, axis=1)
    e_rob = np.linalg.norm((res.base @ res.chain.fk(qn)).translation
                           - real.fk(qn).translation, axis=1)
    assert np.sqrt(np.mean(e_rob**2)) <= 1.25 * np.sqrt(np.mean(e_clean**2)) + 1e-6


def test_camera_on_the_flange():
    nominal = _small_arm()
    rng = np.random.default_rng(17)
    X = dk.Displacement.exp(dk.DualVector([0.1, -0.2, 0.3], [0.02, 0.01, 0.05]))
    Z = dk.Displacement.exp(dk.DualVector([0.0, 0.3, -0.1], [1.0, 0.2, 0.1]))
    q = _q(nominal, rng, 25)
    C = (nominal.fk(q) @ X).inv() @ Z  # target2cam, exact kinematics
    cal = dk.calibrate_chain(nominal, q, C, kind="camera", rotation_sigma=1e-7,
                             translation_sigma=1e-7)
    he = dk.calibrate_hand_eye(nominal.fk(q), C)
    np.testing.assert_allclose(cal.tool.as_matrix(), he.X.as_matrix(), atol=1e-9)
    np.testing.assert_allclose(cal.base.inv().as_matrix(), he.Z.as_matrix(), atol=1e-9)
    # perturbed kinematics: joint calibration beats hand-eye on the nominal model
    real = perturbed(nominal, rng, rot_deg=0.3, trans=2e-3)
    q, qn = _q(nominal, rng, 40), _q(nominal, rng, 20)
    noise = 1e-4

    def camera(qq):
        C = (real.fk(qq) @ X).inv() @ Z
        n = qq.shape[0]
        return dk.Displacement.exp(dk.DualVector(rng.normal(size=(n, 3)) * noise,
                                                 rng.normal(size=(n, 3)) * noise * 0.1)) @ C

    Cm, Cn = camera(q), camera(qn)
    cal = dk.calibrate_chain(nominal, q, Cm, kind="camera")
    he = dk.calibrate_hand_eye(nominal.fk(q), Cm)

    def loops(pred):
        d = Cn @ pred.inv()
        return (np.sqrt(np.mean(np.sum(d.log().real ** 2, axis=1))),
                np.sqrt(np.mean(np.sum(d.translation ** 2, axis=1))))

    ours = loops((cal.base @ cal.chain.fk(qn) @ cal.tool).inv())
    theirs = loops((nominal.fk(qn) @ he.X).inv() @ he.Z)
    assert ours[0] <= 0.5 * theirs[0] and ours[1] <= 0.5 * theirs[1], (ours, theirs)


def test_pose_selection_beats_random():
    nominal = _small_arm()
    rng = np.random.default_rng(19)
    work = np.array([0.2, -0.4, 0.6, 0.1])
    better = 0
    trials = 6
    for _ in range(trials):
        cand = work + rng.uniform(-1, 1, (300, 4))
        pick = dk.select_calibration_poses(nominal, cand, 30, kind="position",
                                           tool=[0.05, 0.02, 0.1])
        rand = rng.choice(300, 30, replace=False)
        errs = []
        for idx in (pick, rand):
            e = []
            for _rep in range(5):
                real = perturbed(nominal, rng)
                tp = np.array([0.05, 0.02, 0.1])
                qq = cand[idx]
                meas = real.fk(qq).apply(tp) + rng.normal(size=(30, 3)) * 3e-5
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", dk.errors.DegenerateMotionWarning)
                    cal = dk.calibrate_chain(nominal, qq, meas, kind="position", tool=tp,
                                             translation_sigma=3e-5)
                qn = work + rng.uniform(-1, 1, (20, 4))
                e.append(np.mean(np.sum(((cal.base @ cal.chain.fk(qn)).apply(tp)
                                         - real.fk(qn).apply(tp)) ** 2, axis=1)))
            errs.append((np.mean(e), cal.observability.O1))
        better += errs[0][0] < errs[1][0]
    assert better >= 0.8 * trials


def test_joint_axes_from_motion():
    rng = np.random.default_rng(23)
    lines = [dk.DualVector.from_line(rng.normal(size=3), rng.normal(size=3)) for _ in range(2)]
    recs = []
    for L in lines:
        frames = dk.Displacement.exp(L * np.linspace(0, 1.2, 40)) @ dk.Displacement.random(rng)
        noise = rng.normal(size=(40, 6)) * 1e-4
        recs.append(dk.Displacement.exp(dk.DualVector(noise[:, :3], noise[:, 3:])) @ frames)
    slide = dk.Displacement.from_rotation_translation(
        np.broadcast_to(np.eye(3), (20, 3, 3)), np.linspace(0, 0.3, 20)[:, None] * [0, 0.6, 0.8])
    recs.append(slide)
    axes = dk.joint_axes_from_motion(recs, kinds=["revolute", "revolute", "prismatic"])
    for j, L in enumerate(lines):
        u = axes.screws.real[j]
        assert np.degrees(np.arccos(abs(u @ L.real))) < 0.05
        np.testing.assert_allclose(axes.screws[j].line_point(), L.line_point(), atol=1e-3)
        assert 0 < axes.direction_std[j] < np.radians(0.05)
    np.testing.assert_allclose(axes.screws.dual[2], [0, 0.6, 0.8], atol=1e-12)


def test_bad_input():
    arm = _small_arm()
    q = np.zeros((5, 4))
    with pytest.raises(ValueError, match="shape"):
        dk.calibrate_chain(arm, np.zeros((5, 3)), arm.fk(q))
    with pytest.raises(ValueError, match="kind"):
        dk.calibrate_chain(arm, q, arm.fk(q), kind="laser")
    with pytest.raises(ValueError, match="at least 3"):
        dk.calibrate_chain(arm, q[:2], arm.fk(q[:2]))
    with pytest.raises(ValueError, match="positions"):
        dk.calibrate_chain(arm, q, np.zeros((5, 4)), kind="position")
    with pytest.raises(TypeError, match="Chain"):
        dk.calibrate_chain("arm", q, arm.fk(q))
    bad = q.copy()
    bad[2, 1] = np.nan
    with pytest.raises(ValueError, match="not finite"):
        dk.calibrate_chain(arm, bad, arm.fk(q))


def test_joint_values_outside_the_limits_are_said_degrees_named():
    """Recorded joint values far outside the URDF's limits are a DataWarning naming the
    first; values that look like degrees say so (radians are expected)."""
    chain = dk.Chain.from_urdf(robot_path(ARMS[0][0]), base=ARMS[0][1], tip=ARMS[0][2])
    q = _q(chain, np.random.default_rng(2), 30)
    T = chain.fk(q)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # values within the limits: nothing to say
        dk.calibrate_chain(chain, q, T)
    with pytest.warns(dk.errors.DataWarning, match=r"outside the joint limits.*station \d+, "
                      r"panda_joint\d = .*in degrees\? q is in radians"):
        try:
            dk.calibrate_chain(chain, np.degrees(q), T)
        except dk.errors.NotConvergedError:  # (what degrees usually end in)
            pass
    far = q.copy()
    far[3, 2] = 4.0  # outside [-2.9, 2.9], not degrees
    with pytest.warns(dk.errors.DataWarning, match=r"station 3, panda_joint3 = 4 ") as rec:
        dk.calibrate_chain(chain, far, chain.fk(far))
    assert not any("degrees" in str(w.message) for w in rec)
    far[3, 2] = 7.0  # one wild value beyond 2π in a column of radians: still not degrees
    with pytest.warns(dk.errors.DataWarning, match=r"station 3, panda_joint3 = 7 ") as rec:
        try:
            dk.calibrate_chain(chain, far, chain.fk(far))
        except dk.errors.NotConvergedError:
            pass
    assert not any("degrees" in str(w.message) for w in rec)


def test_the_calibrated_chain_goes_back_to_urdf(tmp_path):
    nominal = dk.Chain.from_urdf(robot_path(ARMS[0][0]), base=ARMS[0][1], tip=ARMS[0][2])
    rng = np.random.default_rng(29)
    real = perturbed(nominal, rng)
    q, qn = _q(nominal, rng, 30), _q(nominal, rng, 10)
    cal = dk.calibrate_chain(nominal, q, real.fk(q), rotation_sigma=1e-7,
                             translation_sigma=1e-7)
    path = tmp_path / "calibrated.urdf"
    cal.chain.to_urdf(path)
    again = dk.Chain.from_urdf(path, base=ARMS[0][1], tip=ARMS[0][2])
    np.testing.assert_allclose(again.fk(qn).as_matrix(), cal.chain.fk(qn).as_matrix(),
                               atol=1e-12)
    assert again.joint_names == nominal.joint_names
    np.testing.assert_array_equal(again.limits, nominal.limits)


def test_a_known_base_identifies_the_first_joint_too():
    nominal = _small_arm()
    rng = np.random.default_rng(31)
    real = perturbed(nominal, rng)  # the first joint's line is off as well
    q, qn = _q(nominal, rng, 30), _q(nominal, rng, 10)
    cal = dk.calibrate_chain(nominal, q, real.fk(q), base=dk.Displacement.identity(),
                             rotation_sigma=1e-7, translation_sigma=1e-7)
    assert cal.base.allclose(dk.Displacement.identity())
    assert cal.identifiable.rank == cal.identifiable.expected
    np.testing.assert_allclose(cal.chain.fk(qn).as_matrix(), real.fk(qn).as_matrix(), atol=1e-9)
    assert "given" in cal.identifiable.describe()
    # a point on the last joint's axis: that joint is named
    u = nominal.screws.real[-1]
    axis_pt = np.cross(u, nominal.screws.dual[-1])  # a point on the last axis, base frame
    tp = nominal.home.inv().apply(axis_pt + 0.1 * u)
    with pytest.warns(dk.errors.DegenerateMotionWarning, match="axis"):
        res = dk.calibrate_chain(nominal, q, nominal.fk(q).apply(tp), kind="position", tool=tp,
                                 translation_sigma=1e-6)
    assert res.identifiable.rank < res.identifiable.expected


def test_the_guide_runs():
    import doctest
    from pathlib import Path

    guide = Path(__file__).resolve().parents[2] / "docs" / "robot-calibration.md"
    res = doctest.testfile(str(guide), module_relative=False,
                           optionflags=doctest.NORMALIZE_WHITESPACE | doctest.ELLIPSIS)
    assert res.attempted >= 5 and res.failed == 0


def test_twists_model():
    nominal = _small_arm()
    rng = np.random.default_rng(37)
    real = perturbed(nominal, rng)
    q, qn = _q(nominal, rng, 40), _q(nominal, rng, 10)
    meas = dk.Displacement.exp(dk.DualVector(rng.normal(size=(40, 3)) * 1e-5,
                                             rng.normal(size=(40, 3)) * 1e-5)) @ real.fk(q)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", dk.errors.DegenerateMotionWarning)
        cal = dk.calibrate_chain(nominal, q, meas, model="twists")
    err = np.linalg.norm(cal.fk(qn).translation - real.fk(qn).translation, axis=1)
    assert np.sqrt(np.mean(err**2)) < 1e-4
    # the twists model's own Jacobian is propagated (it was the lines model's: all inf)
    cov = cal.predict_error(qn)
    assert np.isfinite(cov).all()
    assert np.all(np.sqrt(np.trace(cov, axis1=1, axis2=2)) < 1e-3)
    if cal.chain is None:
        assert "cal.fk" in cal.identifiable.describe()
    else:
        np.testing.assert_allclose((cal.base @ cal.chain.fk(qn)).as_matrix(),
                                   cal.fk(qn).as_matrix(), atol=1e-9)


def test_fk_of_a_measured_point_is_the_point():
    """kind="position": cal.fk(q) is the measured point (what predict_error is about), as
    cal.base @ cal.chain.fk(q) @ cal.tool; it was the tip moved once more by the tool
    offset, 0.25 m off on an arm whose point is 0.12 m from the flange."""
    nominal = _small_arm()
    rng = np.random.default_rng(41)
    real = perturbed(nominal, rng)
    tp = np.array([0.05, 0.02, 0.1])
    q, qn = _q(nominal, rng, 30), _q(nominal, rng, 8)
    cal = dk.calibrate_chain(nominal, q, real.fk(q).apply(tp), kind="position", tool=tp,
                             translation_sigma=1e-6)
    truth = real.fk(qn).apply(tp)
    np.testing.assert_allclose(cal.fk(qn).translation, truth, atol=1e-9)
    np.testing.assert_allclose((cal.base @ cal.chain.fk(qn) @ cal.tool).as_matrix(),
                               cal.fk(qn).as_matrix(), atol=1e-12)
    np.testing.assert_allclose(cal.fk(qn[0]).translation, truth[0], atol=1e-9)


def test_bad_measurements_and_noise_levels_are_refused_by_name():
    arm = _small_arm()
    q = _q(arm, np.random.default_rng(3), 8)
    M = arm.fk(q).as_matrix().copy()
    M[5, 1, 3] = np.nan  # was a bare LinAlgError ("SVD did not converge")
    with pytest.raises(ValueError, match=r"not finite \(station 5\)"):
        dk.calibrate_chain(arm, q, M)
    P = arm.fk(q).translation.copy()
    P[6, 0] = np.inf
    with pytest.raises(ValueError, match="not finite at station 6"):
        dk.calibrate_chain(arm, q, P, kind="position")
    # poses where positions are expected: was numpy's "setting an array element with a
    # sequence"
    with pytest.raises(ValueError, match="got poses"):
        dk.calibrate_chain(arm, q, arm.fk(q), kind="position")
    with pytest.raises(ValueError, match="got poses"):
        dk.calibrate_chain(arm, q, arm.fk(q).as_matrix(), kind="position")
    for bad in (-1.0, 0.0, np.nan, np.inf):  # -1 used to run, with nonsense weights
        with pytest.raises(ValueError, match="rotation_sigma must be a finite number > 0"):
            dk.calibrate_chain(arm, q, arm.fk(q), rotation_sigma=bad)
        with pytest.raises(ValueError, match="translation_sigma must be a finite number > 0"):
            dk.calibrate_chain(arm, q, arm.fk(q), translation_sigma=bad)


@pytest.mark.parametrize("kind, n", [("pose", 3), ("position", 4)])
def test_fewer_equations_than_unknowns(kind, n):
    """3 poses (18 equations) or 4 positions (12) of a 4-joint arm (22 and 19 unknowns): the
    rank is what they reach, the rest is named, nothing is claimed (it was an IndexError)."""
    arm = _small_arm()
    rng = np.random.default_rng(7)
    real = perturbed(arm, rng)
    q = _q(arm, rng, n)
    meas = real.fk(q) if kind == "pose" else real.fk(q).translation
    with pytest.warns(dk.errors.DegenerateMotionWarning, match="do not determine"):
        cal = dk.calibrate_chain(arm, q, meas, kind=kind, rotation_sigma=1e-4,
                                 translation_sigma=1e-4)
    rows = 6 * n if kind == "pose" else 3 * n
    assert cal.identifiable.rank <= rows < cal.identifiable.expected
    assert np.all(np.isinf(cal.predict_error(_q(arm, rng, 4))))


@pytest.mark.parametrize("kind", ["pose", "position"])
def test_measurements_in_another_length_unit_are_said(kind):  # (where Gauss–Newton converges:
    # elsewhere the 1000x arm is a NotConvergedError, which says something too)
    """Tracker in mm, chain in metres: the lines model places every line anywhere, so the
    1000x larger arm fits the stations to rounding (rank full, no warning: a perfect-looking
    calibration with lines metres off). The distance from the nominal model says it."""
    rel, base, tip = ARMS[0]
    nominal = dk.Chain.from_urdf(robot_path(rel), base=base, tip=tip)
    rng = np.random.default_rng(43)
    real = perturbed(nominal, rng)
    q = _q(nominal, rng, 30)
    T = real.fk(q)
    tp = np.array([0.05, 0.02, 0.1])
    mm = (dk.Displacement.from_rotation_translation(T.rotation, 1000 * T.translation)
          if kind == "pose" else 1000 * T.apply(tp))
    tool = None if kind == "pose" else tp
    with pytest.warns(dk.errors.DataWarning, match="far from the nominal one.*length unit"):
        dk.calibrate_chain(nominal, q, mm, kind=kind, tool=tool)
    with warnings.catch_warnings():  # the same arm in metres: nothing to say
        warnings.simplefilter("error", dk.errors.DataWarning)
        m = T if kind == "pose" else T.apply(tp)
        dk.calibrate_chain(nominal, q, m, kind=kind, tool=tool, rotation_sigma=1e-4,
                           translation_sigma=1e-4)


def test_error_bars_hold_with_few_stations():
    """8 positions of the 4-joint arm: 24 equations for 19 unknowns leave 5 degrees of
    freedom to estimate the noise from; the 95 % regions of predict_error are widened by
    the F/χ² quantile ratio for them (they covered about 85 % without)."""
    nominal = _small_arm()
    rng = np.random.default_rng(13)
    inside = []
    for _ in range(150):
        _, err, cov = _trial(nominal, rng, n_st=8)
        m2 = np.einsum("ki,kij,kj->k", err, np.linalg.inv(cov), err)
        inside.append(np.mean(m2 <= 7.815))
    coverage = float(np.mean(inside))
    assert 0.93 <= coverage <= 0.995, coverage
