"""Time alignment of two pose streams (``dk.estimate.align_streams``), synthetic and real.

Synthetic streams: one smooth rigid motion sampled at 50 Hz (a) and 30 Hz (b); b is seen
through other fixed frames and inverted (like a camera's pose in the target frame) and its
stamps run on another clock.  The real pair is ETH ASL's robot arm + camera recording in
``../shared/data/handeye`` (skipped when absent).
"""

from __future__ import annotations

import re
import warnings
from pathlib import Path

import numpy as np
import pytest

import dualkin as dk

DATA = Path(__file__).resolve().parents[2].parent / "shared" / "data" / "handeye"
CHI2_6_95 = 12.591587243743977  # χ²₆ 95 % quantile
REAL_ROBOT = DATA / "robot_arm_complete_bag_color_and_ir_base_link_sr300_hinge.csv"
REAL_CAMERA = DATA / "robot_arm_complete_bag_color_and_ir_target_ir.csv"


def motion(t: np.ndarray, seed: int) -> dk.Displacement:
    rng = np.random.default_rng(seed)
    f = rng.uniform(0.05, 0.4, (3, 3))
    ph = rng.uniform(0, 2 * np.pi, (3, 3))
    am = rng.uniform(0.2, 0.8, (3, 3))
    w = sum(am[k] * np.sin(2 * np.pi * f[k] * t[:, None] + ph[k]) for k in range(3))
    v = 0.3 * sum(am[k] * np.cos(2 * np.pi * f[k] * t[:, None] + ph[k]) for k in range(3))
    return dk.Displacement.exp(dk.DualVector(w, v))


def noisy(P: dk.Displacement, rng: np.random.Generator, sr: float, st: float
          ) -> dk.Displacement:
    n = P.shape[0]
    R = dk.Displacement.exp(dk.DualVector(rng.normal(scale=sr, size=(n, 3)), np.zeros((n, 3))))
    return dk.Displacement.from_rotation_translation(
        np.asarray((R @ P).rotation), np.asarray(P.translation) + rng.normal(scale=st, size=(n, 3)))


def streams(seed: int, offset: float, sr: float = 0.0, st: float = 0.0):
    rng = np.random.default_rng(seed)
    ta = np.arange(0.0, 40.0, 0.02) + rng.uniform(0, 0.02)
    tb_true = np.arange(0.3, 39.5, 1 / 30)
    W, X = dk.Displacement.random(rng), dk.Displacement.random(rng)
    a = motion(ta, seed)
    b = (W @ motion(tb_true, seed) @ X).inv()
    if sr:
        a, b = noisy(a, rng, sr, st), noisy(b, rng, sr, st)
    return ta, a, tb_true - offset, b


@pytest.mark.parametrize("seed, offset", [(0, 0.1234), (1, -0.37), (2, 0.0), (3, 0.4567)])
def test_known_offset_noise_free(seed: int, offset: float) -> None:
    ta, a, tb, b = streams(seed, offset)
    al = dk.estimate.align_streams(ta, a, tb, b)
    assert abs(al.offset - offset) < 1e-3
    assert al.correlation > 0.99


@pytest.mark.parametrize("seed", [4, 5, 6])
def test_known_offset_with_noise(seed: int) -> None:
    offset = 0.2 - 0.1 * seed
    ta, a, tb, b = streams(seed, offset, np.radians(0.1), 0.5e-3)
    al = dk.estimate.align_streams(ta, a, tb, b)
    assert abs(al.offset - offset) < 3e-3
    assert al.offset_std < 3e-3


def test_swapping_the_streams_negates_the_offset() -> None:
    ta, a, tb, b = streams(7, 0.25)
    ab = dk.estimate.align_streams(ta, a, tb, b)
    ba = dk.estimate.align_streams(tb, b, ta, a)
    assert abs(ab.offset + ba.offset) < 1e-3


