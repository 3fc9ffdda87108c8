"""Figures of chains: matplotlib and the HTML view draw the links and the joint axes."""

from __future__ import annotations

import numpy as np
import pytest

import dualkin as dk
from robots import SKEWED

pytest.importorskip("matplotlib")


def test_figure_draws_links_axes_and_tip():
    from dualkin.plot import chain

    arm = dk.Chain.from_urdf(SKEWED, tip="tool")
    fig = chain(arm, np.zeros((2, 4)))
    ax = fig.axes[0]
    # per configuration: 1 link polyline + 4 joint axes + 3 tip axes
    assert len(ax.lines) == 2 * (1 + 4 + 3)
    links = ax.lines[0].get_data_3d()
    np.testing.assert_allclose(np.array(links)[:, -1], arm.fk(np.zeros(4)).translation)
    dashed = [ln for ln in ax.lines if ln.get_linestyle() == "--"]
    assert len(dashed) == 2  # the prismatic joint, in both configurations
    with pytest.raises(ValueError, match="shape"):
        chain(arm, np.zeros(3))


def test_html_view():
    pytest.importorskip("plotly")
    from dualkin.plot import chain

    page = chain(dk.Chain.from_urdf(SKEWED, tip="tool"), np.zeros(4), html=True)
    assert "plotly" in page.lower() and "joint axes" in page
