"""Regenerate the figures committed under docs/figures/ (run from the repository root).

    python docs/figures/make_figures.py

helical-axis.png   the "what is a helical axis" figure of the README
axes-png.png       dualkin axes --plot out.png on the simulated recording (finite axes)
axes-isa.png       the same with --method isa (instantaneous axes)
axes-none.png      a figure without any valid axis (its title says why)
axes-html.png      dualkin axes --plot out.html, screenshot of headless Chromium
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1] / "src"))

import dualkin as dk  # noqa: E402
from dualkin.cli import main  # noqa: E402


def helical_axis(out: Path) -> None:
    from matplotlib.figure import Figure

    # a displacement: 100° about a tilted line, with a slide of 0.6 along it
    s = dk.Screw.from_point_direction([0.4, -0.2, 0.0], [0.25, 0.1, 1.0], np.radians(100), 0.6)
    R = dk.Displacement.from_screw(s)
    body = np.array([[1.3, 0.0, 0.0], [1.9, 0.1, 0.05], [1.4, 0.55, 0.0], [1.35, 0.05, 0.45]])
    edges = [0, 1, 2, 0, 3, 1, 3, 2]
    t = np.linspace(0.0, 1.0, 80)
    paths = R.power(t)[:, None].apply(body)
    fig = Figure(figsize=(6.4, 5.6), dpi=110)
    ax = fig.add_subplot(projection="3d")
    ax.plot(*body[edges].T, color="C0", lw=2.2, label="body before")
    ax.plot(*R.apply(body)[edges].T, color="C2", lw=2.2, label="body after")
    for j in range(len(body)):
        ax.plot(*paths[:, j].T, color="0.55", lw=0.9, ls="--",
                label="screw motion (helices)" if j == 0 else None)
    u = s.direction
    axis = s.point + np.linspace(-0.7, 1.9, 2)[:, None] * u
    ax.plot(*axis.T, color="C3", lw=3.0, label="helical (screw) axis")
    # the rotation: the perpendicular from the axis to one vertex, before and after
    p0, p1 = body[0], R.apply(body[0])
    foot0 = s.point + float((p0 - s.point) @ u) * u
    foot1 = foot0 + s.translation * u
    ax.plot(*np.stack([foot0, p0]).T, color="C0", lw=1.2)
    ax.plot(*np.stack([foot1, p1]).T, color="C2", lw=1.2)
    turn = dk.Displacement.from_screw(
        dk.Screw.from_point_direction(foot1, u, np.radians(np.linspace(0, 100, 30)), 0.0))
    arc = turn.apply(foot1 + 0.55 * (p0 - foot0))
    ax.plot(*arc.T, color="k", lw=1.5)
    ax.text(*(arc[12] + [0.05, 0.05, 0.08]), "α", fontsize=13)
    # the slide: from the foot before to the foot after, drawn beside the axis
    side = np.cross(u, [0.0, 0.0, 1.0]) + np.cross(u, [1.0, 0.0, 0.0])
    side = 0.12 * side / np.linalg.norm(side)
    ax.plot(*np.stack([foot0 + side, foot1 + side]).T, color="k", lw=2.0)
    ax.text(*(0.5 * (foot0 + foot1) + 2.2 * side), "d", fontsize=13)
    ax.set_xlabel("x"), ax.set_ylabel("y"), ax.set_zlabel("z")
    ax.set_box_aspect((1.0, 1.0, 1.0))
    ax.view_init(elev=22, azim=-58)
    ax.legend(loc="upper left", fontsize="small")
    ax.set_title("rotation α about one line, slide d along it")
    fig.savefig(out)


def cli_figures(tmp: Path) -> None:
    rec = tmp / "arm.c3d"
    assert main(["demo", "--no-plot", "--bootstrap", "2", "--save", str(rec)]) == 0
    common = [str(rec), "--segment", "ForearmR*", "--reference", "ArmR*", "--bootstrap", "0",
              "--force"]
    assert main(["axes", *common, "--plot", str(HERE / "axes-png.png")]) == 0
    assert main(["axes", *common, "--method", "isa", "--plot", str(HERE / "axes-isa.png")]) == 0
    assert main(["axes", *common, "--min-angle", "170", "--plot",
                 str(HERE / "axes-none.png")]) == 0
    page = tmp / "arm.html"
    assert main(["axes", *common, "--plot", str(page)]) == 0
    browser = next((shutil.which(b) for b in ("chromium", "chromium-browser", "google-chrome")
                    if shutil.which(b)), None)
    if browser is None:
        print("no Chromium: axes-html.png not regenerated")
        return
    subprocess.run([browser, "--headless", "--no-sandbox", "--disable-gpu",
                    "--disable-background-networking", "--disable-component-update",
                    "--disable-sync", "--no-first-run", f"--user-data-dir={tmp / 'profile'}",
                    f"--screenshot={HERE / 'axes-html.png'}", "--window-size=1200,900",
                    "--virtual-time-budget=15000", page.as_uri()],
                   check=True, capture_output=True, timeout=120)


if __name__ == "__main__":
    helical_axis(HERE / "helical-axis.png")
    with tempfile.TemporaryDirectory() as d:
        cli_figures(Path(d))
    print("figures written to", HERE)
