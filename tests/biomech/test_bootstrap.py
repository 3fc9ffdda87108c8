"""The parametric bootstrap of the mean helical axis (dualkin.bootstrap): white noise and
time-correlated (soft-tissue) artefact, the marker-noise check of the report, and ``--sigma``."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import dualkin as dk
from dualkin.biomech.bootstrap import _residual_model
from dualkin.biomech.error_model import noise_check, sigma_contradiction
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
    # the marker-noise-only figure is ∝ σ (first order); the headline comes from the fit
    # residuals, which a given σ does not change
    assert 5 < large.marker_direction_rms / small.marker_direction_rms < 20
    assert large.direction_rms == pytest.approx(small.direction_rms, rel=1e-9)
    demo0, seg0, ref0 = _clusters(3, noise=0.0)
    exact = dk.biomech.mean_axis_uncertainty(seg0, ref0, n_boot=4, min_angle=np.radians(10))
    assert exact.direction_rms < 1e-9 and exact.marker_direction_rms < 1e-9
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
    assert u.noise == "residual" and u.marker_n == 5
    assert u.marker_direction_95 == pytest.approx(1.959964 * u.marker_direction_rms)
    assert u.marker_position_95 == pytest.approx(1.959964 * u.marker_position_rms)
    # white noise of 0.5 mm: the residual model's σ is the marker noise's
    assert u.residual_sigma[0] == pytest.approx(u.sigma[0], rel=0.15)
    assert u.residual_sigma[1] == pytest.approx(u.sigma[1], rel=0.15)


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"n_boot": 1}, "n_boot"),
    ({"kind": "xyz"}, "kind"),
    ({"sigma": -1.0}, "sigma"),
    ({"sigma": float("nan")}, "sigma"),
    ({"min_angle": np.radians(179)}, "no valid axis"),
    ({"noise": "white"}, "noise must be"),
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
    markers = (seg.points, ref.points)
    calls = []
    real = segments.fit_displacement

    def counting(p0, p1, **k):
        calls.append(np.shape(p1))
        return real(p0, p1, **k)

    segments.fit_displacement = counting
    try:
        by_poses = dk.biomech.mean_axis_uncertainty(rel, times=seg.times, markers=markers, **kw)
    finally:
        segments.fit_displacement = real
    assert by_poses.direction_rms == by_markers.direction_rms
    assert by_poses.position_rms == by_markers.position_rms
    np.testing.assert_array_equal(by_poses.directions, by_markers.directions)
    assert by_poses.marker_direction_rms == by_markers.marker_direction_rms
    assert by_poses.sigma == rel.sigma
    # two clusters × 3 replicates × 2 noise models; no refit of the data or of its noise-free
    # copy, no frame-to-frame noise fits (T − 1 frames)
    assert len(calls) == 2 * 3 * 2
    assert all(c[0] == 120 for c in calls)


def test_relative_poses_route_keeps_gaps_and_checks_its_arguments():
    _, seg, ref = _clusters(4, n_frames=100)
    pts = np.array(seg.points)
    pts[40:45, 1] = np.nan
    rel = dk.segment_poses(pts, ref)
    assert rel.segment_present is not None and not rel.segment_present[42, 1]
    u = dk.biomech.mean_axis_uncertainty(rel, n_boot=2, min_angle=np.radians(10),
                                 markers=(pts, ref.points))
    assert u.n == 2 and np.isfinite(u.residual_sigma).all()
    with pytest.raises(ValueError, match="reference"):
        dk.biomech.mean_axis_uncertainty(rel, ref, n_boot=2)
    # the residual model needs the markers; the marker-noise-only figure does not
    with pytest.raises(ValueError, match="markers="):
        dk.biomech.mean_axis_uncertainty(rel, n_boot=2)
    only = dk.biomech.mean_axis_uncertainty(rel, n_boot=2, noise="marker", min_angle=np.radians(10))
    assert only.noise == "marker" and only.direction_rms == only.marker_direction_rms
    assert np.isnan(only.residual_sigma).all()
    with pytest.raises(ValueError, match="do not fit"):
        dk.biomech.mean_axis_uncertainty(rel, n_boot=2, markers=(pts[:50], ref.points))
    with pytest.raises(ValueError, match="already given"):
        dk.biomech.mean_axis_uncertainty(seg, ref, n_boot=2, markers=(pts, ref.points))
    old = dk.RelativePoses(**{**{f: getattr(rel, f) for f in rel.__dataclass_fields__},
                              "segment_present": None})
    with pytest.raises(ValueError, match="present"):
        dk.biomech.mean_axis_uncertainty(old, n_boot=2)


def test_marker_noise_model_is_the_first_release_bootstrap():
    """noise="marker": the headline is the marker-noise-only figure, and the marker figures of
    the default model are the same replicates (same seed, same numbers)."""
    _, seg, ref = _clusters(6, n_frames=150)
    kw = dict(n_boot=4, seed=3, min_angle=np.radians(10))
    old = dk.biomech.mean_axis_uncertainty(seg, ref, noise="marker", **kw)
    new = dk.biomech.mean_axis_uncertainty(seg, ref, **kw)
    assert old.direction_rms == old.marker_direction_rms == new.marker_direction_rms
    assert old.position_rms == new.marker_position_rms


# ------------------------------------------- soft-tissue artefact: time-correlated errors
RATE = 50.0
N_FRAMES = 150  # 3 s: the artefact's time constants (0.3–1 s) are 15–50 frames


def _smooth(rng: np.random.Generator, shape: tuple[int, ...], tau: float) -> np.ndarray:
    """Gaussian-smoothed white noise along axis 0 (kernel σ = ``tau`` frames), unit RMS per
    series (an FFT filter: vectorised over the other axes)."""
    w = rng.standard_normal(shape)
    f = np.fft.rfftfreq(shape[0])
    h = np.exp(-0.5 * (2 * np.pi * f * tau) ** 2).reshape((-1,) + (1,) * (len(shape) - 1))
    x = np.fft.irfft(np.fft.rfft(w, axis=0) * h, n=shape[0], axis=0)
    return x / x.std(axis=0, keepdims=True)


_TRUTH = simulate_joint(n_frames=N_FRAMES, rate=RATE, noise_mm=0.0, gap=None, cycles=1.5)


def _artefact_trial(seed: int, artefact: bool = True, noise: float = 0.3):
    """A hinge trial (the demo's elbow, 3 s at 50 Hz): white noise of ``noise`` mm plus, with
    ``artefact``, a smooth displacement of every marker relative to its segment — 2–4 mm,
    time constant 0.3–1 s, drawn per trial, independent of the joint angle."""
    rng = np.random.default_rng(seed)
    pts = np.array(_TRUTH.markers.points)
    pts += noise * rng.standard_normal(pts.shape)
    if artefact:
        tau = rng.uniform(0.3, 1.0) * RATE
        amp = rng.uniform(2.0, 4.0) / np.sqrt(3.0)  # 2–4 mm RMS displacement (3-D)
        a = amp * _smooth(rng, pts.shape, tau)
        for sl, poses in ((slice(0, 4), _TRUTH.arm_poses), (slice(4, 8), _TRUTH.forearm_poses)):
            pts[:, sl] += np.einsum("tij,tnj->tni", poses.rotation, a[:, sl])
    return pts[:, 4:], pts[:, :4]


def _truth_errors(mean) -> tuple[float, float]:
    td, tp = _TRUTH.axis_in_lab(0)
    return float(mean.angle_to(td)), float(mean.distance_to(tp))


def _coverage(n: int, artefact: bool, n_boot: int = 10):
    hits = np.zeros((n, 4), dtype=bool)  # headline dir, pos; marker-only dir, pos
    ratio, warned = [], 0
    for k in range(n):
        seg, ref = _artefact_trial(k, artefact)
        u = dk.biomech.mean_axis_uncertainty(seg, ref, n_boot=n_boot, seed=1000 + k,
                                     min_angle=np.radians(10))
        ang, dist = _truth_errors(u.mean)
        hits[k] = (ang <= u.direction_95, dist <= u.position_95,
                   ang <= u.marker_direction_95, dist <= u.marker_position_95)
        ratio.append((u.direction_95 / u.marker_direction_95,
                      u.position_95 / u.marker_position_95))
        rel = dk.segment_poses(seg, ref)
        axes = dk.finite_helical_axes(rel, min_angle=np.radians(10))
        warned += noise_check(rel, axes, axes.mean(dk.biomech.inverse_variance_weights(axes))
                              ).message is not None
    return hits.mean(axis=0), np.median(ratio, axis=0), warned


def test_headline_bound_covers_the_truth_under_soft_tissue_artefact():
    """100 hinge trials with 2–4 mm of smooth artefact (0.3–1 s) over 0.3 mm of noise: the 95 %
    bounds from the fit residuals cover the true axis 90–98 % of the time; the
    marker-noise-only bounds (the first release's) do not, and every trial is warned about."""
    cov, ratio, warned = _coverage(100, artefact=True)
    assert 0.90 <= cov[0] <= 0.98 and 0.90 <= cov[1] <= 0.98, cov
    assert cov[2] < 0.5 and cov[3] < 0.5, cov  # marker noise alone: far too tight
    assert ratio[0] > 3 and ratio[1] > 3, ratio
    assert warned >= 95, warned  # the mildest artefacts (2 mm, 1 s) can stay below 3x


def test_clean_trial_bound_is_not_inflated():
    """White noise only: the headline bound is within 1.2× of the marker-noise one (the first
    release's), still covers the truth, and no trial is warned about."""
    cov, ratio, warned = _coverage(25, artefact=False)
    assert 0.8 <= ratio[0] <= 1.2 and 0.8 <= ratio[1] <= 1.2, ratio
    assert cov[0] >= 0.85 and cov[1] >= 0.85, cov
    assert warned == 0


def test_residual_model_keeps_the_spectrum():
    """The error model drawn from a cluster's fit residuals has the artefact's size and its
    time structure (correlation at a lag of the time constant), not white noise's."""
    rng = np.random.default_rng(5)
    tau = 20.0
    seg, _ = _artefact_trial(0, artefact=False, noise=0.0)
    T = 2000
    tpl = seg[0] - seg[0].mean(axis=0)
    poses = dk.Displacement.exp(dk.DualVector(
        np.radians(60) * np.sin(np.linspace(0, 12, T))[:, None] * [0.0, 0.2, 1.0], 0.0))
    err = 1.5 * _smooth(rng, (T, 4, 3), tau)
    body = tpl + err  # the artefact moves with the segment
    x = poses[:, None].apply(body)
    rel = dk.segment_poses(x)
    model = _residual_model(x, rel.segment, rel.segment_template)
    assert model.sigma == pytest.approx(1.5, rel=0.15)
    draws = np.concatenate([np.einsum("tji,tnj->tni", model.rotation, model.draw(rng, 4))
                            for _ in range(4)], axis=1)  # back in the cluster's frame

    def corr(e: np.ndarray, lag: int) -> float:
        return float(np.mean(e[lag:] * e[:-lag]) / np.mean(e * e))

    lag = int(tau)
    target = corr(err - err.mean(axis=0), lag)  # exp(-1/4) ≈ 0.78 for a Gaussian kernel
    assert target > 0.6
    assert corr(draws, lag) == pytest.approx(target, abs=0.1)
    assert corr(draws, 1) > 0.95


def test_noise_check_and_sigma_contradiction():
    seg, ref = _artefact_trial(3)
    rel = dk.segment_poses(seg, ref)
    axes = dk.finite_helical_axes(rel, min_angle=np.radians(10))
    chk = noise_check(rel, axes, axes.mean())
    assert chk.residual_ratio > 3 and "fit residual" in chk.message
    assert "soft-tissue artefact or a joint that is not a fixed hinge" in chk.message
    assert "\n" not in chk.message
    clean = dk.segment_poses(*_artefact_trial(3, artefact=False))
    caxes = dk.finite_helical_axes(clean, min_angle=np.radians(10))
    cchk = noise_check(clean, caxes)
    assert cchk.message is None and cchk.residual_ratio < 2 and cchk.scatter_ratio < 2
    # σ in metres on a mm recording, and the reverse
    assert "0.0003 mm" in sigma_contradiction(clean, 0.0003, "mm")
    assert "frame to frame" in sigma_contradiction(clean, 0.0003, "mm")
    assert "allow at most" in sigma_contradiction(clean, 300.0, "mm")
    assert sigma_contradiction(clean, 0.3, "mm") is None
    assert sigma_contradiction(clean, 2.0, "mm") is None  # within 10x: a judgement call


# --------------------------------------------------------------------- through the CLI
def _cli(argv: list[object]) -> tuple[int, str, str]:
    import contextlib
    import io

    from dualkin.cli import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main([str(a) for a in argv])
    return code, out.getvalue(), err.getvalue()


def _write_trial(path: Path, artefact: bool) -> Path:
    from cli_helpers import _write_vicon_csv

    seg, ref = _artefact_trial(11, artefact)
    labels = [f"S:{lab}" for lab in ARM_LABELS + FOREARM_LABELS]
    _write_vicon_csv(path, labels, np.concatenate([ref, seg], axis=1), RATE)
    return path


_AXES = ["--segment", "S:ForearmR*", "--reference", "S:ArmR*", "--min-angle", "10",
         "--bootstrap", "6"]


def test_cli_report_warns_on_artefact_and_keeps_both_figures(tmp_path: Path):
    code, out, err = _cli(["axes", _write_trial(tmp_path / "sta.csv", True), *_AXES,
                           "-o", tmp_path / "sta.json"])
    assert code == 0, err
    warn = [ln for ln in out.splitlines() if ln.strip().startswith("warning:")]
    assert len(warn) == 1 and "soft-tissue artefact" in warn[0], out
    assert "x what it gives" in warn[0]
    head = next(ln for ln in out.splitlines() if ln.strip().startswith("uncertainty"))
    prec = next(ln for ln in out.splitlines() if ln.strip().startswith("marker precision"))
    assert "fit residuals" in head and "marker noise alone" in prec
    meta = json.loads((tmp_path / "sta.json").read_text())["meta"]
    u = meta["mean_axis"]["uncertainty"]
    assert u["noise_model"] == "residual"
    assert u["direction_95_deg"] > 3 * u["marker_direction_95_deg"]
    assert u["position_95"] > 3 * u["marker_position_95"]
    assert warn[0].strip() == (f"warning: {meta['noise_check']['warning']}; the uncertainty "
                               "below includes the artefact the fit residuals show")
    code, out, err = _cli(["axes", _write_trial(tmp_path / "clean.csv", False), *_AXES])
    assert code == 0 and "warning" not in out + err, out + err
    assert meta["noise_check"]["residual_ratio"] > 3


@pytest.mark.parametrize(("units", "sigma", "says"), [
    ("m", "0.5", "allow at most"),       # mm figure on a recording read in metres
    ("mm", "0.0003", "frame to frame"),  # metres figure on a millimetre recording
])
def test_cli_sigma_contradicting_the_fit_residual_is_an_error(tmp_path: Path, units, sigma,
                                                              says):
    path = _write_trial(tmp_path / "clean.csv", False)
    code, out, err = _cli(["axes", path, *_AXES, "--units", units, "--sigma", sigma])
    assert code == 2 and out == "", (code, out, err)
    assert err.count("\n") == 1 and err.startswith("dualkin: error: ")
    assert f"{float(sigma):g} {units}" in err and says in err and "units" in err
    assert "deg per axis" not in err
    code, out, err = _cli(["axes", path, *_AXES, "--units", "mm", "--sigma", "0.3"])
    assert code == 0 and "expected error" in out


def test_real_skin_markers_are_warned_about():
    """The box-lifting trial (skin-mounted upper-limb markers): the fit residual is mm while
    the frame-to-frame noise is a tenth of a mm — the report says so, and the headline
    bound is far wider than the marker precision."""
    from cli_helpers import PYOMECA_CSV

    if not PYOMECA_CSV.exists():
        pytest.skip(f"real recording {PYOMECA_CSV.name} not available (../shared/data)")
    code, out, err = _cli(["axes", PYOMECA_CSV, "--segment", "LARM*", "--reference", "ARM*",
                           "DELT", "EPIC*", "--min-angle", "10", "--bootstrap", "4"])
    assert code == 0, err
    assert "soft-tissue artefact or a joint that is not a fixed hinge" in out

