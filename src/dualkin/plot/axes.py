"""Static figures (matplotlib) of helical axes: the 3D view, the time series, and the
figure of a whole analysis (:func:`axes_figure`, what ``dualkin axes --plot out.png`` draws)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from .._deprecate import warn_renamed
from ._common import (
    _MAX_AXES,
    _MAX_MARKER_FRAMES,
    _REFERENCE_COLOUR,
    _axes_view,
    _clip_segments,
    _marker_dots,
    _new_figure,
    _no_valid_axis,
    _require_matplotlib,
    _robust_limits,
    _runs,
    _valid_mask,
    _vectors,
    _view_box,
)

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure
    from mpl_toolkits.mplot3d.axes3d import Axes3D

__all__ = ["axes_figure", "helical_axes_figure", "plot_axes_3d", "plot_axis_timeseries"]

def plot_axes_3d(
    markers: Any = None,
    directions: Any = None,
    points: Any = None,
    *,
    mean_direction: Any = None,
    mean_point: Any = None,
    length: float | None = None,
    ax: Axes3D | None = None,
    title: str | None = None,
    valid: Any = None,
    units: str = "mm",
    reference_markers: Any = None,
    marker_frame: int | None = None,
    first_frame_number: int = 0,
    true_direction: Any = None,
    true_point: Any = None,
) -> Axes3D:
    """Draw marker paths and helical axes in 3D, with equal scales on x, y and z.

    Parameters
    ----------
    markers : array_like, shape (T, n, 3) or (n, 3), optional
        Positions of the moving segment's markers: each marker's path is drawn as a
        thin grey line (at most 200 frames, evenly subsampled), and its position at
        ``marker_frame`` as a black dot (the legend names the frame).  NaN positions
        are skipped.
    directions, points : array_like, shape (T, 3), optional
        Unit direction and a point of the helical axis of each frame, in the same
        frame of reference as ``markers``.  Each axis is drawn as a segment of
        ``length`` centred at its point, coloured by frame (colour bar "frame",
        numbered from ``first_frame_number``); rows with NaN, or with ``valid``
        false, are skipped; at most 300 axes are drawn (evenly subsampled).  Give both or neither.
    mean_direction, mean_point : array_like, shape (3,), optional
        A mean axis, drawn bold (red) with length 1.4 × ``length``, its point as a
        dot.  Give both or neither.
    length : float, optional
        Length of the axis segments, in ``units``; default half the largest extent of
        the markers (or of the axis points), or 100 if that is zero.
    ax : mpl_toolkits.mplot3d.axes3d.Axes3D, optional
        Where to draw; a new figure with an Agg canvas if None.
    title : str, optional
        Title of the axes.
    valid : array_like of bool, shape (T,), optional
        Frames whose axis is drawn (default all).
    units : str, default "mm"
        Length units, used in the axis labels.
    reference_markers : array_like, shape (T, m, 3) or (m, 3), optional
        Positions of the reference segment's markers in the same coordinates, drawn
        in orange: dots at ``marker_frame`` and faint paths (in the reference
        segment's own frame they barely move: the paths show the marker noise).
    marker_frame : int, optional
        The row of ``markers`` whose positions are drawn as dots, e.g. the
        reference frame of the poses; the legend says "at frame k" (k = row +
        ``first_frame_number``).  By default the first frame where every marker is
        present (each marker's first position if there is none, the legend then
        says "first seen").
    first_frame_number : int, default 0
        The number shown for row 0 in the legend and the colour bar, e.g.
        ``MarkerData.frame_numbers[0]`` to show the file's frame numbers (0: rows).
    true_direction, true_point : array_like, shape (3,), optional
        A known axis (a simulation's truth), drawn dashed black beside the estimate.
        Give both or neither.

    Returns
    -------
    Axes3D
        The axes drawn on (``ax.figure`` is the figure).

    Notes
    -----
    The legend is drawn below the view (never over it).  The view is a cube around
    the markers, the mean axis and the middle 90 % of the axis points, so that a few
    far-away axes (the finite helical axes of tiny rotations are ill-conditioned) do
    not shrink everything else; axes are clipped
    to that cube, and the legend counts those left entirely outside.

    Raises
    ------
    ImportError
        If matplotlib is not installed.
    ValueError
        For arrays of the wrong shape.

    Examples
    --------
    >>> t = np.linspace(0.0, 1.0, 40)
    >>> path = np.stack([np.cos(t), np.sin(t), 0 * t], axis=1)     # (40, 3)
    >>> markers = np.stack([path, 2 * path], axis=1)                # two markers: (40, 2, 3)
    >>> ax = plot_axes_3d(markers, np.tile([0.0, 0.0, 1.0], (40, 1)), np.zeros((40, 3)),
    ...                   marker_frame=0, units="m")
    >>> [t.get_text() for t in ax.get_legend().get_texts()]
    ['marker paths', 'segment markers at frame 0', 'helical axes (40 frames)']
    """
    _require_matplotlib()
    from matplotlib import colormaps
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize
    from mpl_toolkits.mplot3d.art3d import Line3DCollection

    if ax is None:
        fig = _new_figure((7.0, 6.5), 100)
        fig.subplots_adjust(bottom=0.24)  # room for the legend below the view
        ax = cast("Axes3D", fig.add_subplot(projection="3d"))
    if not hasattr(ax, "set_zlim"):
        raise ValueError("ax must be a 3D axes (projection='3d')")
    assert ax is not None

    mk: np.ndarray | None = None
    if markers is not None:
        mk = np.asarray(markers, dtype=np.float64)
        if mk.ndim == 2:
            mk = mk[None]
        if mk.ndim != 3 or mk.shape[-1] != 3:
            raise ValueError(
                f"markers must have shape (T, n, 3) or (n, 3), got {np.shape(markers)}"
            )
    if (directions is None) != (points is None):
        raise ValueError("give both directions and points, or neither")
    if (mean_direction is None) != (mean_point is None):
        raise ValueError("give both mean_direction and mean_point, or neither")
    if (true_direction is None) != (true_point is None):
        raise ValueError("give both true_direction and true_point, or neither")
    f0 = int(first_frame_number)

    rk: np.ndarray | None = None
    if reference_markers is not None:
        rk = np.asarray(reference_markers, dtype=np.float64)
        if rk.ndim == 2:
            rk = rk[None]
        if rk.ndim != 3 or rk.shape[-1] != 3:
            raise ValueError("reference_markers must have shape (T, m, 3) or (m, 3), got "
                             f"{np.shape(reference_markers)}")

    # ---- what defines the view
    extent_pts: list[np.ndarray] = []
    for cloud in (mk, rk):
        if cloud is not None:
            extent_pts.append(cloud.reshape(-1, 3))
    u = p = None
    frames = np.zeros(0, dtype=np.int64)
    n_total = 0
    if directions is not None:
        u, p = _vectors(directions, "directions"), _vectors(points, "points")
        if u.shape != p.shape:
            raise ValueError(f"directions {u.shape} and points {p.shape} differ in shape")
        n_total = len(u)
        norms = np.linalg.norm(u, axis=1)
        ok = np.isfinite(u).all(axis=1) & np.isfinite(p).all(axis=1) & _valid_mask(valid, n_total)
        ok &= norms > 0
        frames = np.flatnonzero(ok)
        u = u[frames] / norms[frames, None]
        p = p[frames]
        if len(p):
            qlo, qhi = np.percentile(p, [5.0, 95.0], axis=0)
            extent_pts.append(np.stack([qlo, qhi]))
    mu = mp = None
    if mean_direction is not None:
        mu = np.asarray(mean_direction, dtype=np.float64).reshape(3)
        mp = np.asarray(mean_point, dtype=np.float64).reshape(3)
        mu = mu / np.linalg.norm(mu)
        extent_pts.append(mp[None])
    tu = tp = None
    if true_direction is not None:
        tu = np.asarray(true_direction, dtype=np.float64).reshape(3)
        tp = np.asarray(true_point, dtype=np.float64).reshape(3)
        tu = tu / np.linalg.norm(tu)
        extent_pts.append(tp[None])
    lo, hi, length = _view_box(extent_pts, mu, mp, length)

    # ---- markers
    if mk is not None:
        stride = max(1, int(np.ceil(mk.shape[0] / _MAX_MARKER_FRAMES)))
        sub = mk[::stride]
        if sub.shape[0] > 1:
            for j in range(sub.shape[1]):
                ax.plot(sub[:, j, 0], sub[:, j, 1], sub[:, j, 2], color="0.55", lw=0.8,
                        alpha=0.8, label="marker paths" if j == 0 else None, zorder=1)
        dots, when = _marker_dots(mk, marker_frame, f0)
        ax.scatter(dots[:, 0], dots[:, 1], dots[:, 2], color="k", s=14, depthshade=False,
                   label=f"segment markers {when}".rstrip(), zorder=3)
    if rk is not None:
        stride = max(1, int(np.ceil(rk.shape[0] / _MAX_MARKER_FRAMES)))
        sub = rk[::stride]
        if sub.shape[0] > 1:
            for j in range(sub.shape[1]):
                ax.plot(sub[:, j, 0], sub[:, j, 1], sub[:, j, 2], color=_REFERENCE_COLOUR,
                        lw=0.6, alpha=0.35, zorder=1)
        dots, when = _marker_dots(rk, marker_frame, f0)
        ax.scatter(dots[:, 0], dots[:, 1], dots[:, 2], color=_REFERENCE_COLOUR, s=22,
                   depthshade=False, edgecolors="k", linewidths=0.4,
                   label=f"reference markers {when}".rstrip(), zorder=3)

    # ---- helical axes
    if u is not None and p is not None:
        n_valid = len(u)
        label = f"helical axes ({n_valid} frames"
        if n_valid > _MAX_AXES:
            pick = np.linspace(0, n_valid - 1, _MAX_AXES).round().astype(int)
            u, p, frames = u[pick], p[pick], frames[pick]
            label += f", {_MAX_AXES} drawn"
        a0, a1, keep = _clip_segments(p - 0.5 * length * u, p + 0.5 * length * u, lo, hi)
        n_out = int((~keep).sum())
        label += f", {n_out} outside view)" if n_out else ")"
        cmap = colormaps["viridis"]
        norm = Normalize(f0, f0 + max(n_total - 1, 1))
        segs = np.stack([a0[keep], a1[keep]], axis=1)
        coll = Line3DCollection(list(segs), colors=cmap(norm(frames[keep] + f0)), linewidths=1.0,
                                alpha=0.8, label=label, zorder=2)
        if len(segs):
            ax.add_collection3d(coll)
        else:  # nothing to draw; keep the legend entry saying so
            ax.plot([], [], [], color=cmap(0.5), lw=1.0, label=label)
        sm = ScalarMappable(norm=norm, cmap=cmap)
        ax.figure.colorbar(sm, ax=ax, shrink=0.5, pad=0.06, fraction=0.035, aspect=25,
                           label="frame")

    # ---- mean axis
    if mu is not None and mp is not None:
        e = np.stack([mp - 0.7 * length * mu, mp + 0.7 * length * mu])
        ax.plot(e[:, 0], e[:, 1], e[:, 2], color="C3", lw=3.5, label="mean axis", zorder=4)
        ax.scatter([mp[0]], [mp[1]], [mp[2]], color="C3", s=30, depthshade=False, zorder=4)
    if tu is not None and tp is not None:
        e = np.stack([tp - 0.7 * length * tu, tp + 0.7 * length * tu])
        ax.plot(e[:, 0], e[:, 1], e[:, 2], color="k", lw=2.0, ls="--", label="true axis",
                zorder=5)

    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(lo[2], hi[2])
    ax.set_box_aspect((1.0, 1.0, 1.0))
    # draw in zorder (markers, axes, markers' dots, mean axis on top), not by depth,
    # so the mean axis stays visible inside a bundle of axes
    ax.computed_zorder = False
    ax.set_xlabel(f"x [{units}]")
    ax.set_ylabel(f"y [{units}]")
    ax.set_zlabel(f"z [{units}]")
    if title:
        ax.set_title(title)
    if ax.get_legend_handles_labels()[0]:  # below the view, never over it
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.05), ncol=2, fontsize="small",
                  framealpha=0.8)
    return ax

def _robust_ylim(ax: Axes, y: np.ndarray, colour: str = "C3") -> int:
    """Limit the y range to the 1st–99th percentile band of the finite values, marking the
    points left outside with triangles at the panel's edge; returns how many."""
    lim = _robust_limits(y)
    if lim is None:
        return 0
    lo, hi = lim
    ax.set_ylim(lo, hi)
    x = np.asarray(ax.lines[0].get_xdata(), dtype=np.float64) if ax.lines else None
    if x is None or x.shape != y.shape:
        return 0
    above, below = y > hi, y < lo
    n = int(above.sum() + below.sum())
    edge = 0.015 * (hi - lo)
    ax.plot(x[above], np.full(int(above.sum()), hi - edge), "^", color=colour, ms=4,
            clip_on=False, label=f"{n} beyond the range shown" if n else None)
    ax.plot(x[below], np.full(int(below.sum()), lo + edge), "v", color=colour, ms=4,
            clip_on=False)
    return n


def plot_axis_timeseries(
    times: Any,
    angle: Any,
    pitch: Any = None,
    *,
    slide: Any = None,
    valid: Any = None,
    gap: Any = None,
    ax: Axes | Sequence[Axes] | None = None,
    angle_label: str = "rotation from the\nreference pose [deg]",
    units: str = "mm",
    reference_frame: int | None = None,
    first_frame_number: int = 0,
    flagged: Any = None,
    time_label: str = "time [s]",
    translation: Any = None,
) -> list[Axes]:
    """Plot angle, pitch and slide against time on stacked panels.

    Parameters
    ----------
    times : array_like, shape (T,)
        Time of each frame, seconds.
    angle : array_like, shape (T,)
        Plotted as given; degrees are expected (see ``angle_label``), so convert
        radians with ``np.degrees``.
    pitch : array_like, shape (T,), optional
        Pitch in ``units``/rad; a second panel.  Non-finite values (the +inf of pure
        translations) and invalid frames are not drawn; when a few spikes (the pitch
        of tiny rotations) would flatten the curve, the y range is the band between
        the 1st and 99th percentiles of the valid frames (padded by 15 %) and the
        points beyond it are marked by red triangles at the panel's edge.
    slide : array_like, shape (T,), optional
        Slide along the axis, in ``units``; a further panel, drawn like the pitch.
    valid : array_like of bool, shape (T,), optional
        Frames flagged false are shaded grey on every panel, and left out of the
        pitch and slide panels (the angle panel shows every frame: it is the
        context).
    gap : array_like of bool, shape (T,), optional
        Frames with a missing marker, marked by a red band under the angle panel's
        axis (they may still be valid: gaps are reported, never filled).
    ax : Axes or sequence of Axes, optional
        One axes per panel (1 + pitch given + slide given), top to bottom; a
        new figure with an Agg canvas if None.
    angle_label : str, default "rotation from the\\nreference pose [deg]"
        y label of the angle panel (the finite helical axes of mode "reference"
        measure the rotation from the reference frame, not a joint angle such as
        flexion).
    units : str, default "mm"
        Length units, used in the y labels.
    reference_frame : int, optional
        The row of the reference pose: a dotted vertical line on the angle panel,
        named in its legend ("reference pose (frame k)", k = row +
        ``first_frame_number``).
    first_frame_number : int, default 0
        The number shown for row 0 (e.g. ``MarkerData.frame_numbers[0]``).
    flagged : array_like of bool, shape (T,), optional
        Frames flagged by the cluster fit residual (a displaced or swapped marker):
        marked by a purple band along the top of the angle panel.
    time_label : str, default "time [s]"
        x label (e.g. "frame" when ``times`` are frame numbers).
    translation : array_like, optional
        Deprecated name of ``slide``.

    Returns
    -------
    list of Axes
        The panels, top to bottom.

    Raises
    ------
    ImportError
        If matplotlib is not installed.
    ValueError
        For arrays of different lengths, or the wrong number of axes.

    Examples
    --------
    >>> t = np.arange(100) / 100.0
    >>> pitch = np.ones(100); pitch[50] = 1e4          # a spike
    >>> panels = plot_axis_timeseries(t, 90 * t, pitch, valid=t > 0.1)
    >>> [p.get_ylabel() for p in panels], bool(panels[1].get_ylim()[1] < 10)
    (['rotation from the\\nreference pose [deg]', 'pitch [mm/rad]'], True)
    """
    _require_matplotlib()
    from matplotlib.patches import Patch

    if translation is not None:
        warn_renamed("plot_axis_timeseries(translation=...)", "slide=")
        if slide is not None:
            raise TypeError("plot_axis_timeseries: give slide, not also translation")
        slide = translation
    t = np.asarray(times, dtype=np.float64).reshape(-1)
    n = len(t)
    series: list[tuple[np.ndarray, str, str]] = []
    for values, label, name, colour in (
        (angle, angle_label, "angle", "C0"),
        (pitch, f"pitch [{units}/rad]", "pitch", "C1"),
        (slide, f"slide [{units}]", "slide", "C2"),
    ):
        if values is None:
            continue
        y = np.asarray(values, dtype=np.float64).reshape(-1)
        if y.shape != (n,):
            raise ValueError(f"{name} must have shape ({n},) like times, got {np.shape(values)}")
        series.append((np.where(np.isfinite(y), y, np.nan), label, colour))
    v = _valid_mask(valid, n)
    g = _valid_mask(gap, n) if gap is not None else np.zeros(n, dtype=bool)
    fl = _valid_mask(flagged, n) if flagged is not None else np.zeros(n, dtype=bool)

    if ax is None:
        fig = _new_figure((8.0, 2.2 * len(series) + 0.8), 100)
        fig.subplots_adjust(top=0.96, bottom=0.8 / (2.2 * len(series) + 0.8), hspace=0.12)
        first = fig.add_subplot(len(series), 1, 1)
        axes = [first] + [fig.add_subplot(len(series), 1, i + 1, sharex=first)
                          for i in range(1, len(series))]
    else:
        axes = [ax] if not isinstance(ax, Sequence) else list(ax)
        if len(axes) != len(series):
            raise ValueError(f"need {len(series)} axes (one per panel), got {len(axes)}")

    dt = float(np.median(np.diff(t))) if n > 1 else 1.0
    runs = _runs(~v)
    for k, (a, (y, label, colour)) in enumerate(zip(axes, series, strict=True)):
        if k > 0:  # pitch and slide of valid frames only; the angle is the context
            y = np.where(v, y, np.nan)
        a.plot(t, y, color=colour, lw=1.3)
        for start, stop in runs:
            a.axvspan(t[start] - dt / 2, t[stop - 1] + dt / 2, color="0.6", alpha=0.3, lw=0)
        if k > 0 and _robust_ylim(a, y):
            a.legend(loc="upper right", fontsize="small")
        if k > 0 and not np.isfinite(y).any():
            a.text(0.5, 0.5, "no valid frame", transform=a.transAxes, ha="center",
                   va="center", color="0.35")
        a.set_ylabel(label)
        a.grid(True, alpha=0.3)
        if k < len(axes) - 1:
            a.tick_params(labelbottom=False)
    axes[-1].set_xlabel(time_label)
    handles: list[Any] = []
    if reference_frame is not None and -n <= reference_frame < n:
        k = reference_frame % n
        handles.append(axes[0].axvline(t[k], color="k", ls=":", lw=1.2,
                                       label=f"reference pose (frame "
                                                 f"{k + int(first_frame_number)})"))
    if runs:
        handles.append(Patch(color="0.6", alpha=0.3, label="invalid frames"))
    gap_runs = _runs(g)
    if gap_runs:
        trans = axes[0].get_xaxis_transform()  # x in data, y in axes fraction
        for start, stop in gap_runs:
            axes[0].axvspan(t[start] - dt / 2, t[stop - 1] + dt / 2, ymin=0.0, ymax=0.06,
                            color="C3", alpha=0.8, lw=0, transform=trans)
        handles.append(Patch(color="C3", alpha=0.8, label="marker gaps"))
    flag_runs = _runs(fl)
    if flag_runs:
        trans = axes[0].get_xaxis_transform()
        for start, stop in flag_runs:
            axes[0].axvspan(t[start] - dt / 2, t[stop - 1] + dt / 2, ymin=0.94, ymax=1.0,
                            color="C4", alpha=0.9, lw=0, transform=trans)
        handles.append(Patch(color="C4", alpha=0.9,
                             label=f"fit residual flagged ({int(fl.sum())} frames)"))
    if handles:
        axes[0].legend(handles=handles, loc="upper right", fontsize="small")
    if n > 1:
        axes[0].set_xlim(t[0], t[-1])
    return axes

def helical_axes_figure(
    *,
    times: Any,
    angle: Any,
    directions: Any,
    points: Any,
    markers: Any = None,
    pitch: Any = None,
    slide: Any = None,
    valid: Any = None,
    gap: Any = None,
    mean_direction: Any = None,
    mean_point: Any = None,
    length: float | None = None,
    title: str | None = None,
    units: str = "mm",
    angle_label: str = "rotation from the\nreference pose [deg]",
    figsize: tuple[float, float] = (14.0, 6.5),
    dpi: float = 100,
    reference_markers: Any = None,
    marker_frame: int | None = None,
    no_axis_reason: str | None = None,
    reference_pose: bool = False,
    first_frame_number: int = 0,
    flagged: Any = None,
    true_direction: Any = None,
    true_point: Any = None,
    time_label: str = "time [s]",
    translation: Any = None,
) -> Figure:
    """One figure: the 3D view (left) and the angle/pitch time series (right).

    All arguments are keyword-only; see :func:`plot_axes_3d` (``markers``,
    ``reference_markers``, ``marker_frame``, ``directions``, ``points``, ``mean_*``,
    ``true_*``, ``length``, ``valid``, ``first_frame_number``) and
    :func:`plot_axis_timeseries` (``times``, ``angle``, ``pitch``, ``slide``,
    ``valid``, ``gap``, ``flagged``, ``angle_label``, ``time_label``) for their meaning
    and shapes.

    Parameters
    ----------
    title : str, optional
        Title of the figure.
    figsize : (float, float), default (14, 6.5)
        Size in inches.
    dpi : float, default 100
        Resolution; the PNG of :func:`save_figure` is ``figsize * dpi`` pixels.
    no_axis_reason : str, optional
        Why no axis is valid, for the title of a figure without any valid axis.
        Such a figure is still drawn (markers and time series), and its title
        always says "no valid axis" (followed by this reason when given).
    reference_pose : bool, default False
        ``marker_frame`` is the frame of the reference pose: mark it on the angle
        panel (a dotted line, "reference pose (frame k)" in the legend).

    Returns
    -------
    matplotlib.figure.Figure
        With an Agg canvas attached; save it with :func:`save_figure`.

    Raises
    ------
    ImportError
        If matplotlib is not installed.
    ValueError
        For arrays of the wrong shape.

    Examples
    --------
    >>> t = np.linspace(0.0, 1.0, 50)
    >>> u = np.tile([0.0, 0.0, 1.0], (50, 1))
    >>> fig = helical_axes_figure(times=t, angle=90 * t, directions=u, points=0 * u,
    ...                           valid=t > 2, no_axis_reason="the rotation is too small")
    >>> fig.get_suptitle()
    'no valid axis: the rotation is too small'
    """
    fig = _new_figure(figsize, dpi)
    if _no_valid_axis(directions, points, valid):
        why = "no valid axis" + (f": {no_axis_reason}" if no_axis_reason else "")
        title = f"{title}\n{why}" if title else why
    if translation is not None:
        warn_renamed("helical_axes_figure(translation=...)", "slide=")
        if slide is not None:
            raise TypeError("helical_axes_figure: give slide, not also translation")
        slide = translation
    n_panels = 1 + (pitch is not None) + (slide is not None)
    two_lines = bool(title) and "\n" in str(title)
    top = (0.86 if two_lines else 0.9) if title else 0.95
    gs = fig.add_gridspec(n_panels, 2, width_ratios=(1.2, 1.0), left=0.0, right=0.98,
                          top=top, bottom=0.09, wspace=0.26, hspace=0.1)
    # the 3D view leaves room below it for its legend
    gs3 = fig.add_gridspec(1, 2, width_ratios=(1.2, 1.0), left=0.0, right=0.98, top=top,
                           bottom=0.24, wspace=0.26)
    ax3 = cast("Axes3D", fig.add_subplot(gs3[0, 0], projection="3d"))
    plot_axes_3d(markers, directions, points, mean_direction=mean_direction,
                 mean_point=mean_point, length=length, ax=ax3,
                 valid=valid, units=units, reference_markers=reference_markers,
                 marker_frame=marker_frame, first_frame_number=first_frame_number,
                 true_direction=true_direction, true_point=true_point)
    first = fig.add_subplot(gs[0, 1])
    panels = [first] + [fig.add_subplot(gs[i, 1], sharex=first) for i in range(1, n_panels)]
    plot_axis_timeseries(times, angle, pitch, slide=slide, valid=valid, gap=gap,
                         ax=panels, angle_label=angle_label, units=units,
                         reference_frame=marker_frame if reference_pose else None,
                         first_frame_number=first_frame_number, flagged=flagged,
                         time_label=time_label)
    if title:
        fig.suptitle(title)
    return fig

def axes_figure(axes: Any, poses: Any, segment: Any, reference: Any = None, *,
                mean: Any = None, title: str | None = None, units: str | None = None,
                figsize: tuple[float, float] = (14.0, 6.5), dpi: float = 100,
                true_axis: Any = None) -> Figure:
    """The figure of a helical-axis analysis: what ``dualkin axes --plot out.png`` draws.

    Parameters
    ----------
    axes : HelicalAxes or InstantaneousHelicalAxes
        From :func:`~dualkin.finite_helical_axes` or
        :func:`~dualkin.instantaneous_helical_axes`, shape (K,).
    poses : RelativePoses
        The poses the axes were computed from (:func:`~dualkin.segment_poses`):
        they give the reference frame and carry the markers into the axes'
        coordinates (the reference segment's frame).
    segment, reference : MarkerData or array_like, shape (T, n, 3) / (T, m, 3)
        The two clusters' markers in the laboratory, as given to
        :func:`~dualkin.segment_poses` (``reference`` None: the laboratory).
    mean : MeanAxis, optional
        Drawn bold; each axis is then drawn around its point nearest the mean axis.
    title : str, optional
        Title; a figure without any valid axis says so, and why, below it.
    units : str, optional
        Length units of the labels (default ``segment.units``, else "mm").
    figsize, dpi
        As in :func:`helical_axes_figure`.
    true_axis : (array_like, array_like), optional
        Direction and point of a known axis (a simulation's truth, in the axes'
        coordinates), drawn dashed black beside the estimate.

    Returns
    -------
    matplotlib.figure.Figure
        Left: segment markers (grey paths, black dots at the reference frame),
        reference markers (orange), axes coloured by frame, mean axis (red);
        right: rotation from the reference pose (or angular speed), pitch and
        slide of the valid frames, invalid frames shaded, gaps in red,
        frames flagged by the cluster fit residual in purple.  Frames are
        numbered as in the file (:attr:`MarkerData.frame_numbers`) when
        ``segment`` is a MarkerData, by row otherwise.

    Examples
    --------
    >>> import dualkin as dk
    >>> from dualkin.demo import simulate_joint
    >>> demo = simulate_joint(n_frames=120)
    >>> seg, ref = demo.markers.select("ForearmR*"), demo.markers.select("ArmR*")
    >>> rel = dk.segment_poses(seg, ref, reference_frame=10)
    >>> fha = dk.finite_helical_axes(rel, min_angle=np.radians(10))
    >>> fig = axes_figure(fha, rel, seg, ref, mean=fha.mean())
    >>> [a.get_ylabel() for a in fig.axes[2:]]  # 3D view, colour bar, then the panels
    ['rotation from the\\nreference pose [deg]', 'pitch [mm/rad]', 'slide [mm]']
    >>> "reference markers at frame 11" in [t.get_text() for t in fig.axes[0].get_legend().texts]
    True
    >>> [t.get_text() for t in fig.axes[2].get_legend().texts]  # the file's frame numbers
    ['reference pose (frame 11)', 'invalid frames', 'marker gaps']
    """
    view = _axes_view(axes, poses, segment, reference, mean, units, true_axis)
    return helical_axes_figure(title=title, figsize=figsize, dpi=dpi, **view)