def test_common_times_and_interpolation() -> None:
    ta, a, tb, b = streams(8, 0.15)
    al = dk.estimate.align_streams(ta, a, tb, b)
    assert al.times.ndim == 1 and al.a.shape == al.b.shape == al.times.shape
    # default common times: the slower stream's samples on a's clock, inside both ranges
    assert al.times.min() >= max(ta[0], tb[0] + al.offset) - 1e-12
    assert al.times.max() <= min(ta[-1], tb[-1] + al.offset) + 1e-12
    k = np.searchsorted(tb + al.offset, al.times[10])
    assert al.b[10].allclose(b[k], atol=1e-9)  # b is taken at its own samples
    # a is ScLERP between its neighbouring samples
    j = np.searchsorted(ta, al.times[10]) - 1
    s = (al.times[10] - ta[j]) / (ta[j + 1] - ta[j])
    assert al.a[10].allclose(dk.kinematics.sclerp(a[j], a[j + 1], s), atol=1e-12)
    # explicit times
    t = np.linspace(5.0, 30.0, 11)
    ex = dk.estimate.align_streams(ta, a, tb, b, times=t)
    np.testing.assert_allclose(ex.times, t)
    assert ex.offset == pytest.approx(al.offset)


def test_the_aligned_streams_calibrate() -> None:
    """Camera on the gripper, streams on two clocks: align, then calibrate at common times."""
    rng = np.random.default_rng(9)
    X, Z = dk.Displacement.random(rng), dk.Displacement.random(rng)
    ta = np.arange(0.0, 40.0, 0.02)
    tb_true = np.arange(0.2, 39.0, 1 / 30)
    G = motion(ta, 9)
    C = X.inv() @ motion(tb_true, 9).inv() @ Z       # target2cam at the camera's samples
    al = dk.estimate.align_streams(ta, G, tb_true - 0.3, C.inv())  # the camera logs cam2target
    assert abs(al.offset - 0.3) < 1e-3
    res = dk.calibrate_hand_eye(al.a[::10], al.b[::10].inv())
    assert np.abs((res.X @ X.inv()).as_exp_coords()).max() < 1e-4


def test_repeated_stamps_are_dropped() -> None:
    ta, a, tb, b = streams(10, 0.1)
    ta2 = np.repeat(ta, 2)
    a2 = a[np.repeat(np.arange(len(ta)), 2)]
    al = dk.estimate.align_streams(ta2, a2, tb, b)
    assert al.dropped == (len(ta), 0)
    assert abs(al.offset - 0.1) < 1e-3


def test_gaps_are_not_interpolated() -> None:
    ta, a, tb, b = streams(11, 0.05)
    keep = (tb < 15.0) | (tb > 18.0)  # the camera lost the target for 3 s
    al = dk.estimate.align_streams(ta, a, tb[keep], b[keep])
    assert abs(al.offset - 0.05) < 2e-3
    gap = (al.times > 15.0 + al.offset + 0.05) & (al.times < 18.0 + al.offset - 0.05)
    assert not gap.any()


def test_bad_streams() -> None:
    ta, a, tb, b = streams(12, 0.0)
    with pytest.raises(ValueError, match="decrease"):
        dk.estimate.align_streams(ta[::-1], a, tb, b)
    with pytest.raises(ValueError, match="one time per pose"):
        dk.estimate.align_streams(ta[:-1], a, tb, b)
    with pytest.raises(ValueError, match="at least 4"):
        dk.estimate.align_streams(ta[:3], a[:3], tb, b)
    still = dk.Displacement.identity(len(tb))
    with pytest.raises(ValueError, match="does not rotate"):
        dk.estimate.align_streams(ta, a, tb, still)
    with pytest.raises(ValueError, match="NaN"):
        bad = b.as_matrix()
        bad[5, 0, 3] = np.nan
        dk.estimate.align_streams(ta, a, tb, bad)
    with pytest.raises(ValueError, match="overlap"):
        dk.estimate.align_streams(ta, a, tb + 1000.0, b, max_offset=1.0)
    with pytest.raises(ValueError, match="window"):
        dk.estimate.align_streams(ta, a, tb, b, window=0.0)


