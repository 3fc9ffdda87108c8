"""The interactive page (plotly) of a helical-axis analysis: what ``dualkin axes --plot
out.html`` writes."""

from __future__ import annotations

from typing import Any

import numpy as np

from ._common import (
    _MAX_AXES,
    _MAX_MARKER_FRAMES,
    _axes_view,
    _clip_segments,
    _marker_dots,
    _robust_limits,
    _runs,
    _view_box,
)

__all__ = ["axes_html"]

def axes_html(axes: Any, poses: Any, segment: Any, reference: Any = None, *,
              mean: Any = None, title: str | None = None, units: str | None = None,
              true_axis: Any = None) -> str:
    """An interactive page of a helical-axis analysis (plotly), self-contained.

    The same content as :func:`axes_figure`, in a page that one can rotate and zoom:
    the markers, the axis bundle coloured by frame, the mean axis and the time
    series.  plotly.js is included inline, so the page opens without a network.

    Parameters
    ----------
    axes, poses, segment, reference, mean, title, units, true_axis
        As in :func:`~dualkin.plot.axes_figure`.

    Returns
    -------
    str
        A complete HTML document (about 5 MB, most of it plotly.js).

    Raises
    ------
    ImportError
        If plotly is not installed (``pip install 'dualkin[plot]'``).

    Examples
    --------
    >>> import dualkin as dk
    >>> from dualkin.demo import simulate_joint
    >>> demo = simulate_joint(n_frames=60)
    >>> seg, ref = demo.markers.select("ForearmR*"), demo.markers.select("ArmR*")
    >>> rel = dk.segment_poses(seg, ref)
    >>> fha = dk.finite_helical_axes(rel, min_angle=np.radians(10))
    >>> page = axes_html(fha, rel, seg, ref, mean=fha.mean(), title="elbow")
    >>> page.lstrip().lower().startswith("<!doctype html>"), "<script src=" in page
    (True, False)
    """
    view = _axes_view(axes, poses, segment, reference, mean, units, true_axis)
    return _html_page(view, title)


