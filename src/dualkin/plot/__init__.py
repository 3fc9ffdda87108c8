"""Figures of helical axes: a 3D view of the axes and time series of angle and pitch.

matplotlib is an optional dependency (``pip install 'dualkin[plot]'``) and is
imported only inside these functions, so ``import dualkin.plot`` is cheap and works
without it.  Figures are built as :class:`matplotlib.figure.Figure` objects with an
Agg canvas attached, never through :mod:`matplotlib.pyplot`: nothing here depends
on, or changes, the interactive backend, and everything works headless.

The functions take plain arrays (directions, points, angles …), so they plot the
output of any estimator; lengths are in the units named by ``units``.

Examples
--------
>>> import numpy as np, tempfile, pathlib
>>> from dualkin.demo import simulate_joint
>>> demo = simulate_joint(n_frames=100, noise_mm=0.0)
>>> T = demo.markers.n_frames
>>> fig = helical_axes_figure(
...     times=demo.times, angle=demo.angles_deg,
...     directions=np.tile(demo.axis_direction, (T, 1)),
...     points=np.tile(demo.axis_point, (T, 1)),
...     pitch=np.full(T, demo.pitch), title="demo")
>>> out = pathlib.Path(tempfile.mkdtemp()) / "axes.png"
>>> save_figure(fig, out)
>>> out.read_bytes()[:4]
b'\\x89PNG'
"""

from __future__ import annotations

from ._common import figure_png, save_figure
from .axes import axes_figure, helical_axes_figure, plot_axes_3d, plot_axis_timeseries
from .chain import chain, chain_figure, chain_html
from .html import axes_html

__all__ = [
    "axes_figure",
    "axes_html",
    "chain",
    "chain_figure",
    "chain_html",
    "figure_png",
    "helical_axes_figure",
    "plot_axes_3d",
    "plot_axis_timeseries",
    "save_figure",
]