def _load(path: Path) -> tuple[np.ndarray, dk.Displacement]:
    rows = np.loadtxt(path, delimiter=",")
    return rows[:, 0], dk.Displacement.from_quaternion_translation(rows[:, 4:8], rows[:, 1:4],
                                                                  scalar_first=False)


@pytest.fixture(scope="module")
def real_pair():
    if not (REAL_ROBOT.exists() and REAL_CAMERA.exists()):
        pytest.skip(f"real hand-eye streams not found in {DATA}")
    ta, H = _load(REAL_ROBOT)   # hand in base, B←H, 50 Hz
    tb, E = _load(REAL_CAMERA)  # camera in the target (world) frame, W←E, ~30 Hz
    return ta, H, tb, E, dk.estimate.align_streams(ta, H, tb, E)


def test_real_pair_offset(real_pair) -> None:
    *_, al = real_pair
    assert -0.03 < al.offset < -0.005
    assert al.correlation > 0.9 and al.offset_std < 0.01
    assert len(al.times) > 1500


def test_real_pair_halves_agree_within_the_bounds(real_pair) -> None:
    """Interleaved halves of the stations agree with all of them within the 95 % bounds."""
    *_, al = real_pair
    robot, camera = al.a, al.b.inv()  # our camera argument is target2cam = (W←E)⁻¹
    with warnings.catch_warnings():
        warnings.simplefilter("error", dk.errors.DegenerateMotionWarning)
        res = dk.calibrate_hand_eye(robot, camera)
    rot, trans = res.bounds()
    for sl in (slice(0, None, 2), slice(1, None, 2)):
        half = dk.calibrate_hand_eye(robot[sl], camera[sl])
        xi = np.asarray((half.X @ res.X.inv()).as_exp_coords())
        dt = np.abs(np.asarray(half.X.translation) - np.asarray(res.X.translation))
        assert np.all(np.abs(xi[:3]) <= rot) and np.all(dt <= trans)
    # consecutive samples are not independent stations: the bounds know it
    assert res.correlation_lag > 0 and res.effective_stations < 0.5 * res.n_stations
    assert res.covariance_method == "block-dispersion"
    # the loops close to a few mm and a fraction of a degree
    assert np.sqrt(np.mean(res.translation_residuals ** 2)) < 0.006
    assert np.degrees(np.sqrt(np.mean(res.rotation_residuals ** 2))) < 1.0


