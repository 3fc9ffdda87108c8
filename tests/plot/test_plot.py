"""Tests of dualkin.plot: headless figures, PNG output, lazy matplotlib import."""

from __future__ import annotations

import io
import struct
import subprocess
import sys
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest

import dualkin as dk
from dualkin.demo import JointDemo, simulate_joint
from dualkin.io import OutputExistsError


def _run(code: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=60, check=False)


def test_import_does_not_import_matplotlib() -> None:
    r = _run("import dualkin.plot, dualkin.demo, sys; assert 'matplotlib' not in sys.modules")
    assert r.returncode == 0, r.stderr


def test_missing_matplotlib_gives_a_clear_error() -> None:
    r = _run(
        "import sys; sys.modules['matplotlib'] = None\n"
        "import dualkin.plot as p\n"
        "try:\n"
        "    p.plot_axis_timeseries([0, 1], [0, 1])\n"
        "except ImportError as e:\n"
        "    print(e)\n"
    )
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "plotting needs matplotlib: pip install 'dualkin[plot]'"


@pytest.fixture(scope="module")
def mpl() -> ModuleType:
    return pytest.importorskip("matplotlib")


@pytest.fixture(scope="module")
def demo() -> JointDemo:
    return simulate_joint(n_frames=200)


def _truth_axes(demo: JointDemo, rng: np.random.Generator) -> dict[str, np.ndarray]:
    """Axes near the truth, in the arm frame, with NaN rows and an invalid stretch."""
    T = demo.markers.n_frames
    u = demo.axis_direction + 0.03 * rng.standard_normal((T, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    p = demo.axis_point + 3.0 * rng.standard_normal((T, 3))
    u[:3] = np.nan
    p[-2:] = np.nan
    p[50] = [1e5, 0, 0]  # far away: clipped out of view
    valid = np.ones(T, dtype=bool)
    valid[90:110] = False
    markers = demo.arm_poses.inv()[:, None].apply(demo.markers.points)
    return {"directions": u, "points": p, "valid": valid, "markers": markers}


def _png_size(data: bytes) -> tuple[int, int]:
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    assert data[12:16] == b"IHDR"
    w, h = struct.unpack(">II", data[16:24])
    return int(w), int(h)


def _assert_not_blank(mpl, data: bytes) -> None:
    from matplotlib.image import imread

    img = imread(io.BytesIO(data), format="png")
    assert img.ndim == 3 and img.shape[2] in (3, 4)
    rgb = img[..., :3]
    assert float(rgb.std()) > 0.05
    colours = np.unique((rgb.reshape(-1, 3) * 255).round().astype(np.uint8), axis=0)
    assert len(colours) > 50


def test_figure_png(
    mpl: ModuleType, demo: JointDemo, rng: np.random.Generator, tmp_path: Path
) -> None:
    from dualkin.plot import helical_axes_figure, save_figure

    ax = _truth_axes(demo, rng)
    fig = helical_axes_figure(
        times=demo.times, angle=demo.angles_deg, pitch=np.full(200, demo.pitch),
        slide=demo.slides, mean_direction=demo.axis_direction,
        mean_point=demo.axis_point, title="test figure", figsize=(9.0, 5.0), dpi=80,
        directions=ax["directions"], points=ax["points"], valid=ax["valid"],
        markers=ax["markers"],
    )
    out = tmp_path / "fig.png"
    save_figure(fig, out)
    data = out.read_bytes()
    assert _png_size(data) == (720, 400)
    _assert_not_blank(mpl, data)
    assert not list(tmp_path.glob(".*.tmp"))  # no temporary file left


def test_figure_translation_keyword_deprecated(mpl: ModuleType) -> None:
    from dualkin.plot import helical_axes_figure

    t = np.linspace(0.0, 1.0, 20)
    u = np.tile([0.0, 0.0, 1.0], (20, 1))
    with pytest.warns(dk.errors.DualkinDeprecationWarning, match="slide="):
        fig = helical_axes_figure(times=t, angle=t, directions=u, points=u * 0, translation=t)
    with_slide = helical_axes_figure(times=t, angle=t, directions=u, points=u * 0, slide=t)
    without = helical_axes_figure(times=t, angle=t, directions=u, points=u * 0)
    assert len(fig.axes) == len(with_slide.axes) == len(without.axes) + 1  # the slide panel
    with pytest.warns(dk.errors.DualkinDeprecationWarning), \
            pytest.raises(TypeError, match="not also translation"):
        helical_axes_figure(times=t, angle=t, directions=u, points=u * 0, slide=t,
                            translation=2 * t)


def test_no_pyplot_and_backend_untouched() -> None:
    r = _run(
        "import sys, numpy as np\n"
        "import matplotlib\n"
        "backend = matplotlib.rcParams._get_backend_or_none()"
        " if hasattr(matplotlib.rcParams, '_get_backend_or_none') else None\n"
        "from dualkin.plot import helical_axes_figure\n"
        "t = np.linspace(0, 1, 20); u = np.tile([0., 0., 1.], (20, 1))\n"
        "fig = helical_axes_figure(times=t, angle=t, directions=u, points=u * 0)\n"
        "fig.canvas.draw()\n"
        "assert 'matplotlib.pyplot' not in sys.modules\n"
        "if backend is None: assert matplotlib.rcParams._get_backend_or_none() is None\n"
    )
    if "No module named 'matplotlib'" in r.stderr:
        pytest.skip("matplotlib not installed")
    assert r.returncode == 0, r.stderr


def test_save_figure_refuses_to_overwrite(mpl: ModuleType, tmp_path: Path) -> None:
    from dualkin.plot import plot_axis_timeseries, save_figure

    axes = plot_axis_timeseries(np.arange(10) / 10, np.arange(10.0))
    out = tmp_path / "ts.png"
    out.write_bytes(b"old")
    with pytest.raises(OutputExistsError, match="exists; use --force"):
        save_figure(axes[0].figure, out)
    assert out.read_bytes() == b"old"
    save_figure(axes[0].figure, out, force=True, dpi=50)
    assert _png_size(out.read_bytes()) == (400, 150)
    with pytest.raises(TypeError, match="Figure"):
        save_figure(axes[0], tmp_path / "no.png")  # type: ignore[arg-type]
    assert not (tmp_path / "no.png").exists()


def test_save_subfigure(mpl: ModuleType, tmp_path: Path) -> None:
    from matplotlib.figure import Figure

    from dualkin.plot import plot_axis_timeseries, save_figure

    fig = Figure(figsize=(4.0, 2.0), dpi=50)
    sub = fig.add_subfigure(fig.add_gridspec(1, 2)[0, 1])
    axes = plot_axis_timeseries([0.0, 1.0], [0.0, 1.0], ax=sub.add_subplot())
    save_figure(axes[0].figure, tmp_path / "s.png")
    assert _png_size((tmp_path / "s.png").read_bytes()) == (200, 100)


def test_axes_3d_parts(
    mpl: ModuleType, demo: JointDemo, rng: np.random.Generator, tmp_path: Path
) -> None:
    from dualkin.plot import plot_axes_3d, save_figure

    a = _truth_axes(demo, rng)
    ax = plot_axes_3d(a["markers"], a["directions"], a["points"], valid=a["valid"],
                      mean_direction=demo.axis_direction, mean_point=demo.axis_point,
                      title="axes", units="m")
    assert ax.get_xlabel() == "x [m]" and ax.get_zlabel() == "z [m]"
    assert ax.get_title() == "axes"
    legend = ax.get_legend()
    assert legend is not None
    labels = [t.get_text() for t in legend.get_texts()]
    # 200 frames − 3 NaN directions − 2 NaN points − 20 invalid; one far away
    assert "helical axes (175 frames, 1 outside view)" in labels
    assert "mean axis" in labels and "marker paths" in labels
    # equal scales on the three axes
    spans = [np.ptp(lim) for lim in (ax.get_xlim(), ax.get_ylim(), ax.get_zlim())]
    np.testing.assert_allclose(spans, spans[0])
    out = tmp_path / "a.png"
    save_figure(ax.figure, out)
    _assert_not_blank(mpl, out.read_bytes())
    # a marker cloud (n, 3) alone, and axes alone
    plot_axes_3d(a["markers"][0])
    plot_axes_3d(directions=a["directions"], points=a["points"])
    # nothing valid: still a figure, and the legend says so
    nan = np.full((5, 3), np.nan)
    ax = plot_axes_3d(directions=nan, points=nan)
    ax.figure.canvas.draw()
    legend = ax.get_legend()
    assert legend is not None
    assert [t.get_text() for t in legend.get_texts()] == ["helical axes (0 frames)"]


def test_timeseries_panels(mpl: ModuleType) -> None:
    from dualkin.plot import plot_axis_timeseries

    t = np.arange(100) / 100.0
    pitch = np.ones(100)
    pitch[10] = 1e6  # a spike does not set the range
    pitch[11] = np.inf
    valid = np.ones(100, dtype=bool)
    valid[20:30] = False
    axes = plot_axis_timeseries(t, 50 * t, pitch, slide=t, valid=valid)
    assert len(axes) == 3
    assert [a.get_ylabel() for a in axes] == ["rotation from the\nreference pose [deg]",
                                              "pitch [mm/rad]", "slide [mm]"]
    with pytest.warns(dk.errors.DualkinDeprecationWarning, match="slide="):
        old = plot_axis_timeseries(t, 50 * t, pitch, translation=t, valid=valid)
    np.testing.assert_array_equal(old[2].lines[0].get_ydata(), axes[2].lines[0].get_ydata())
    with pytest.warns(dk.errors.DualkinDeprecationWarning), \
            pytest.raises(TypeError, match="not also translation"):
        plot_axis_timeseries(t, 50 * t, pitch, slide=t, translation=2 * t)
    assert axes[1].get_ylim()[1] < 10.0
    # the spike is marked at the top edge, and named in the panel's legend
    assert [t.get_text() for t in axes[1].get_legend().get_texts()] == [
        "1 beyond the range shown"]
    assert axes[-1].get_xlabel() == "time [s]"
    assert len(axes[0].patches) == 1  # the shaded invalid run
    legend = axes[0].get_legend()
    assert legend is not None
    assert [t.get_text() for t in legend.get_texts()] == ["invalid frames"]
    assert len(plot_axis_timeseries(t, t)) == 1
    # invalid frames are not drawn in the pitch and slide panels
    for a in axes[1:]:
        y = np.asarray(a.lines[0].get_ydata(), dtype=float)
        assert np.isnan(y[20:30]).all() and np.isfinite(y[:10]).all()
    assert np.isfinite(np.asarray(axes[0].lines[0].get_ydata(), dtype=float)).all()


def test_bad_input(mpl: ModuleType) -> None:
    from matplotlib.figure import Figure

    from dualkin.plot import plot_axes_3d, plot_axis_timeseries

    with pytest.raises(ValueError, match="shape"):
        plot_axis_timeseries(np.arange(5), np.arange(4))
    with pytest.raises(ValueError, match="axes"):
        plot_axis_timeseries(np.arange(5), np.arange(5), np.arange(5), ax=Figure().add_subplot())
    with pytest.raises(ValueError, match="both"):
        plot_axes_3d(directions=np.zeros((3, 3)))
    with pytest.raises(ValueError, match="3D"):
        plot_axes_3d(np.zeros((4, 3)), ax=Figure().add_subplot())
    with pytest.raises(ValueError, match="markers"):
        plot_axes_3d(np.zeros((4, 2)))


def test_timeseries_marks_gaps(mpl: ModuleType) -> None:
    from dualkin.plot import plot_axis_timeseries

    t = np.arange(100) / 100.0
    gap = np.zeros(100, dtype=bool)
    gap[40:45] = True
    gap[70:72] = True
    axes = plot_axis_timeseries(t, 50 * t, gap=gap)
    assert len(axes[0].patches) == 2  # two gap runs, no invalid run
    assert [x.get_text() for x in axes[0].get_legend().get_texts()] == ["marker gaps"]
    with pytest.raises(ValueError, match="shape"):
        plot_axis_timeseries(t, t, gap=gap[:50])


def test_robust_limits_use_the_1st_and_99th_percentiles(mpl: ModuleType) -> None:
    from dualkin.plot import plot_axis_timeseries

    rng = np.random.default_rng(1)
    t = np.arange(1000) / 100.0
    pitch = rng.normal(0.0, 1.0, 1000)
    pitch[::97] = 1000.0 * rng.choice([-1.0, 1.0], size=len(pitch[::97]))  # 11 spikes (1.1 %)
    valid = np.ones(1000, dtype=bool)
    valid[500:520] = False
    pitch[505] = 1e9  # invalid frames do not count, even as spikes
    axes = plot_axis_timeseries(t, t, pitch, valid=valid)
    lo, hi = axes[1].get_ylim()
    good = pitch[valid]
    p1, p99 = np.percentile(good, [1, 99], method="nearest")
    assert lo < p1 and hi > p99 and hi - lo < 3 * (p99 - p1)
    # each clipped valid point is drawn as a triangle at the edge
    n_out = int(((good > hi) | (good < lo)).sum())
    assert n_out >= 11  # the spikes, and the normal tail beyond the padded band
    marks = [ln for ln in axes[1].lines[1:] if ln.get_marker() in ("^", "v")]
    assert sum(len(ln.get_xdata()) for ln in marks) == n_out
    # nothing to clip: matplotlib's own limits, no marks
    axes = plot_axis_timeseries(t, t, np.sin(t))
    assert len(axes[1].lines) == 1 and axes[1].get_legend() is None


def test_reference_cluster_and_frame_in_the_legend(mpl: ModuleType, demo: JointDemo,
                                                   rng: np.random.Generator) -> None:
    from dualkin.plot import plot_axes_3d

    a = _truth_axes(demo, rng)
    arm_in_arm = a["markers"][:, :4]
    ax = plot_axes_3d(a["markers"][:, 4:], a["directions"], a["points"],
                      reference_markers=arm_in_arm, marker_frame=83)
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert "segment markers at frame 83" in labels
    assert "reference markers at frame 83" in labels
    # the reference dots are drawn at frame 83, in another colour than the segment's
    dots = [c for c in ax.collections if c.get_label().startswith(("segment", "reference"))]
    assert len(dots) == 2
    colours = [tuple(np.round(c.get_facecolor()[0], 3)) for c in dots]
    assert colours[0] != colours[1]
    xyz = np.asarray(dots[1]._offsets3d).T
    np.testing.assert_allclose(xyz, arm_in_arm[83])
    # without a frame: the first frame with every marker, named by its number
    mk = np.array(a["markers"][:, 4:])
    mk[:5, 0] = np.nan
    ax = plot_axes_3d(mk)
    assert "segment markers at frame 5" in [t.get_text() for t in ax.get_legend().get_texts()]


def test_a_figure_without_valid_axis_says_why(mpl: ModuleType) -> None:
    import dualkin as dk
    from dualkin.plot import axes_figure

    demo = simulate_joint(n_frames=80)
    seg, ref = demo.markers.select("ForearmR*"), demo.markers.select("ArmR*")
    rel = dk.segment_poses(seg, ref)
    fha = dk.finite_helical_axes(rel, min_angle=np.radians(179.0))
    assert not fha.valid.any()
    fig = axes_figure(fha, rel, seg, ref, title="elbow")
    assert fig.get_suptitle() == ("elbow\nno valid axis: the rotation from the reference pose "
                                  "never reaches 179 deg (min_angle)")
    isa = dk.instantaneous_helical_axes(rel, times=seg.times, min_speed=1e3)
    fig = axes_figure(isa, rel, seg, ref)
    assert fig.get_suptitle().startswith("no valid axis: the angular speed never reaches")
    assert fig.axes[-2].get_ylabel() == "angular speed [deg/s]"
    # with valid axes the title is left alone
    fha = dk.finite_helical_axes(rel, min_angle=np.radians(10.0))
    assert axes_figure(fha, rel, seg, ref, title="elbow").get_suptitle() == "elbow"


def test_the_legend_is_below_the_3d_view_and_the_truth_is_drawn(mpl: ModuleType) -> None:
    import dualkin as dk
    from dualkin.plot import axes_figure

    demo = simulate_joint(n_frames=200)
    seg, ref = demo.markers.select("ForearmR*"), demo.markers.select("ArmR*")
    rel = dk.segment_poses(seg, ref)
    fha = dk.finite_helical_axes(rel, min_angle=np.radians(10))
    fig = axes_figure(fha, rel, seg, ref, mean=fha.mean(),
                      true_axis=demo.axis_in_lab(rel.reference_frame))
    fig.canvas.draw()
    ax3 = fig.axes[0]
    legend = ax3.get_legend()
    box, view = legend.get_window_extent(), ax3.get_window_extent()
    assert box.y1 <= view.y0 + 1, (box, view)  # entirely below the 3D view
    assert box.y0 >= 0  # and inside the figure
    assert "true axis" in [t.get_text() for t in legend.texts]
    true_line = [ln for ln in ax3.lines if ln.get_label() == "true axis"]
    assert len(true_line) == 1 and true_line[0].get_linestyle() == "--"


def test_frames_flagged_by_the_fit_residual_are_marked(mpl: ModuleType) -> None:
    import dualkin as dk
    from dualkin.plot import axes_figure

    md = simulate_joint(n_frames=200).markers
    pts = np.array(md.points)
    k = md.labels.index("ForearmR1")
    pts[60:70, k] += [25.0, 0.0, 0.0]  # a displaced marker in 10 frames
    from dataclasses import replace

    md = replace(md, points=pts)
    seg, ref = md.select("ForearmR*"), md.select("ArmR*")
    rel = dk.segment_poses(seg, ref)
    assert rel.residual_flag().sum() == 10
    fha = dk.finite_helical_axes(rel, min_angle=np.radians(10))
    fig = axes_figure(fha, rel, seg, ref, mean=fha.mean())
    labels = [t.get_text() for t in fig.axes[2].get_legend().texts]
    assert "fit residual flagged (10 frames)" in labels, labels
    clean = axes_figure(fha, dk.segment_poses(*(simulate_joint(n_frames=200).markers.select(p)
                                                for p in ("ForearmR*", "ArmR*"))), seg, ref)
    assert not any("fit residual" in t.get_text() for t in clean.axes[2].get_legend().texts)


# ------------------------------------------------------------------- HTML page
def _browser() -> str | None:
    import shutil

    for name in ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable"):
        path = shutil.which(name)
        if path:
            return path
    return None


@pytest.fixture(scope="module")
def html_page(tmp_path_factory: pytest.TempPathFactory) -> Path:
    pytest.importorskip("plotly")
    import dualkin as dk
    from dualkin.plot import axes_html

    demo = simulate_joint(n_frames=150)
    seg, ref = demo.markers.select("ForearmR*"), demo.markers.select("ArmR*")
    rel = dk.segment_poses(seg, ref, reference_frame=20)
    fha = dk.finite_helical_axes(rel, min_angle=np.radians(10))
    page = axes_html(fha, rel, seg, ref, mean=fha.mean(), title="html test page")
    path = tmp_path_factory.mktemp("html") / "axes.html"
    path.write_text(page, encoding="utf-8")
    return path


def test_html_page_is_self_contained(html_page: Path) -> None:
    page = html_page.read_text(encoding="utf-8")
    assert page.lstrip().lower().startswith("<!doctype html>")
    assert "<script src=" not in page and "<link" not in page  # nothing to fetch
    assert "html test page" in page
    # row 20 is the recording's frame 21 (MarkerData.frame_numbers counts from 1)
    for words in ("segment markers at frame 21", "reference markers at frame 21",
                  "mean axis", "helical axes (", "reference pose (frame 21)",
                  "rotation from the", "reference pose [deg]", "pitch [mm"):
        assert words in page, words


@pytest.mark.slow
def test_html_page_renders_in_a_headless_browser(mpl: ModuleType, html_page: Path,
                                                 tmp_path: Path) -> None:
    from matplotlib.image import imread

    browser = _browser()
    if browser is None:
        pytest.skip("no Chromium/Chrome installed (apt-get install chromium)")
    shot = tmp_path / "shot.png"
    cmd = [browser, "--headless", "--no-sandbox", "--disable-gpu",
           "--disable-background-networking", "--disable-component-update", "--disable-sync",
           "--no-first-run", f"--user-data-dir={tmp_path / 'profile'}",
           "--enable-logging=stderr", "--v=0",  # the page's console on stderr
           f"--screenshot={shot}", "--window-size=1200,900", "--virtual-time-budget=15000",
           html_page.as_uri()]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=120, check=False)
    assert shot.is_file(), r.stderr[-2000:]
    img = imread(str(shot))[..., :3]
    assert img.shape[:2] == (900, 1200)
    # not blank: many colours, and the 3D scene (left half) drew something besides white
    colours = np.unique((img.reshape(-1, 3) * 255).round().astype(np.uint8), axis=0)
    assert len(colours) > 200
    left = img[150:750, 50:600]
    assert float((left.sum(axis=2) < 2.5).mean()) > 0.02
    # the red mean axis and the orange reference markers are there
    red = (img[..., 0] > 0.75) & (img[..., 1] < 0.3) & (img[..., 2] < 0.3)
    orange = (img[..., 0] > 0.9) & (np.abs(img[..., 1] - 0.5) < 0.1) & (img[..., 2] < 0.2)
    assert red[:, :650].sum() > 50 and orange[:, :650].sum() > 20
    # plotly.js drew every legend swatch (a line coloured per point made it warn "Invalid color
    # specifier: Float64Array(3)" and draw the helical axes' swatch black)
    assert "Invalid color" not in r.stderr, [ln for ln in r.stderr.splitlines()
                                             if "Invalid color" in ln][:2]


def test_without_times_the_x_axis_says_rows(mpl: ModuleType) -> None:
    """finite_helical_axes(rel) without times numbers the axes by row: the figure must not call
    them seconds (getting-started's figure did)."""
    import dualkin as dk
    from dualkin.plot import axes_figure

    md = simulate_joint(n_frames=120).markers
    seg, ref = md.select("ForearmR*"), md.select("ArmR*")
    rel = dk.segment_poses(seg, ref)
    rows = dk.finite_helical_axes(rel, min_angle=np.radians(10))
    timed = dk.finite_helical_axes(rel, min_angle=np.radians(10), times=md.times)
    assert axes_figure(rows, rel, seg, ref).axes[-1].get_xlabel() == "row (no times given)"
    assert axes_figure(timed, rel, seg, ref).axes[-1].get_xlabel() == "time [s]"
    direct = dk.finite_helical_axes(seg, ref, min_angle=np.radians(10))  # the MarkerData's times
    assert axes_figure(direct, rel, seg, ref).axes[-1].get_xlabel() == "time [s]"
