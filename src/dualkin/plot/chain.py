"""Figures of serial chains: the arm as its joint axes (lines) and links.

``dk.plot.chain(robot, q)`` draws with matplotlib, ``dk.plot.chain(robot, q, html=True)``
(or :func:`chain_html`) writes an interactive page with plotly. matplotlib and plotly are
imported inside the functions.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["chain", "chain_figure", "chain_html"]


def _geometry(robot: Any, q: Any) -> list[dict[str, np.ndarray]]:
    """Per configuration: joint origins, axis directions, kinds, link polyline, tip frame."""
    qa = np.asarray(q, dtype=np.float64)
    if qa.ndim == 0 or qa.shape[-1] != robot.dof:
        raise ValueError(f"chain: q must have shape (dof,) or (k, dof) with dof = {robot.dof}, "
                         f"got {qa.shape}")
    q2 = qa.reshape(-1, robot.dof)
    if len(q2) > 50:
        raise ValueError(f"chain: at most 50 configurations in one figure, got {len(q2)}")
    W, PJ, Q, p = robot._forward(q2, joints=True)
    out = []
    for i in range(len(q2)):
        pts = np.vstack([np.zeros(3), PJ[i], p[i]])
        out.append({"origins": PJ[i], "axes": W[i], "revolute": np.asarray(robot._rev),
                    "links": pts, "tip_R": Q[i], "tip_p": p[i]})
    return out


def _scale(geo: list[dict[str, np.ndarray]]) -> float:
    pts = np.vstack([g["links"] for g in geo])
    span = float(np.max(np.ptp(pts, axis=0))) if len(pts) > 1 else 1.0
    return 0.08 * (span if span > 0 else 1.0)


def chain_figure(robot: Any, q: Any, *, title: str | None = None, figsize: tuple[float, float] =
                 (7.0, 6.0), dpi: float = 100.0) -> Any:
    """The arm at ``q`` ((dof,) or (k, dof)) as links and joint axes, a matplotlib Figure.

    Links are the polyline base origin → each joint's frame origin → tip; each joint axis is
    a segment of its line (revolute: solid, prismatic: dashed), the tip frame a triad.

    Examples
    --------
    >>> import numpy as np, dualkin as dk
    >>> from dualkin.plot import chain_figure
    >>> arm = dk.Chain.from_dh([[0, 0.3, 0, np.pi / 2], [0, 0, 0.4, 0], [0, 0, 0.3, 0]])
    >>> fig = chain_figure(arm, np.array([[0.0, 0.3, -0.5], [0.5, 0.8, -1.0]]))
    >>> len(fig.axes)
    1
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    geo = _geometry(robot, q)
    L = _scale(geo)
    fig = Figure(figsize=figsize, dpi=dpi)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(projection="3d")
    for k, g in enumerate(geo):
        colour = f"C{k % 10}"
        ax.plot(*g["links"].T, "-o", color=colour, lw=2.5, ms=3,
                label=f"configuration {k}" if len(geo) > 1 else "links")
        for o, u, rev in zip(g["origins"], g["axes"], g["revolute"], strict=True):
            seg = np.stack([o - L * u, o + L * u])
            ax.plot(*seg.T, color="k" if rev else "C3", lw=1.5, ls="-" if rev else "--")
        for axis, c in zip(g["tip_R"].T, ("r", "g", "b"), strict=True):
            ax.plot(*np.stack([g["tip_p"], g["tip_p"] + L * axis]).T, color=c, lw=1.5)
    pts = np.vstack([g["links"] for g in geo])
    mid, half = pts.mean(axis=0), max(float(np.max(np.ptp(pts, axis=0))) / 2, L) * 1.1
    ax.set_xlim(mid[0] - half, mid[0] + half)
    ax.set_ylim(mid[1] - half, mid[1] + half)
    ax.set_zlim(mid[2] - half, mid[2] + half)
    ax.set_xlabel("x"), ax.set_ylabel("y"), ax.set_zlabel("z")
    ax.set_title(title or f"{robot.name or 'chain'}: joint axes (black: revolute, red: "
                 "prismatic)")
    ax.legend(loc="upper left")
    return fig


def chain_html(robot: Any, q: Any, *, title: str | None = None) -> str:
    """The same view as :func:`chain_figure` as an interactive HTML page (plotly).

    Examples
    --------
    >>> import numpy as np, dualkin as dk
    >>> from dualkin.plot import chain_html
    >>> page = chain_html(dk.Chain.from_dh([[0, 0, 1, 0], [0, 0, 1, 0]]), [0.3, 0.5])
    >>> page.lstrip().lower().startswith("<html") or "<!doctype html>" in page.lower()
    True
    """
    try:
        import plotly.graph_objects as go
    except ImportError as exc:  # pragma: no cover - depends on the installation
        raise ImportError("interactive pages need plotly: pip install 'dualkin[plot]'") from exc
    geo = _geometry(robot, q)
    L = _scale(geo)
    fig = go.Figure()
    for k, g in enumerate(geo):
        x, y, z = g["links"].T
        fig.add_trace(go.Scatter3d(x=x, y=y, z=z, mode="lines+markers",
                                   line={"width": 6}, marker={"size": 3},
                                   name=f"links {k}"))
        xs: list[float | None] = []
        ys: list[float | None] = []
        zs: list[float | None] = []
        for o, u in zip(g["origins"], g["axes"], strict=True):
            s0, s1 = o - L * u, o + L * u
            xs += [float(s0[0]), float(s1[0]), None]
            ys += [float(s0[1]), float(s1[1]), None]
            zs += [float(s0[2]), float(s1[2]), None]
        fig.add_trace(go.Scatter3d(x=xs, y=ys, z=zs, mode="lines",
                                   line={"width": 4, "color": "black"},
                                   name=f"joint axes {k}"))
    fig.update_layout(title=title or f"{robot.name or 'chain'}: links and joint axes",
                      scene={"aspectmode": "data"})
    html: str = fig.to_html(include_plotlyjs=True, full_html=True)
    return html


def chain(robot: Any, q: Any, *, html: bool = False, title: str | None = None) -> Any:
    """The arm at ``q`` as its joint axes and links: a matplotlib Figure, or with
    ``html=True`` an interactive HTML page (a string).

    Examples
    --------
    >>> import numpy as np, dualkin as dk
    >>> type(dk.plot.chain(dk.Chain.from_dh([[0, 0, 1, 0]]), [0.2])).__name__
    'Figure'
    """
    return chain_html(robot, q, title=title) if html else chain_figure(robot, q, title=title)
