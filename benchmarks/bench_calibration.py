"""Robot calibration: dualkin's ``calibrate_chain`` against robotkinecal on the same data.

Run ``python benchmarks/bench_calibration.py --rkc-python PATH`` (about 30 s on 2 cores;
``--repeats``, ``--stations``, ``--heldout`` to change the sizes).  robotkinecal pins
numpy < 2, so it runs in its own environment, in a subprocess fed by an ``.npz`` file::

    python3 -m venv rkc-venv && rkc-venv/bin/pip install robotkinecal "numpy<2"
    python benchmarks/bench_calibration.py --rkc-python rkc-venv/bin/python

(or set ``RKC_PYTHON``).  Needs example-robot-data (the Panda's URDF).

The simulated arm: the Panda from panda_link0 to panda_hand with every joint line moved by
0.1–0.5° and 0.5–2 mm (a random twist of those sizes), encoder offsets of 0.05–0.3° and
the home pose off by the same amounts; a tracker in the robot's base frame (robotkinecal
identifies no base) with noise σ_t of 0.02–0.05 mm per axis (drawn per repeat) and, for
full poses, σ_r = σ_t / 0.1 m per axis (R ← exp(w̃) R, t ← t + e); 50 stations uniform in
the joint limits; the tool point of the position runs is (30, −20, 100) mm in the hand
frame (off the last joint's axis).  Both calibrate the same measurements of each repeat:
dualkin with the noise estimated (``calibrate_chain`` defaults), robotkinecal with its
defaults.  Reported, pooled over the repeats: the RMS error of the predicted tool position
at 200 new configurations against the true arm (held-out), the Gauss–Markov prediction of
that error (``sqrt(mean trace cal.predict_error(q_new))``), and the median CPU time of one
calibration (``time.process_time`` in each process around the calibration call only:
robotkinecal's ``set_observations`` + ``solve``, its model built beforehand; dualkin's
``calibrate_chain`` on (N, 4, 4) matrices or (N, 3) points).  Imports, model loading and
one warm-up calibration are not timed.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
import warnings
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

import dualkin as dk
from dualkin.estimate.calibration.model import adjoint

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _timing import environment, table

BASE, TIP = "panda_link0", "panda_hand"
TOOL_POINT = np.array([0.03, -0.02, 0.10])
ROT_DEG, TRANS = (0.1, 0.5), (0.5e-3, 2e-3)  # per joint line
OFFSET_DEG = (0.05, 0.3)  # encoder offsets
SIGMA_T = (0.02e-3, 0.05e-3)  # tracker noise per axis
ORIENTATION_LEVER = 0.1  # σ_r = σ_t / 0.1 m

WORKER = r'''
import contextlib, io, sys, time
import numpy as np
import roboticstoolbox as rtb
import robotkinecal
from spatialmath import SE3
from robotkinecal import SerialRobotKineCal

d = np.load(sys.argv[1])
robot = rtb.ERobot.URDF(str(d["urdf"]))
tip = str(d["tip"])
tp = d["tool_point"]
R = d["q"].shape[0]
out = {}


def calibrate(q, obs, point):
    np.random.seed(0)  # robotkinecal draws its parameter basis at random
    with contextlib.redirect_stdout(io.StringIO()):  # its rank warnings
        cal = SerialRobotKineCal(robot, tip)
        if point:
            cal.zero_conf_EE_pose = cal.zero_conf_EE_pose * SE3(tp)
        t0 = time.process_time()
        cal.set_observations(list(q), obs)
        res = cal.solve()
        t = time.process_time() - t0
    return cal, res, t


for kind in ("pose", "position"):
    point = kind == "position"
    pred, times, its = [], [], []
    for r in range(R):  # repeat 0: a warm-up, not kept
        if point:
            obs = [p.copy() for p in d["points"][r]]
        else:
            obs = [SE3(T, check=False) for T in d["poses"][r]]
        cal, res, t = calibrate(d["q"][r], obs, point)
        n = cal.N_JOINTS
        p = np.array([cal.forward_kinematics(n + 1, qq).t for qq in d["qn"][r]])
        pred.append(p)
        times.append(t)
        its.append(res.nb_iterations_executed)
    out["pred_" + kind] = np.array(pred[1:])
    out["time_" + kind] = np.array(times[1:])
    out["iter_" + kind] = np.array(its[1:])
nominal = SerialRobotKineCal(robot, tip)
out["fk_nominal"] = np.array([nominal.forward_kinematics(nominal.N_JOINTS + 1, qq).A
                              for qq in d["qn"][0]])
out["version"] = np.array(f"robotkinecal {getattr(robotkinecal, '__version__', '?')}, "
                          f"numpy {np.__version__}")
np.savez(sys.argv[2], **out)
'''


def panda_urdf() -> Path:
    for p in [*sys.path, sys.prefix]:
        cand = (Path(p) / "cmeel.prefix/share/example-robot-data/robots"
                / "panda_description/urdf/panda.urdf")
        if cand.is_file():
            return cand
    sys.exit("bench_calibration.py needs example-robot-data: pip install example-robot-data")


def trimmed_urdf(path: Path, base: str, tip: str, out: Path) -> Path:
    """The links and joints from base to tip only, without meshes (robotkinecal takes every
    joint of the model, and the Panda's fingers are prismatic)."""
    root = ET.parse(path).getroot()
    by_child = {j.find("child").get("link"): j for j in root.findall("joint")}  # type: ignore[union-attr]
    links, joints = [tip], []
    while links[-1] != base:
        j = by_child[links[-1]]
        joints.append(j)
        links.append(j.find("parent").get("link"))  # type: ignore[union-attr]
    new = ET.Element("robot", name=root.get("name", "robot"))
    for name in reversed(links):
        ET.SubElement(new, "link", name=name)
    for j in reversed(joints):
        new.append(j)
    ET.ElementTree(new).write(out)
    return out


def perturbed(chain: dk.Chain, rng: np.random.Generator) -> dk.Chain:
    """The 'real' arm: each joint line moved by a twist of the sizes above, encoder offsets,
    the home pose off (as tests/estimate/test_calibration.py's ``perturbed``)."""
    S = np.concatenate([chain.screws.real, chain.screws.dual], axis=1)
    n = S.shape[0]

    def twist() -> np.ndarray:
        a, b = rng.normal(size=3), rng.normal(size=3)
        return np.concatenate([a / np.linalg.norm(a) * np.radians(rng.uniform(*ROT_DEG)),
                               b / np.linalg.norm(b) * rng.uniform(*TRANS)])

    moved = []
    for j in range(n):
        e = twist()
        G = dk.Displacement.exp(dk.DualVector(e[:3], e[3:]))
        moved.append(adjoint(G.rotation, G.translation) @ S[j])
    S2 = np.array(moved)
    e = twist()
    M = dk.Displacement.exp(dk.DualVector(e[:3], e[3:])) @ chain.home
    off = np.radians(rng.uniform(*OFFSET_DEG, n)) * rng.choice([-1, 1], n)
    T0 = dk.Displacement.identity()
    S3 = []
    for j in range(n):  # q_real = q + offset: exp(o_j S_j) moves the later lines
        s = dk.DualVector(S2[j, :3], S2[j, 3:])
        Sj = T0 @ s
        S3.append(np.concatenate([Sj.real, Sj.dual]))
        T0 = T0 @ dk.Displacement.exp(s * off[j])
    S3a = np.array(S3)
    return dk.Chain.from_screws(dk.DualVector(S3a[:, :3], S3a[:, 3:]), T0 @ M,
                                kinds=chain.kinds)


def configurations(chain: dk.Chain, rng: np.random.Generator, n: int) -> np.ndarray:
    lo, hi = chain.limits[:, 0], chain.limits[:, 1]
    return rng.uniform(np.where(np.isfinite(lo), lo, -np.pi), np.where(np.isfinite(hi), hi, np.pi),
                       (n, chain.dof))


def simulate(nominal: dk.Chain, repeats: int, stations: int, heldout: int) -> dict:
    data: dict[str, list] = {k: [] for k in ("q", "qn", "poses", "points", "true_pose",
                                              "true_position", "before_pose",
                                              "before_position", "sigma_t")}
    for r in range(repeats + 1):  # repeat 0: the warm-up
        rng = np.random.default_rng(1000 + r)
        real = perturbed(nominal, rng)
        q, qn = configurations(nominal, rng, stations), configurations(nominal, rng, heldout)
        st = rng.uniform(*SIGMA_T)
        sr = st / ORIENTATION_LEVER
        T = real.fk(q)
        Rn = dk.Displacement.exp(dk.DualVector(rng.normal(size=(stations, 3)) * sr,
                                               np.zeros((stations, 3)))).rotation
        poses = np.zeros((stations, 4, 4))
        poses[:, :3, :3] = Rn @ T.rotation
        poses[:, :3, 3] = T.translation + rng.normal(size=(stations, 3)) * st
        poses[:, 3, 3] = 1.0
        Tn, Nn = real.fk(qn), nominal.fk(qn)
        for k, v in (("q", q), ("qn", qn), ("poses", poses),
                     ("points", T.apply(TOOL_POINT) + rng.normal(size=(stations, 3)) * st),
                     ("true_pose", Tn.translation), ("true_position", Tn.apply(TOOL_POINT)),
                     ("before_pose", Nn.translation), ("before_position", Nn.apply(TOOL_POINT)),
                     ("sigma_t", st)):
            data[k].append(v)
    return {k: np.array(v) for k, v in data.items()}


def run_dualkin(nominal: dk.Chain, data: dict) -> dict:
    out: dict[str, list] = {}
    for kind in ("pose", "position"):
        point = kind == "position"
        pred, cov, times = [], [], []
        for r in range(data["q"].shape[0]):
            q = data["q"][r]
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", dk.errors.DegenerateMotionWarning)
                t0 = time.process_time()
                if point:
                    cal = dk.calibrate_chain(nominal, q, data["points"][r], kind="position",
                                             tool=TOOL_POINT)
                else:
                    cal = dk.calibrate_chain(nominal, q, data["poses"][r])
                t = time.process_time() - t0
            T = cal.base @ cal.chain.fk(data["qn"][r])
            pred.append(T.apply(TOOL_POINT) if point else T.translation)
            cov.append(cal.predict_error(data["qn"][r]))
            times.append(t)
        out["pred_" + kind] = np.array(pred[1:])  # repeat 0: the warm-up
        out["cov_" + kind] = np.array(cov[1:])
        out["time_" + kind] = np.array(times[1:])
    return {k: np.asarray(v) for k, v in out.items()}


def run_robotkinecal(python: str, urdf: Path, data: dict) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        tmpd = Path(tmp)
        small = trimmed_urdf(urdf, BASE, TIP, tmpd / "panda_arm.urdf")
        (tmpd / "worker.py").write_text(WORKER, encoding="utf-8")
        np.savez(tmpd / "in.npz", urdf=str(small), tip=TIP, tool_point=TOOL_POINT,
                 q=data["q"], qn=data["qn"], poses=data["poses"], points=data["points"])
        proc = subprocess.run([python, "-W", "ignore", str(tmpd / "worker.py"),
                               str(tmpd / "in.npz"), str(tmpd / "out.npz")],
                              capture_output=True, text=True, env=os.environ.copy())
        if proc.returncode != 0:
            sys.exit("robotkinecal failed:\n" + proc.stderr[-3000:])
        with np.load(tmpd / "out.npz") as f:
            return {k: f[k] for k in f.files}


def rms(e: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.sum(e**2, axis=-1))))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rkc-python", default=os.environ.get("RKC_PYTHON"),
                    help="the python of an environment with robotkinecal (numpy < 2)")
    ap.add_argument("--repeats", type=int, default=20)
    ap.add_argument("--stations", type=int, default=50)
    ap.add_argument("--heldout", type=int, default=200)
    args = ap.parse_args()
    if not args.rkc_python:
        sys.exit("bench_calibration.py needs robotkinecal in its own environment: "
                 "--rkc-python PATH (or RKC_PYTHON)")
    urdf = panda_urdf()
    nominal = dk.Chain.from_urdf(urdf, base=BASE, tip=TIP)
    data = simulate(nominal, args.repeats, args.stations, args.heldout)
    ours = run_dualkin(nominal, data)
    theirs = run_robotkinecal(args.rkc_python, urdf, data)
    # the same nominal model on both sides
    fk = nominal.fk(data["qn"][0]).as_matrix()
    gap = float(np.max(np.abs(fk - theirs["fk_nominal"])))
    assert gap < 1e-9, f"the nominal models differ by {gap:.2e}"

    print(f"{environment()}; {theirs['version']} (its own environment)")
    print(f"Panda ({nominal.dof}R, {BASE} to {TIP}), {args.stations} stations, "
          f"{args.repeats} repeats, {args.heldout} held-out configurations each; tracker "
          f"noise {1e3 * data['sigma_t'][1:].min():.3f}–{1e3 * data['sigma_t'][1:].max():.3f}"
          " mm per axis; nominal models agree to "
          f"{gap:.1e}\n")
    rows = []
    for kind in ("pose", "position"):
        true = data["true_" + kind][1:]
        before = rms(data["before_" + kind][1:] - true)
        e_dk = rms(ours["pred_" + kind] - true)
        e_rk = rms(theirs["pred_" + kind] - true)
        per = [rms(ours["pred_" + kind][r] - true[r]) / rms(theirs["pred_" + kind][r] - true[r])
               for r in range(true.shape[0])]
        dev = float(np.max(np.abs(np.subtract(per, 1))))
        gm = float(np.sqrt(np.mean(np.trace(ours["cov_" + kind], axis1=-2, axis2=-1))))
        t_dk, t_rk = np.median(ours["time_" + kind]), np.median(theirs["time_" + kind])
        rows.append([
            "full poses" if kind == "pose" else "positions", f"{1e3 * before:.2f}",
            f"{1e3 * e_dk:.4f}", f"{1e3 * e_rk:.4f}", f"**{e_dk / e_rk:.4f}×**",
            f"{min(per):.4f}–{max(per):.4f} (max deviation {dev:.1e})",
            f"{1e3 * gm:.4f}", f"**{e_dk / gm:.3f}**",
            f"{1e3 * t_dk:.1f}", f"{1e3 * t_rk:.0f}", f"**{t_dk / t_rk:.3f}×**",
            f"{int(np.median(theirs['iter_' + kind]))}"])
    print(table(["measured", "before (mm)", "dualkin held-out RMS (mm)",
                 "robotkinecal (mm)", "dualkin / robotkinecal", "per repeat",
                 "Gauss–Markov prediction (mm)", "dualkin / prediction",
                 "dualkin CPU (ms)", "robotkinecal CPU (ms)", "CPU ratio",
                 "robotkinecal iterations"], rows))


if __name__ == "__main__":
    main()
