"""Helical axes of the elbow in real motion-capture recordings (../shared/data).

- ``kinematics_racing_propulsion.c3d``: right forearm cluster ForearmR1..3 relative
  to the arm cluster ArmR1..3; lateral epicondyle marker LateralEpicondyleR.  Clean
  data (no gaps in these clusters).
- ``kinematics_basket_sprint.c3d``: left forearm cluster ``ForearmL:Marker1..4``
  relative to ``ArmL:Marker1..4``; ``BodyL:LateralEpicondyleL``.  Many gaps.

The forearm moves relative to the arm by flexion–extension and pronation–
supination, so the helical axes mix both; the checks are for physical
plausibility (axis near the lateral epicondyle, across the forearm, angles in
the elbow's range), for the reporting of gaps, and for stability when the
recording is cut.  Axes are compared in one arm-fixed frame: a cut recording
has another reference frame, whose coordinates are mapped back by the arm
cluster's pose.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import dualkin as dk

DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data"
RACING = DATA / "kinematics_racing_propulsion.c3d"
BASKET = DATA / "kinematics_basket_sprint.c3d"


def _load(path: Path):
    if not path.exists():
        pytest.skip(f"real data file {path} is not available (expected in ../shared/data)")
    from dualkin.io import read_markers

    return read_markers(path, units="m")


class Elbow:
    """The clusters of one recording, their relative poses and the epicondyle."""

    def __init__(self, path: Path, forearm: str, arm: str, epicondyle: str) -> None:
        md = _load(path)
        self.md = md
        self.forearm = md.select(forearm)
        self.arm = md.select(arm)
        self.rel = dk.segment_poses(self.forearm, self.arm)
        epi = md.select(epicondyle).points[:, 0]
        assert self.rel.reference is not None
        # the epicondyle in the arm frame (coordinates of the lab at the reference frame)
        self.epi_track = self.rel.reference.displacement.inv().apply(epi)
        self.epi = np.nanmedian(self.epi_track, axis=0)
        centroid = self.rel.segment_template.mean(axis=0)
        self.forearm_long = (centroid - self.epi) / np.linalg.norm(centroid - self.epi)
        self.step_frames = round(0.5 * md.rate)  # steps within 0.5 s

    def fha(self, **kw) -> dk.HelicalAxes:
        return dk.finite_helical_axes(self.rel, mode="step", min_angle=np.radians(20),
                                      max_step=self.step_frames, **kw)

    def cut_direction(self, start: int, kind: str = "fha") -> np.ndarray:
        """Mean axis direction of the recording cut at ``start``, in the full recording's frame."""
        fa, arm = self.forearm.frames(start), self.arm.frames(start)
        if kind == "fha":
            axes = dk.finite_helical_axes(fa, arm, mode="step", min_angle=np.radians(20),
                                          max_step=self.step_frames)
        else:
            axes = dk.instantaneous_helical_axes(fa, arm, smoothing=6.0)
        k0 = start + axes.reference_frame
        Q = self.rel.reference.displacement.rotation[k0]  # arm: full k0 -> cut k0
        return Q.T @ axes.mean().direction


def _angle_deg(u, v) -> float:
    return float(np.degrees(np.arctan2(np.linalg.norm(np.cross(u, v)), abs(float(u @ v)))))


@pytest.fixture(scope="module")
def racing() -> Elbow:
    return Elbow(RACING, "ForearmR*", "ArmR*", "LateralEpicondyleR")


@pytest.fixture(scope="module")
def basket() -> Elbow:
    return Elbow(BASKET, "ForearmL:*", "ArmL:*", "LateralEpicondyleL")


# --------------------------------------------------------------- racing
def test_racing_clusters_and_poses(racing):
    assert racing.forearm.labels == ("ForearmR1", "ForearmR2", "ForearmR3")
    assert racing.arm.labels == ("ArmR1", "ArmR2", "ArmR3")
    rel = racing.rel
    assert rel.reference_frame == 0 and rel.valid.all() and not rel.gap.any()
    # rigid clusters: sub-millimetre noise; the epicondyle stays put in the arm frame
    assert 0 < rel.sigma[0] < 2e-3 and 0 < rel.sigma[1] < 2e-3
    assert np.nanmax(np.linalg.norm(racing.epi_track - racing.epi, axis=1)) < 0.03


