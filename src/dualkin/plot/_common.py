"""Shared pieces of the figures: the matplotlib guard, array checks, the view box, the
plain-array view of a helical-axis result, and PNG output.

Private to :mod:`dualkin.plot`; the figure modules (:mod:`.axes`, :mod:`.html`) build on it.
"""

from __future__ import annotations

import io
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..io.atomic import atomic_write_bytes

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.figure import Figure, SubFigure

_MISSING = "plotting needs matplotlib: pip install 'dualkin[plot]'"
#: At most this many frames of each marker trajectory are drawn.
_MAX_MARKER_FRAMES = 200
#: At most this many helical axes are drawn (evenly subsampled beyond).
_MAX_AXES = 300
#: Colour of the reference segment's markers.
_REFERENCE_COLOUR = "C1"


def _require_matplotlib() -> None:
    try:
        import matplotlib  # noqa: F401
    except ImportError as exc:  # pragma: no cover - depends on the installation
        raise ImportError(_MISSING) from exc


def _new_figure(figsize: tuple[float, float], dpi: float) -> Figure:
    """A Figure with its own Agg canvas (no pyplot, no backend state)."""
    _require_matplotlib()
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, dpi=dpi)
    FigureCanvasAgg(fig)
    return fig


def _vectors(a: Any, name: str) -> np.ndarray:
    arr = np.asarray(a, dtype=np.float64)
    if arr.ndim == 1:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ValueError(f"{name} must have shape (T, 3), got {np.shape(a)}")
    return arr


def _valid_mask(valid: Any, n: int) -> np.ndarray:
    if valid is None:
        return np.ones(n, dtype=bool)
    v = np.asarray(valid, dtype=bool).reshape(-1)
    if v.shape != (n,):
        raise ValueError(f"valid must have shape ({n},), got {np.shape(valid)}")
    return v