def test_real_pair_time_halves_agree_within_their_own_bounds(real_pair) -> None:
    """The first and the second half of the recording (and the even and odd stations), each
    calibrated alone, agree with all the stations within the half's own 95 % bounds: the
    camera errors are correlated over time and depend on the viewing geometry, and the
    block-dispersion covariance accounts for it (the white-noise and autocorrelation ones
    put the second half 0.33° and 5 mm outside)."""
    *_, al = real_pair
    robot, camera = al.a, al.b.inv()
    res = dk.calibrate_hand_eye(robot, camera)
    n = res.n_stations
    for sl in (slice(0, n // 2), slice(n // 2, None), slice(0, None, 2), slice(1, None, 2)):
        half = dk.calibrate_hand_eye(robot[sl], camera[sl])
        assert half.covariance_method == "block-dispersion"
        rot, trans = half.bounds()
        xi = np.asarray((half.X @ res.X.inv()).as_exp_coords())
        dt = np.abs(np.asarray(half.X.translation) - np.asarray(res.X.translation))
        assert np.all(np.abs(xi[:3]) <= rot) and np.all(dt <= trans)
        assert float(xi @ np.linalg.solve(half.X_covariance, xi)) < CHI2_6_95
    # the second half really is off by more than its white-noise precision
    second = dk.calibrate_hand_eye(robot[n // 2:], camera[n // 2:])
    xi = np.asarray((second.X @ res.X.inv()).as_exp_coords())
    assert np.degrees(np.abs(xi[0])) > 0.2
    # and the bounds stay useful: well under a degree and a centimetre
    rot, trans = res.bounds()
    assert np.all(np.degrees(rot) < 1.0) and np.all(trans < 0.01)


# ------------------------------------------------------------ max_offset is a bound
@pytest.mark.parametrize("max_offset", [0.1, 0.3, 0.39])
def test_an_offset_beyond_max_offset_is_an_error_not_a_number(max_offset: float) -> None:
    """The true offset (0.4 s) lies outside ±max_offset: the best offset inside sits at the
    bound, which is refused, never returned (it came back as 0.31 ± 0.015 s, 0.4 and 0.11)."""
    ta, a, tb, b = streams(13, 0.4)
    with pytest.raises(ValueError, match=r"at the bound.*probably outside.*larger max_offset"):
        dk.estimate.align_streams(ta, a, tb, b, max_offset=max_offset)


@pytest.mark.parametrize("max_offset", [0.405, 0.5, 2.0])
def test_the_offset_and_its_refinement_stay_within_max_offset(max_offset: float) -> None:
    ta, a, tb, b = streams(13, 0.4)
    al = dk.estimate.align_streams(ta, a, tb, b, max_offset=max_offset)
    assert abs(al.offset) <= max_offset
    assert abs(al.offset - 0.4) < 1e-3


def test_a_tiny_max_offset_searches_between_the_lags() -> None:
    """A bound below the lag step still searches (continuously) inside it."""
    ta, a, tb, b = streams(14, 0.0005)
    al = dk.estimate.align_streams(ta, a, tb, b, max_offset=0.002)
    assert abs(al.offset - 0.0005) < 2e-4 and abs(al.offset) <= 0.002
    ta, a, tb, b = streams(14, -0.0177)  # the real pair's offset, bound 1 ms
    with pytest.raises(ValueError, match="at the bound"):
        dk.estimate.align_streams(ta, a, tb, b, max_offset=0.001)


def test_max_offset_zero_means_the_clocks_agree() -> None:
    ta, a, tb, b = streams(15, 0.0)
    al = dk.estimate.align_streams(ta, a, tb, b, max_offset=0)
    assert al.offset == 0.0 and al.offset_std == 0.0
    assert al.correlation > 0.99
    np.testing.assert_array_equal(al.times, tb[(tb >= ta[0]) & (tb <= ta[-1])])
    # nothing is searched: streams that are too short for the speed window still pair up
    al = dk.estimate.align_streams(ta[:8], a[:8], ta[:8], a[:8], max_offset=0.0)
    assert al.offset == 0.0 and np.isnan(al.correlation) and al.times.size == 8


@pytest.mark.parametrize("kw, needle", [
    ({"max_offset": np.nan}, "max_offset must be a number >= 0 (seconds), got nan"),
    ({"max_offset": -1.0}, "max_offset must be a number >= 0 (seconds), got -1"),
    ({"max_offset": "soon"}, "max_offset must be a number of seconds, got 'soon'"),
    ({"max_gap": -1.0}, "max_gap must be a number > 0 (seconds), got -1"),
    ({"max_gap": 0.0}, "max_gap must be a number > 0"),
    ({"window": np.nan}, "window must be a finite number > 0 (seconds), got nan"),
    ({"window": np.inf}, "window must be a finite number > 0"),
])
def test_bad_parameters_are_named(kw: dict, needle: str) -> None:
    ta, a, tb, b = streams(16, 0.1)
    with pytest.raises(ValueError, match=re.escape(needle)):
        dk.estimate.align_streams(ta, a, tb, b, **kw)


def test_constant_times_do_not_increase() -> None:
    ta, a, tb, b = streams(17, 0.1)
    with pytest.raises(ValueError, match=r"stream b times do not increase: all \d+ samples are "
                       r"stamped 5"):
        dk.estimate.align_streams(ta, a, np.full(len(tb), 5.0), b)
    t3 = np.repeat([1.0, 2.0, 3.0], [10, 10, len(tb) - 20])
    with pytest.raises(ValueError, match="at least 4 distinct time stamps, got 3"):
        dk.estimate.align_streams(ta, a, t3, b)