def test_racing_angles_in_elbow_range(racing):
    ref = dk.finite_helical_axes(racing.rel)  # every frame relative to frame 0
    ang = np.degrees(ref.angle)
    assert np.nanmax(ang) < 150.0  # the elbow's range of motion
    assert np.ptp(ang[ref.valid]) > 20.0  # and it does move
    fha = racing.fha()
    steps = np.degrees(fha.angle[fha.valid])
    assert fha.valid.sum() > 500 and steps.max() < 90.0


def test_racing_mean_axis_plausible(racing):
    fha = racing.fha()
    m = fha.mean(at=racing.epi)
    assert float(m.distance_to(racing.epi)) < 0.03  # within 3 cm of the lateral epicondyle
    assert _angle_deg(m.direction, racing.forearm_long) > 60.0  # across the forearm
    assert m.angular_spread_deg < 60.0 and m.distance_spread < 0.04
    # first-order errors of each axis are small compared with the dispersion
    assert np.degrees(np.median(fha.direction_error[fha.valid])) < 5.0
    isa = dk.instantaneous_helical_axes(racing.rel, times=racing.md.times, smoothing=6.0)
    mi = isa.mean()
    assert float(mi.distance_to(racing.epi)) < 0.03
    assert _angle_deg(mi.direction, m.direction) < 20.0
    assert np.median(isa.angular_speed[isa.valid]) < 10.0  # rad/s


@pytest.mark.parametrize("start", [35, 70, 140])
def test_racing_stable_when_cut(racing, start):
    full = racing.fha().mean().direction
    assert _angle_deg(racing.cut_direction(start), full) < 3.0
    full_isa = dk.instantaneous_helical_axes(racing.rel, times=racing.md.times,
                                             smoothing=6.0).mean().direction
    assert _angle_deg(racing.cut_direction(start, "isa"), full_isa) < 3.0


# --------------------------------------------------------------- basket
def test_basket_gaps_reported_not_filled(basket):
    assert basket.forearm.n_markers == 4 and basket.arm.n_markers == 4
    rel = basket.rel
    seg = np.isfinite(basket.forearm.points).all(axis=2)
    arm = np.isfinite(basket.arm.points).all(axis=2)
    # the reference frame: frame 0 misses markers, so the first complete frame is used
    assert not (seg[0].all() and arm[0].all())
    assert rel.reference_frame == int(np.argmax(seg.all(axis=1) & arm.all(axis=1)))
    np.testing.assert_array_equal(rel.gap, ~(seg.all(axis=1) & arm.all(axis=1)))
    # a pose exactly where both clusters have >= 3 markers; NaN (not interpolated) elsewhere
    enough = (seg.sum(axis=1) >= 3) & (arm.sum(axis=1) >= 3)
    np.testing.assert_array_equal(rel.valid, enough)
    assert np.isnan(rel.poses.rotation[~rel.valid]).all()
    assert rel.gap.sum() > 1000 and (~rel.valid).sum() > 1000
    assert (rel.gap & rel.valid).sum() > 100  # fitted from 3 of 4 markers, still flagged
    fha = basket.fha()
    assert fha.gap.sum() > 1000 and (fha.gap & fha.valid).any()
    assert not fha.valid[~rel.valid].any()


def test_basket_axes_plausible(basket):
    fha = basket.fha()
    steps = np.degrees(fha.angle[fha.valid])
    assert fha.valid.sum() > 300
    assert np.median(steps) < 30.0 and np.percentile(steps, 90) < 60.0
    m = fha.mean(at=basket.epi)
    assert _angle_deg(m.direction, basket.forearm_long) > 45.0
    assert float(m.distance_to(basket.epi)) < 0.10  # noisy, gappy forearm cluster
    assert m.angular_spread_deg < 60.0
    isa = dk.instantaneous_helical_axes(basket.rel, times=basket.md.times, smoothing=6.0)
    assert np.median(isa.angular_speed[isa.valid]) < 10.0  # rad/s


@pytest.mark.parametrize("start", [600, 1300, 1500])
def test_basket_stable_when_cut(basket, start):
    full = basket.fha().mean().direction
    assert _angle_deg(basket.cut_direction(start), full) < 3.0
