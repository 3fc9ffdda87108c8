"""The parametric bootstrap of the mean helical axis (dualkin.bootstrap)."""

from __future__ import annotations

import numpy as np
import pytest

import dualkin as dk
from dualkin.demo import ARM_LABELS, FOREARM_LABELS, simulate_joint


def _clusters(seed: int, n_frames: int = 300, noise: float = 0.5):
    demo = simulate_joint(n_frames=n_frames, seed=seed, noise_mm=noise)
    m = demo.markers
    return demo, m.select(list(FOREARM_LABELS)), m.select(list(ARM_LABELS))


def _errors(demo, mean):
    td, tp = demo.axis_in_lab(0)
    ang = np.arctan2(np.linalg.norm(np.cross(mean.direction, td)), abs(float(mean.direction @ td)))
    return ang, float(mean.distance_to(tp))


def test_bound_covers_the_truth_in_about_95_percent_of_trials():
    """Over independent noise realisations, the truth lies within the 95 % bounds as often as
    a 95 % bound promises (and the RMS is the RMS of the actual errors)."""
    inside, ratios = 0, []
    n = 24
    for seed in range(n):
        demo, seg, ref = _clusters(seed)
        u = dk.biomech.mean_axis_uncertainty(seg, ref, n_boot=12, seed=100 + seed,
                                     min_angle=np.radians(10))
        ang, dist = _errors(demo, u.mean)
        inside += (ang <= u.direction_95) and (dist <= u.position_95)
        ratios.append(ang / u.direction_rms)
    assert inside >= 0.8 * n, inside
    rms_ratio = float(np.sqrt(np.mean(np.square(ratios))))
    assert 0.6 < rms_ratio < 1.5, rms_ratio  # calibrated, not merely conservative


def test_scales_with_noise_and_vanishes_without_it():
    _, seg, ref = _clusters(3)
    kw = {"n_boot": 10, "min_angle": np.radians(10)}
    small = dk.biomech.mean_axis_uncertainty(seg, ref, sigma=0.1, **kw)
    large = dk.biomech.mean_axis_uncertainty(seg, ref, sigma=1.0, **kw)
    assert 5 < large.direction_rms / small.direction_rms < 20  # first order: ∝ σ
    demo0, seg0, ref0 = _clusters(3, noise=0.0)
    exact = dk.biomech.mean_axis_uncertainty(seg0, ref0, n_boot=4, min_angle=np.radians(10))
    assert exact.direction_rms < 1e-9
    ang, dist = _errors(demo0, exact.mean)
    assert ang < 1e-9 and dist < 1e-6


def test_result_fields_and_isa():
    _, seg, ref = _clusters(5, n_frames=200)
    u = dk.biomech.mean_axis_uncertainty(seg, ref, kind="isa", n_boot=5, smoothing=6.0,
                                 min_speed=np.radians(10))
    assert isinstance(u, dk.biomech.AxisUncertainty)
    assert u.n == 5 and u.directions.shape == (5, 3) and u.points.shape == (5, 3)
    assert np.allclose(np.linalg.norm(u.directions, axis=1), 1.0)
    assert u.direction_95 == pytest.approx(1.959964 * u.direction_rms)
    assert u.direction_95_deg == pytest.approx(np.degrees(u.direction_95))
    assert u.sigma[0] > 0 and u.sigma[1] > 0


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"n_boot": 1}, "n_boot"),
    ({"kind": "xyz"}, "kind"),
    ({"sigma": -1.0}, "sigma"),
    ({"sigma": float("nan")}, "sigma"),
    ({"min_angle": np.radians(179)}, "no valid axis"),
])
def test_bad_arguments(kwargs, match):
    _, seg, ref = _clusters(1, n_frames=100)
    with pytest.raises(ValueError, match=match):
        dk.biomech.mean_axis_uncertainty(seg, ref, **kwargs)


def test_inverse_variance_weights():
    _, seg, ref = _clusters(2, n_frames=100)
    axes = dk.finite_helical_axes(seg, ref, min_angle=np.radians(10))
    w = dk.biomech.inverse_variance_weights(axes)
    assert w is not None and w.shape == (len(axes),)
    assert np.all(w[~axes.valid] == 0)
    ok = axes.valid
    assert np.allclose(w[ok], 1 / axes.direction_error[ok] ** 2)


def test_method_is_a_deprecated_alias_of_kind() -> None:
    demo = simulate_joint(seed=3)
    seg = demo.markers.select(list(FOREARM_LABELS))
    ref = demo.markers.select(list(ARM_LABELS))
    kw = {"n_boot": 2, "seed": 1, "min_angle": np.radians(10)}
    new = dk.biomech.mean_axis_uncertainty(seg, ref, kind="fha", **kw)
    with pytest.warns(DeprecationWarning, match="kind="):
        old = dk.biomech.mean_axis_uncertainty(seg, ref, method="fha", **kw)
    assert np.array_equal(new.mean.direction, old.mean.direction)
    with pytest.raises(ValueError, match="kind must be"):
        dk.biomech.mean_axis_uncertainty(seg, ref, kind="svd", **kw)


def test_relative_poses_route_equals_the_marker_route_and_fits_less():
    """mean_axis_uncertainty(segment_poses(...)) is the marker route's result, without fitting
    the data again nor re-estimating the noise in the replicates."""
    import dualkin.biomech.segments as segments

    _, seg, ref = _clusters(3, n_frames=120)
    kw = dict(n_boot=3, seed=7, min_angle=np.radians(10))
    by_markers = dk.biomech.mean_axis_uncertainty(seg, ref, times=seg.times, **kw)
    rel = dk.segment_poses(seg, ref)
    calls = []
    real = segments.fit_displacement

    def counting(p0, p1, **k):
        calls.append(np.shape(p1))
        return real(p0, p1, **k)

    segments.fit_displacement = counting
    try:
        by_poses = dk.biomech.mean_axis_uncertainty(rel, times=seg.times, **kw)
    finally:
        segments.fit_displacement = real
    assert by_poses.direction_rms == by_markers.direction_rms
    assert by_poses.position_rms == by_markers.position_rms
    np.testing.assert_array_equal(by_poses.directions, by_markers.directions)
    assert by_poses.sigma == rel.sigma
    # two clusters × 3 replicates; no refit of the data or of its noise-free copy, no
    # frame-to-frame noise fits (T − 1 frames)
    assert len(calls) == 2 * 3
    assert all(c[0] == 120 for c in calls)


def test_relative_poses_route_keeps_gaps_and_checks_its_arguments():
    _, seg, ref = _clusters(4, n_frames=100)
    pts = np.array(seg.points)
    pts[40:45, 1] = np.nan
    rel = dk.segment_poses(pts, ref)
    assert rel.segment_present is not None and not rel.segment_present[42, 1]
    u = dk.biomech.mean_axis_uncertainty(rel, n_boot=2, min_angle=np.radians(10))
    assert u.n == 2
    with pytest.raises(ValueError, match="reference"):
        dk.biomech.mean_axis_uncertainty(rel, ref, n_boot=2)
    old = dk.RelativePoses(**{**{f: getattr(rel, f) for f in rel.__dataclass_fields__},
                              "segment_present": None})
    with pytest.raises(ValueError, match="present"):
        dk.biomech.mean_axis_uncertainty(old, n_boot=2)
