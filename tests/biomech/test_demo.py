"""Tests of dualkin.demo: the simulated elbow trial and its ground truth."""

from __future__ import annotations

import numpy as np
import pytest

import dualkin as dk
from dualkin.demo import ARM_LABELS, FOREARM_LABELS, JointDemo, simulate_joint
from dualkin.io import MarkerData
from dualkin.kinematics.displacement import Displacement


def kabsch(local: np.ndarray, pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares rotations Q (T, 3, 3) and translations r (T, 3) with pts ≈ Q local + r.

    A plain per-frame SVD (with the determinant fix), independent of the library;
    frames with a missing marker use the markers present.
    """
    T = pts.shape[0]
    Q = np.empty((T, 3, 3))
    r = np.empty((T, 3))
    for t in range(T):
        ok = np.isfinite(pts[t]).all(axis=1)
        a, b = local[ok], pts[t, ok]
        ca, cb = a.mean(axis=0), b.mean(axis=0)
        U, _, Vt = np.linalg.svd((a - ca).T @ (b - cb))
        D = np.diag([1.0, 1.0, np.sign(np.linalg.det(Vt.T @ U.T))])
        Q[t] = Vt.T @ D @ U.T
        r[t] = cb - Q[t] @ ca
    return Q, r


@pytest.fixture(scope="module")
def clean() -> JointDemo:
    return simulate_joint(noise_mm=0.0, gap=None)


@pytest.fixture(scope="module")
def noisy() -> JointDemo:
    return simulate_joint()


def test_shapes_units_labels(noisy: JointDemo) -> None:
    md = noisy.markers
    assert isinstance(md, MarkerData)
    assert md.points.shape == (600, 8, 3)
    assert md.labels == ARM_LABELS + FOREARM_LABELS
    assert md.units == "mm" and md.rate == 100.0
    assert noisy.times.shape == (600,) and noisy.times[-1] == pytest.approx(5.99)
    for poses in (noisy.relative_poses, noisy.arm_poses, noisy.forearm_poses):
        assert isinstance(poses, Displacement) and poses.shape == (600,)
    assert noisy.angles.shape == (600,)
    assert noisy.arm_local.shape == noisy.forearm_local.shape == (4, 3)
    assert noisy.axis_direction.shape == noisy.axis_point.shape == (3,)
    assert np.linalg.norm(noisy.axis_direction) == pytest.approx(1.0)
    assert noisy.noise_mm == 0.5 and noisy.seed == 0
    # flexion from 10° to 120°, starting and ending at 10°, two cycles
    assert np.degrees(noisy.angles.min()) == pytest.approx(10.0)
    assert np.degrees(noisy.angles.max()) == pytest.approx(120.0, abs=0.01)
    assert noisy.angles_deg[0] == pytest.approx(10.0)
    assert noisy.angles_deg[-1] == pytest.approx(10.0)
    peaks = np.flatnonzero(np.diff(np.sign(np.diff(noisy.angles))) < 0)
    assert len(peaks) == 2
    with pytest.raises(ValueError):
        noisy.angles[0] = 1.0  # read-only


def test_custom_sizes() -> None:
    d = simulate_joint(n_frames=50, rate=250.0, cycles=1.0, range_deg=(0.0, 90.0), pitch=0.0)
    assert d.markers.points.shape == (50, 8, 3) and d.markers.rate == 250.0
    assert d.angles[0] == 0.0 and np.degrees(d.angles.max()) == pytest.approx(90.0, abs=0.5)
    assert np.all(d.slides == 0.0)
    with pytest.warns(dk.errors.DualkinDeprecationWarning, match="JointDemo.slides") as rec:
        assert np.all(d.translations == 0.0)
    assert rec[0].filename == __file__  # the user's line (seen under the default filters)


def test_deterministic_with_seed() -> None:
    a, b = simulate_joint(seed=3), simulate_joint(seed=3)
    np.testing.assert_array_equal(a.markers.points, b.markers.points)
    c = simulate_joint(seed=4)
    assert not np.allclose(a.markers.points, c.markers.points, equal_nan=True)
    # the motion does not depend on the seed
    np.testing.assert_array_equal(a.relative_poses.as_matrix(), c.relative_poses.as_matrix())
    np.testing.assert_array_equal(
        simulate_joint(seed=1, noise_mm=0).markers.points,
        simulate_joint(seed=2, noise_mm=0).markers.points,
    )


def test_default_gap_is_nan_exactly_there(noisy: JointDemo) -> None:
    assert noisy.gap == (290, 310, "ForearmR2")
    missing = np.isnan(noisy.markers.points)
    expected = np.zeros((600, 8), dtype=bool)
    expected[290:310, noisy.markers.labels.index("ForearmR2")] = True
    np.testing.assert_array_equal(missing.any(axis=2), expected)
    np.testing.assert_array_equal(missing.all(axis=2), expected)
    assert noisy.markers.gap_counts().tolist() == [0, 0, 0, 0, 0, 20, 0, 0]


def test_custom_gap_and_no_gap() -> None:
    d = simulate_joint(n_frames=100, gap=(5, 17, "ArmR3"))
    miss = np.isnan(d.markers.points).any(axis=2)
    assert d.gap == (5, 17, "ArmR3")
    assert np.flatnonzero(miss[:, 2]).tolist() == list(range(5, 17))
    assert miss.sum() == 12
    assert not np.isnan(simulate_joint(gap=None).markers.points).any()
    assert simulate_joint(n_frames=100).gap == (40, 60, "ForearmR2")


@pytest.mark.parametrize(
    "kwargs",
    [
        {"gap": (590, 610, "ForearmR2")},
        {"gap": (10, 10, "ForearmR2")},
        {"gap": (0, 5, "Head")},
        {"gap": "middle"},
        {"n_frames": 1},
        {"rate": 0.0},
        {"range_deg": (120.0, 10.0)},
        {"range_deg": (0.0, 180.0)},
        {"cycles": 0.0},
        {"noise_mm": -1.0},
        {"axis_direction": (0.0, 0.0, 0.0)},
        {"axis_point": (1.0, 2.0)},
    ],
)
def test_bad_arguments(kwargs: dict) -> None:
    with pytest.raises(ValueError):
        simulate_joint(**kwargs)


def test_noise_level(noisy: JointDemo) -> None:
    pts = noisy.markers.points
    sigma = noisy.noise_mm
    # against the noiseless run with the same motion: exactly the added noise
    diff = pts - simulate_joint(noise_mm=0.0).markers.points
    rms = np.sqrt(np.nanmean(diff**2))
    assert rms == pytest.approx(sigma, rel=0.03)
    assert abs(np.nanmean(diff)) < 0.01
    # Kabsch residuals: 3n − 6 of the 3n coordinates of a frame are left, RMS σ √(1/2) for n = 4
    for local, cols in ((noisy.arm_local, slice(0, 4)), (noisy.forearm_local, slice(4, 8))):
        sub = pts[:, cols]
        full = np.isfinite(sub).all(axis=(1, 2))  # frames with all 4 markers
        Q, r = kabsch(local, sub[full])
        fit = np.einsum("tij,nj->tni", Q, local) + r[:, None]
        res = np.sqrt(np.mean((sub[full] - fit) ** 2))
        assert res == pytest.approx(sigma * np.sqrt(0.5), rel=0.06)


def test_markers_follow_the_true_poses(clean: JointDemo) -> None:
    pts = clean.markers.points
    np.testing.assert_allclose(pts[:, :4], clean.arm_poses[:, None].apply(clean.arm_local),
                               atol=1e-9)
    np.testing.assert_allclose(pts[:, 4:], clean.forearm_poses[:, None].apply(clean.forearm_local),
                               atol=1e-9)
    # the local arm frame has its origin at the arm-marker centroid
    np.testing.assert_allclose(clean.arm_local.mean(axis=0), 0.0, atol=1e-12)
    # Kabsch on the clean markers recovers the arm poses
    Q, r = kabsch(clean.arm_local, pts[:, :4])
    np.testing.assert_allclose(Q, clean.arm_poses.rotation, atol=1e-9)
    np.testing.assert_allclose(r, clean.arm_poses.translation, atol=1e-8)
    # relative pose = arm⁻¹ ∘ forearm, and it maps forearm markers into the arm frame
    rel = clean.arm_poses.inv() @ clean.forearm_poses
    np.testing.assert_allclose(rel.as_matrix(), clean.relative_poses.as_matrix(), atol=1e-9)
    np.testing.assert_allclose(
        clean.arm_poses.inv()[:, None].apply(pts[:, 4:]),
        clean.relative_poses[:, None].apply(clean.forearm_local), atol=1e-9,
    )


def test_relative_screw_is_the_stated_axis(clean: JointDemo) -> None:
    s = clean.relative_poses.screw()
    np.testing.assert_allclose(s.direction, np.broadcast_to(clean.axis_direction, (600, 3)),
                               atol=1e-12)
    np.testing.assert_allclose(s.point, np.broadcast_to(clean.axis_point, (600, 3)), atol=1e-9)
    np.testing.assert_allclose(s.angle, clean.angles, atol=1e-12)
    np.testing.assert_allclose(s.slide, clean.pitch * clean.angles, atol=1e-9)
    np.testing.assert_allclose(s.pitch, clean.pitch, atol=1e-9)
    assert clean.pitch == 1.5
    # the point is the one closest to the arm-frame origin
    assert abs(np.dot(clean.axis_point, clean.axis_direction)) < 1e-12
    # and the default line passes near the elbow point given in the docs
    assert s[0].distance_to([6.0, -150.0, -40.0]) < 1e-9
    # the `screw` property rebuilds the same displacements
    np.testing.assert_allclose(Displacement.from_screw(clean.screw).as_matrix(),
                               clean.relative_poses.as_matrix(), atol=1e-9)


def test_finite_axis_between_any_two_frames(clean: JointDemo) -> None:
    i, j = 37, 123  # flexing between them
    s = (clean.relative_poses[j] @ clean.relative_poses[i].inv()).screw()
    assert float(s.angle) == pytest.approx(clean.angles[j] - clean.angles[i])
    np.testing.assert_allclose(s.direction, clean.axis_direction, atol=1e-12)
    np.testing.assert_allclose(s.point, clean.axis_point, atol=1e-9)
    assert float(s.pitch) == pytest.approx(clean.pitch)


def test_user_axis_is_projected_and_normalised() -> None:
    d = simulate_joint(axis_direction=(0, 0, 2), axis_point=(10, 20, 30), pitch=0.0, noise_mm=0)
    np.testing.assert_array_equal(d.axis_direction, [0, 0, 1])
    np.testing.assert_allclose(d.axis_point, [10, 20, 0])
    s = d.relative_poses.screw()
    np.testing.assert_allclose(s.point, np.broadcast_to([10, 20, 0], (600, 3)), atol=1e-9)
    np.testing.assert_allclose(s.slide, 0.0, atol=1e-9)


def test_the_arm_really_moves(clean: JointDemo) -> None:
    motion = clean.arm_poses[0].inv() @ clean.arm_poses
    angle, _ = motion.magnitude()
    assert np.degrees(angle.max()) > 15.0
    centroid = clean.markers.points[:, :4].mean(axis=1)
    assert np.ptp(centroid, axis=0).max() > 30.0
    # so the lab-frame motion of the forearm is not the joint motion
    lab = (clean.forearm_poses @ clean.forearm_poses[0].inv()).screw()
    assert np.degrees(np.arccos(np.clip(np.abs(lab.direction[1:] @ clean.axis_in_lab(0)[0]),
                                        -1, 1))).max() > 5.0
    # the hinge in the lab moves with the arm
    u, p = clean.axis_in_lab()
    assert u.shape == p.shape == (600, 3)
    np.testing.assert_allclose(u[0], clean.axis_in_lab(0)[0])
    assert np.ptp(p, axis=0).max() > 30.0
    np.testing.assert_allclose(np.linalg.norm(u, axis=1), 1.0)
