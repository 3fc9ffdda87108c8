"""Regenerate the figures committed under docs/figures/ (run from the repository root).

    python docs/figures/make_figures.py

helical-axis.png   the "what is a helical axis" figure of the README
axes-png.png       dualkin axes --plot out.png on the simulated recording (finite axes)
axes-isa.png       the same with --kind isa (instantaneous axes)
axes-none.png      a figure without any valid axis (its title says why)
axes-html.png      dualkin axes --plot out.html, screenshot of headless Chromium
handeye-real.png   the real robot arm + camera pair (../shared/data/handeye, not part of the
                   repository: skipped without it): clock offset, loop residuals, X with bounds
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
    assert main(["axes", *common, "--kind", "isa", "--plot", str(HERE / "axes-isa.png")]) == 0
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


def handeye_real(out: Path) -> None:
    """Clock alignment, loop residuals and X with 95 % bounds on the ETH ASL pair."""
    import warnings

    from matplotlib.figure import Figure

    data = HERE.parents[2] / "shared" / "data" / "handeye"
    names = ("robot_arm_complete_bag_color_and_ir_base_link_sr300_hinge.csv",
             "robot_arm_complete_bag_color_and_ir_target_ir.csv")
    if not all((data / n).exists() for n in names):
        print(f"no {data}: handeye-real.png not regenerated")
        return

    def load(path: Path) -> tuple[np.ndarray, dk.Displacement]:
        rows = np.loadtxt(path, delimiter=",")   # t x y z qx qy qz qw
        return rows[:, 0], dk.Displacement.from_quaternion_translation(
            rows[:, 4:8], rows[:, 1:4], scalar_first=False)

    ta, H = load(data / names[0])
    tb, E = load(data / names[1])
    al = dk.align_streams(ta, H, tb, E)
    G, C = al.a, al.b.inv()                      # the camera file holds cam2target
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = dk.calibrate_hand_eye(G, C, robust=True)
        n = len(G)
        parts = {"all (robust=True)": res}
        for label, sl in (("first half", slice(0, n // 2)), ("second half", slice(n // 2, n)),
                          ("even", slice(0, n, 2)), ("odd", slice(1, n, 2))):
            parts[label] = dk.calibrate_hand_eye(G[sl], C[sl])

    def speed(t: np.ndarray, P: dk.Displacement) -> tuple[np.ndarray, np.ndarray]:
        k = max(1, round(0.1 / float(np.median(np.diff(t)))))   # over about 0.1 s
        rel = P[:-k].inv() @ P[k:]
        w = np.linalg.norm(np.asarray(rel.as_exp_coords())[:, :3], axis=1) / (t[k:] - t[:-k])
        return 0.5 * (t[k:] + t[:-k]), np.degrees(w)

    fig = Figure(figsize=(9.0, 9.0), dpi=100)
    t0 = ta[0]
    ax = fig.add_subplot(3, 1, 1)
    x, y = speed(ta, H)
    ax.plot(x - t0, y, lw=0.8, label="robot (hand in base, 50 Hz)")
    x, y = speed(tb + al.offset, E)
    ax.plot(x - t0, y, lw=0.8, alpha=0.8, label=f"camera (≈30 Hz), its stamps {1e3 * al.offset:+.1f} ms")
    ax.set_ylabel("angular speed (deg/s)")
    ax.set_title(f"clock offset {1e3 * al.offset:.1f} ± {1e3 * al.offset_std:.1f} ms "
                 f"(angular-speed correlation {al.correlation:.3f})")
    ax.legend(loc="upper right", fontsize=8)
    ax = fig.add_subplot(3, 1, 2)
    tt = al.times - t0
    inl = res.inliers
    ax.plot(tt[inl], np.degrees(res.rotation_residuals[inl]), ".", ms=2, label="rotation (deg)")
    ax.plot(tt[inl], 1e3 * res.translation_residuals[inl] / 10, ".", ms=2,
            label="translation (cm)")
    ax.plot(tt[~inl], np.degrees(res.rotation_residuals[~inl]), "x", ms=4, color="C3",
            label=f"left out by robust=True ({int((~inl).sum())} of {n})")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("loop residual")
    ax.set_title("station loop residuals Z⁻¹ Gᵢ X Cᵢ")
    ax.legend(loc="upper right", fontsize=8)
    ax = fig.add_subplot(3, 1, 3)
    labels = list(parts)
    for k in range(3):
        for j, label in enumerate(labels):
            r = parts[label]
            _, tb95 = r.bounds()
            ax.errorbar(4 * k + j * 0.6, 1e3 * np.asarray(r.X.translation)[k], 1e3 * tb95[k],
                        fmt="o", color=f"C{j}", capsize=3, label=label if k == 0 else None)
    ax.set_xticks([4 * k + 1.2 for k in range(3)], ["x", "y", "z"])
    ax.set_ylabel("X translation (mm)")
    ax.set_title("X (cam2gripper) with 95 % bounds: all stations and parts calibrated alone")
    ax.legend(loc="upper right", fontsize=8, ncol=5)
    fig.tight_layout()
    fig.savefig(out)


if __name__ == "__main__":
    helical_axis(HERE / "helical-axis.png")
    handeye_real(HERE / "handeye-real.png")
    with tempfile.TemporaryDirectory() as d:
        cli_figures(Path(d))
    print("figures written to", HERE)