def _html_page(view: dict[str, Any], title: str | None) -> str:
    try:
        import plotly.graph_objects as go
        from plotly.subplots import make_subplots
    except ImportError as exc:  # pragma: no cover - depends on the installation
        raise ImportError("interactive pages need plotly: pip install 'dualkin[plot]'") from exc

    units = view["units"]
    t = np.asarray(view["times"], dtype=np.float64)
    valid = np.asarray(view["valid"], dtype=bool)
    series = [(np.asarray(view["angle"], dtype=np.float64), view["angle_label"], "#1f77b4")]
    series.append((np.where(valid, view["pitch"], np.nan), f"pitch [{units}/rad]", "#ff7f0e"))
    if view["slide"] is not None:
        series.append((np.where(valid, view["slide"], np.nan), f"slide [{units}]",
                       "#2ca02c"))
    n = len(series)
    specs: list[list[dict[str, Any] | None]] = [[{"type": "scene", "rowspan": n}, {"type": "xy"}]]
    specs += [[None, {"type": "xy"}] for _ in range(n - 1)]
    fig = make_subplots(rows=n, cols=2, column_widths=[0.56, 0.44], specs=specs,
                        shared_xaxes=True, vertical_spacing=0.05, horizontal_spacing=0.04)

    # ---- 3D: markers, axes, mean axis
    mk, rk = view["markers"], view["reference_markers"]
    u = np.asarray(view["directions"], dtype=np.float64)
    p = np.asarray(view["points"], dtype=np.float64)
    norms = np.linalg.norm(u, axis=1)
    ok = np.isfinite(u).all(axis=1) & np.isfinite(p).all(axis=1) & valid & (norms > 0)
    frames = np.flatnonzero(ok)
    u, p = u[frames] / norms[frames, None], p[frames]
    extent = [c.reshape(-1, 3) for c in (mk, rk) if c is not None]
    if len(p):
        extent.append(np.percentile(p, [5.0, 95.0], axis=0))
    mu = mp = None
    if view["mean_direction"] is not None:
        mu = np.asarray(view["mean_direction"], dtype=np.float64)
        mu = mu / np.linalg.norm(mu)
        mp = np.asarray(view["mean_point"], dtype=np.float64)
        extent.append(mp[None])
    lo, hi, length = _view_box(extent, mu, mp, None)

    def lines3d(a: np.ndarray, b: np.ndarray) -> tuple[list[float | None], ...]:
        xyz: tuple[list[float | None], ...] = ([], [], [])
        for s0, s1 in zip(a, b, strict=True):
            for i in range(3):
                xyz[i].extend([float(s0[i]), float(s1[i]), None])
        return xyz

    k = int(view["marker_frame"])
    f0 = int(view.get("first_frame_number", 0))
    for cloud, name, colour, width in ((mk, "segment", "#8c8c8c", 2), (rk, "reference",
                                                                          "#ff7f0e", 1)):
        if cloud is None:
            continue
        stride = max(1, int(np.ceil(cloud.shape[0] / _MAX_MARKER_FRAMES)))
        sub = cloud[::stride]
        for j in range(cloud.shape[1]):
            fig.add_trace(go.Scatter3d(
                x=sub[:, j, 0], y=sub[:, j, 1], z=sub[:, j, 2], mode="lines",
                line={"color": colour, "width": width}, opacity=0.6,
                name=f"{name} marker paths", legendgroup=f"{name}-paths",
                showlegend=j == 0, hoverinfo="skip"), row=1, col=1)
        dots, when = _marker_dots(cloud, k, f0)
        fig.add_trace(go.Scatter3d(
            x=dots[:, 0], y=dots[:, 1], z=dots[:, 2], mode="markers",
            marker={"size": 4 if name == "segment" else 5,
                    "color": "black" if name == "segment" else colour},
            name=f"{name} markers {when}".rstrip()), row=1, col=1)
    if len(u):
        pick = (np.linspace(0, len(u) - 1, _MAX_AXES).round().astype(int)
                if len(u) > _MAX_AXES else np.arange(len(u)))
        a0, a1, keep = _clip_segments(p[pick] - 0.5 * length * u[pick],
                                      p[pick] + 0.5 * length * u[pick], lo, hi)
        x, y, z = lines3d(a0[keep], a1[keep])
        by_frame = (np.repeat(frames[pick][keep], 3) + f0).astype(float).tolist()
        name = f"helical axes ({len(u)} frames)"
        # the legend entry is a trace of its own with one colour: plotly.js cannot draw the
        # swatch of a line coloured per point (it was black, "Invalid color specifier")
        fig.add_trace(go.Scatter3d(x=[None], y=[None], z=[None], mode="lines",
                                   line={"color": "#21918c", "width": 3}, name=name,
                                   legendgroup="axes", hoverinfo="skip"), row=1, col=1)
        fig.add_trace(go.Scatter3d(
            x=x, y=y, z=z, mode="lines", legendgroup="axes", showlegend=False,
            line={"color": by_frame, "colorscale": "Viridis", "width": 3, "cmin": f0,
                  "cmax": f0 + max(len(valid) - 1, 1), "showscale": True,
                  "colorbar": {"title": {"text": "frame", "side": "top"},
                               "orientation": "h", "x": 0.28, "xanchor": "center",
                               "y": -0.02, "yanchor": "top", "len": 0.35,
                               "thickness": 12}},
            name=name, hoverinfo="skip"), row=1, col=1)
    if mu is not None and mp is not None:
        x, y, z = lines3d((mp - 0.7 * length * mu)[None], (mp + 0.7 * length * mu)[None])
        fig.add_trace(go.Scatter3d(x=x, y=y, z=z, mode="lines",
                                   line={"color": "#d62728", "width": 9},
                                   name="mean axis"), row=1, col=1)
    if view.get("true_direction") is not None:
        tu = np.asarray(view["true_direction"], dtype=np.float64)
        tu = tu / np.linalg.norm(tu)
        tp = np.asarray(view["true_point"], dtype=np.float64)
        x, y, z = lines3d((tp - 0.7 * length * tu)[None], (tp + 0.7 * length * tu)[None])
        fig.add_trace(go.Scatter3d(x=x, y=y, z=z, mode="lines",
                                   line={"color": "black", "width": 5, "dash": "dash"},
                                   name="true axis"), row=1, col=1)

    # ---- time series
    runs = _runs(~valid)
    gaps = _runs(np.asarray(view["gap"], dtype=bool))
    flagged = (_runs(np.asarray(view["flagged"], dtype=bool))
               if view.get("flagged") is not None else [])
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 1.0
    for row, (yv, label, colour) in enumerate(series, start=1):
        fig.add_trace(go.Scatter(x=t, y=yv, mode="lines", line={"color": colour, "width": 1.5},
                                 name=label.split(" [")[0].replace("\n", " "),
                                 showlegend=False), row=row, col=2)
        for start, stop in runs:
            fig.add_vrect(x0=t[start] - dt / 2, x1=t[stop - 1] + dt / 2, fillcolor="grey",
                          opacity=0.25, line_width=0, row=row, col=2)
        if row == 1 and view.get("reference_pose") and len(t):
            fig.add_vline(x=t[int(view["marker_frame"]) % len(t)], line_dash="dot",
                          line_color="black", row=row, col=2,
                          annotation_text="reference pose (frame "
                                          f"{int(view['marker_frame']) % len(t) + f0})",
                          annotation_position="top right")
        if row == 1:
            for start, stop in gaps:
                fig.add_vrect(x0=t[start] - dt / 2, x1=t[stop - 1] + dt / 2, y0=0, y1=0.06,
                              fillcolor="#d62728", opacity=0.8, line_width=0, row=row, col=2)
            for start, stop in flagged:  # frames flagged by the cluster fit residual
                fig.add_vrect(x0=t[start] - dt / 2, x1=t[stop - 1] + dt / 2, y0=0.94, y1=1.0,
                              fillcolor="#9467bd", opacity=0.9, line_width=0, row=row, col=2)
        lim = _robust_limits(yv) if row > 1 else None
        if lim is not None:
            fig.update_yaxes(range=list(lim), row=row, col=2)
            out = (yv > lim[1]) | (yv < lim[0])
            edge = np.where(yv[out] > lim[1], lim[1], lim[0])
            fig.add_trace(go.Scatter(
                x=t[out], y=edge, mode="markers",
                marker={"symbol": np.where(yv[out] > lim[1], "triangle-up", "triangle-down"),
                        "color": "#d62728", "size": 8},
                name=f"{int(out.sum())} beyond the range shown", showlegend=False,
                customdata=yv[out], hovertemplate="%{x:.3f} s: %{customdata:.4g}"),
                row=row, col=2)
        fig.update_yaxes(title_text=label.replace("\n", "<br>"), row=row, col=2)
    fig.update_xaxes(title_text=view.get("time_label", "time [s]"), row=n, col=2)
    fig.update_layout(
        title={"text": title or "helical axes", "y": 0.985, "yanchor": "top"},
        template="plotly_white", height=840,
        margin={"l": 10, "r": 10, "t": 130, "b": 90},
        # one row above the panels, under the title: never over the 3-D view or the curves
        legend={"orientation": "h", "x": 0.0, "xanchor": "left", "y": 1.01,
                "yanchor": "bottom", "bgcolor": "rgba(255,255,255,0.7)"},
        scene={"xaxis": {"title": {"text": f"x [{units}]"}, "range": [lo[0], hi[0]]},
               "yaxis": {"title": {"text": f"y [{units}]"}, "range": [lo[1], hi[1]]},
               "zaxis": {"title": {"text": f"z [{units}]"}, "range": [lo[2], hi[2]]},
               "aspectmode": "cube"},
    )
    if not len(u):
        fig.update_layout(title={"text": f"{title or 'helical axes'}<br>no valid axis: "
                                         f"{view['no_axis_reason']}"})
    html: str = fig.to_html(include_plotlyjs=True, full_html=True,
                            config={"displaylogo": False, "responsive": True})
    return html