def _clip_segments(
    a: np.ndarray, b: np.ndarray, lo: np.ndarray, hi: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Clip segments a→b (each (k, 3)) to the box [lo, hi] (Liang–Barsky); return kept."""
    d = b - a
    s0 = np.zeros(len(a))
    s1 = np.ones(len(a))
    with np.errstate(divide="ignore", invalid="ignore"):
        for i in range(3):
            t_lo = (lo[i] - a[:, i]) / d[:, i]
            t_hi = (hi[i] - a[:, i]) / d[:, i]
            enter = np.minimum(t_lo, t_hi)
            leave = np.maximum(t_lo, t_hi)
            flat = d[:, i] == 0
            inside = (a[:, i] >= lo[i]) & (a[:, i] <= hi[i])
            enter = np.where(flat, np.where(inside, -np.inf, np.inf), enter)
            leave = np.where(flat, np.where(inside, np.inf, -np.inf), leave)
            s0 = np.maximum(s0, enter)
            s1 = np.minimum(s1, leave)
    keep = s0 < s1
    return a + s0[:, None] * d, a + s1[:, None] * d, keep


def _view_box(extent_pts: list[np.ndarray], mu: np.ndarray | None, mp: np.ndarray | None,
              length: float | None) -> tuple[np.ndarray, np.ndarray, float]:
    """The cube (lo, hi) shown and the axis length, from the points that define the view."""
    allp = np.concatenate(extent_pts) if extent_pts else np.zeros((1, 3))
    allp = allp[np.isfinite(allp).all(axis=1)]
    if len(allp) == 0:
        allp = np.zeros((1, 3))
    bmin, bmax = allp.min(axis=0), allp.max(axis=0)
    if length is None:
        size = float((bmax - bmin).max())
        length = 0.5 * size if size > 0 else 100.0
    length = float(length)
    if mu is not None and mp is not None:
        ends = np.stack([mp - 0.7 * length * mu, mp + 0.7 * length * mu])
        bmin, bmax = np.minimum(bmin, ends.min(axis=0)), np.maximum(bmax, ends.max(axis=0))
    centre = 0.5 * (bmin + bmax)
    half = 0.55 * float((bmax - bmin).max())
    if half <= 0:
        half = 0.5 * length
    return centre - half, centre + half, length


def _marker_dots(mk: np.ndarray, frame: int | None, first_number: int = 0
                 ) -> tuple[np.ndarray, str]:
    """Marker positions to draw as dots (``frame`` a row), and the legend's words for their
    frame (numbered from ``first_number``)."""
    if mk.shape[0] == 1:
        return mk[0], ""
    present = np.isfinite(mk).all(axis=2)  # (T, n)
    if frame is not None and -mk.shape[0] <= frame < mk.shape[0]:
        k = frame % mk.shape[0]
        return mk[k], f"at frame {k + first_number}"
    full = np.flatnonzero(present.all(axis=1))
    if len(full):
        return mk[full[0]], f"at frame {int(full[0]) + first_number}"
    first = np.full((mk.shape[1], 3), np.nan)
    for j in range(mk.shape[1]):
        good = np.flatnonzero(present[:, j])
        if len(good):
            first[j] = mk[good[0], j]
    return first, "(first seen)"

def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """Half-open (start, stop) runs where ``mask`` is true."""
    m = np.concatenate([[False], mask, [False]]).astype(np.int8)
    edges = np.flatnonzero(np.diff(m))
    return list(zip(edges[::2].tolist(), edges[1::2].tolist(), strict=True))


def _robust_limits(y: np.ndarray) -> tuple[float, float] | None:
    """y limits from the 1st and 99th percentiles (nearest rank) of the finite values,
    padded by 15 % of their span; None when every value already fits."""
    f = y[np.isfinite(y)]
    if len(f) < 2:
        return None
    ylo, yhi = np.percentile(f, [1.0, 99.0], method="nearest")
    span = float(yhi - ylo)
    pad = 0.15 * span if span > 0 else max(1.0, 0.1 * abs(float(ylo)))
    lo, hi = float(ylo) - pad, float(yhi) + pad
    if f.min() >= lo and f.max() <= hi:
        return None
    return lo, hi

def _no_valid_axis(directions: Any, points: Any, valid: Any) -> bool:
    u, p = _vectors(directions, "directions"), _vectors(points, "points")
    if u.shape != p.shape:
        return False  # plot_axes_3d raises the shape error
    ok = np.isfinite(u).all(axis=1) & np.isfinite(p).all(axis=1)
    return not bool((ok & _valid_mask(valid, len(u))).any())

def _in_reference(poses: Any, pts: np.ndarray) -> np.ndarray:
    """Lab marker trajectories (T, n, 3) in the reference segment's frame at the reference
    frame (the coordinates of the helical axes)."""
    if poses.reference is None:
        return pts
    P = poses.reference.displacement
    out: np.ndarray = P.inv()[:, None].apply(pts)
    return out


def _points_of(markers: Any, name: str) -> np.ndarray:
    pts = np.asarray(getattr(markers, "points", markers), dtype=np.float64)
    if pts.ndim != 3 or pts.shape[-1] != 3:
        raise ValueError(f"{name} must be a MarkerData or an array of shape (T, n, 3), "
                         f"got {pts.shape}")
    return pts


def _first_number(segment: Any) -> int:
    """The frame number shown for row 0: the file's (``MarkerData.frame_numbers``) for a
    MarkerData, 0 (rows) for an array."""
    ff = getattr(segment, "first_frame", None)
    return 0 if ff is None else int(ff) + 1


def _axes_view(axes: Any, poses: Any, segment: Any, reference: Any, mean: Any,
               units: str | None, true_axis: Any = None) -> dict[str, Any]:
    """Everything the figures of a helical-axis result show, as plain arrays."""
    seg = _points_of(segment, "segment")
    ref = None if reference is None else _points_of(reference, "reference")
    if units is None:
        units = str(getattr(segment, "units", "mm"))
    k0 = int(poses.reference_frame)
    isa = hasattr(axes, "angular_speed")
    valid = np.asarray(axes.valid, dtype=bool)
    if isa:
        angle = np.degrees(axes.angular_speed)
        angle_label = "angular speed [deg/s]"
        slide = None
        reason = (f"the angular speed never reaches {np.degrees(axes.min_speed):.3g} deg/s "
                  "(min_speed)")
    else:
        angle = np.degrees(axes.angle)
        if axes.mode == "reference":
            angle_label = "rotation from the\nreference pose [deg]"
            reason = (f"the rotation from the reference pose never reaches "
                      f"{np.degrees(axes.min_angle):.3g} deg (min_angle)")
        else:
            angle_label = "rotation within\nthe frame pair [deg]"
            reason = (f"no frame pair rotates by {np.degrees(axes.min_angle):.3g} deg "
                      "(min_angle)")
        slide = np.asarray(axes.slide)
    if int(np.count_nonzero(poses.valid)) < 2:
        reason = "fewer than two frames have a pose (markers missing)"
    # each axis drawn around its point nearest the mean axis, so the bundle overlays it
    points = axes.point if mean is None else axes.closest_points(mean.point)
    # rows whose frames' cluster fit residual is flagged (RelativePoses.residual_flag)
    flag = np.asarray(poses.residual_flag(), dtype=bool)
    flagged = flag[np.asarray(axes.end)] | flag[np.asarray(axes.start)]
    # without times the axes carry row numbers (finite_helical_axes(rel) has no MarkerData)
    times = np.asarray(axes.times, dtype=np.float64)
    seg_times = getattr(segment, "times", None)
    time_label = "time [s]"
    if seg_times is not None and len(seg_times) == len(poses.valid):
        expect = np.asarray(seg_times, dtype=np.float64)[np.asarray(axes.end)]
        if times.shape == expect.shape and not np.allclose(times, expect, rtol=0, atol=1e-9):
            time_label = "row (no times given)"
    true_dir = true_pt = None
    if true_axis is not None:
        true_dir, true_pt = (np.asarray(v, dtype=np.float64).reshape(3) for v in true_axis)
    return {
        "times": np.asarray(axes.times), "angle": angle, "angle_label": angle_label,
        "pitch": np.asarray(axes.pitch), "slide": slide, "valid": valid,
        "gap": np.asarray(axes.gap), "directions": axes.direction, "points": points,
        "markers": _in_reference(poses, seg),
        "reference_markers": None if ref is None else _in_reference(poses, ref),
        "marker_frame": k0, "units": units,
        "mean_direction": None if mean is None else mean.direction,
        "mean_point": None if mean is None else mean.point,
        "no_axis_reason": reason,
        "reference_pose": not isa and axes.mode == "reference",
        "first_frame_number": _first_number(segment), "flagged": flagged,
        "true_direction": true_dir, "true_point": true_pt, "time_label": time_label,
    }

def save_figure(fig: Figure | SubFigure, path: str | os.PathLike[str], *, force: bool = False,
                dpi: float | None = None) -> None:
    """Write ``fig`` as a PNG, atomically (never a partial file).

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        Any figure (from this module or from pyplot), e.g. ``ax.figure``; for a
        subfigure the whole figure is saved.
    path : str or os.PathLike
        Output file; its directory must exist.
    force : bool, default False
        Overwrite ``path`` if it exists.
    dpi : float, optional
        Resolution; the figure's own by default.

    Raises
    ------
    OutputExistsError
        ``path`` exists and ``force`` is false (nothing is rendered then).
    DataFileError
        The file cannot be written.
    TypeError
        ``fig`` is not a matplotlib figure.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from dualkin.plot import plot_axis_timeseries
    >>> panels = plot_axis_timeseries([0.0, 0.5, 1.0], [0.0, 45.0, 90.0])
    >>> out = pathlib.Path(tempfile.mkdtemp()) / "angle.png"
    >>> save_figure(panels[0].figure, out, dpi=50)
    >>> out.read_bytes()[:4]
    b'\\x89PNG'
    """
    target = Path(path)
    if target.exists() and not force:
        atomic_write_bytes(target, b"", force=False)  # raises OutputExistsError
    atomic_write_bytes(target, figure_png(fig, dpi=dpi), force=force)


def figure_png(fig: Figure | SubFigure, *, dpi: float | None = None) -> bytes:
    """The PNG bytes of ``fig`` (rendered in memory, nothing written).

    Raises
    ------
    TypeError
        ``fig`` is not a matplotlib figure.

    Examples
    --------
    >>> from dualkin.plot import plot_axis_timeseries
    >>> panels = plot_axis_timeseries([0.0, 1.0], [0.0, 90.0])
    >>> figure_png(panels[0].figure, dpi=20)[:4]
    b'\\x89PNG'
    """
    _require_matplotlib()
    from matplotlib.figure import Figure, SubFigure

    root = fig.figure if isinstance(fig, SubFigure) else fig  # a SubFigure: its root Figure
    if not isinstance(root, Figure):
        raise TypeError(f"save_figure: expected a matplotlib Figure, got {type(fig).__name__}")
    buf = io.BytesIO()
    root.savefig(buf, format="png", dpi=root.dpi if dpi is None else dpi)
    return buf.getvalue()
