"""``dualkin handeye ROBOT CAMERA``: file formats, conventions, outputs, errors."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

import dualkin as dk
from dualkin.cli import main
from dualkin.demo import simulate_hand_eye

ERROR_LINE = re.compile(r"^dualkin: error: \S.*\n\Z")
DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "handeye"


def write_quat(path: Path, P: dk.Displacement, t: np.ndarray | None = None,
               header: bool = True) -> Path:
    q, xyz = P.as_quaternion_translation(scalar_first=False)
    cols = [xyz, q] if t is None else [t[:, None], xyz, q]
    rows = np.concatenate(cols, axis=1)
    head = ("t,x,y,z,qx,qy,qz,qw\n" if t is not None else "x,y,z,qx,qy,qz,qw\n") if header else ""
    path.write_text(head + "\n".join(",".join(repr(float(v)) for v in r) for r in rows) + "\n")
    return path


@pytest.fixture
def stations(tmp_path: Path):
    d = simulate_hand_eye(15, seed=3)
    r, c = tmp_path / "robot.npy", tmp_path / "camera.npy"
    np.save(r, d.robot.as_matrix())
    np.save(c, d.camera.as_matrix())
    return d, r, c


def test_npy_report(capsys, stations) -> None:
    d, r, c = stations
    assert main(["handeye", str(r), str(c)]) == 0
    out = capsys.readouterr().out
    for needle in ("X = camera in gripper (cam2gripper)", "Z = target in base", "95 %",
                   "loop residuals", "every direction of X and Z is determined"):
        assert needle in out
    res = dk.calibrate_hand_eye(d.robot, d.camera)
    t = np.asarray(res.X.translation)
    assert f"({t[0]:.5f}, {t[1]:.5f}, {t[2]:.5f})" in out


def test_json_output_atomic_and_force(capsys, stations, tmp_path: Path) -> None:
    d, r, c = stations
    out = tmp_path / "calib.json"
    assert main(["handeye", str(r), str(c), "-o", str(out), "--units", "m"]) == 0
    doc = json.loads(out.read_text())
    assert doc["setup"] == "eye-in-hand" and doc["X"]["is"] == "cam2gripper"
    X = dk.Displacement.from_matrix(np.array(doc["X"]["matrix"]))
    assert np.abs((X @ d.X.inv()).as_exp_coords()).max() < 0.05
    assert np.array(doc["X"]["covariance"]).shape == (6, 6)
    assert len(doc["inliers"]) == 15 and doc["degenerate"] is False
    capsys.readouterr()
    assert main(["handeye", str(r), str(c), "-o", str(out)]) == 2
    assert "exists" in capsys.readouterr().err
    assert main(["handeye", str(r), str(c), "-o", str(out), "--force"]) == 0
    assert not list(tmp_path.glob("*.tmp*"))


def test_quaternion_and_matrix_text_formats(capsys, tmp_path: Path) -> None:
    d = simulate_hand_eye(12, seed=4)
    rq = write_quat(tmp_path / "robot.csv", d.robot)
    cm = tmp_path / "camera.txt"
    dk.io.write_poses(cm, d.camera.as_matrix())
    assert main(["handeye", str(rq), str(cm)]) == 0
    a = capsys.readouterr().out
    np.save(tmp_path / "r.npy", d.robot.as_matrix())
    assert main(["handeye", str(tmp_path / "r.npy"), str(cm), "--camera-format", "matrix"]) == 0
    b = capsys.readouterr().out
    grab = re.compile(r"translation\s+\(([^)]*)\)")
    assert grab.search(a).group(1) == grab.search(b).group(1)  # type: ignore[union-attr]


def test_inverse_conventions_and_eye_to_hand(capsys, tmp_path: Path) -> None:
    d = simulate_hand_eye(12, setup="eye-to-hand", seed=5)
    r, c = tmp_path / "base2gripper.npy", tmp_path / "cam2target.npy"
    np.save(r, d.robot.inv().as_matrix())
    np.save(c, d.camera.inv().as_matrix())
    out = tmp_path / "e2h.json"
    assert main(["handeye", str(r), str(c), "--setup", "eye-to-hand", "--robot-pose",
                 "base2gripper", "--camera-pose", "cam2target", "-o", str(out)]) == 0
    assert "camera in base (cam2base)" in capsys.readouterr().out
    doc = json.loads(out.read_text())
    X = dk.Displacement.from_matrix(np.array(doc["X"]["matrix"]))
    assert doc["X"]["is"] == "cam2base"
    assert np.abs((X @ d.X.inv()).as_exp_coords()).max() < 0.05


def test_robust_and_sigmas(capsys, tmp_path: Path) -> None:
    d = simulate_hand_eye(25, outliers=0.2, seed=6)
    r, c = tmp_path / "r.npy", tmp_path / "c.npy"
    np.save(r, d.robot.as_matrix())
    np.save(c, d.camera.as_matrix())
    assert main(["handeye", str(r), str(c), "--robust", "--rotation-sigma", "0.5",
                 "--translation-sigma", "0.001"]) == 0
    out = capsys.readouterr().out
    assert "outliers (" in out and "noise per axis (given)" in out


def test_planar_motion_in_plain_words(capsys, tmp_path: Path) -> None:
    d = simulate_hand_eye(20, kind="planar", seed=7)
    r, c = tmp_path / "r.npy", tmp_path / "c.npy"
    np.save(r, d.robot.as_matrix())
    np.save(c, d.camera.as_matrix())
    assert main(["handeye", str(r), str(c)]) == 0
    out = capsys.readouterr().out
    assert "degenerate motions:" in out and "not determined" in out and "parallel" in out


def test_time_stamped_streams_are_aligned(capsys, tmp_path: Path) -> None:
    rng = np.random.default_rng(8)
    X, Z = dk.Displacement.random(rng), dk.Displacement.random(rng)
    ta = np.arange(0.0, 30.0, 0.02)
    tb = np.arange(0.1, 29.0, 1 / 30)

    def motion(t: np.ndarray) -> dk.Displacement:
        w = np.stack([0.6 * np.sin(0.5 * t), 0.5 * np.sin(0.9 * t + 1), 0.4 * np.cos(0.3 * t)], 1)
        return dk.Displacement.exp(dk.DualVector(w, 0.2 * w))

    C = X.inv() @ motion(tb).inv() @ Z
    rf = write_quat(tmp_path / "robot.csv", motion(ta), ta)
    cf = write_quat(tmp_path / "camera.csv", C.inv(), tb - 0.25)  # cam2target, other clock
    out = tmp_path / "s.json"
    assert main(["handeye", str(rf), str(cf), "--camera-pose", "cam2target", "--every", "5",
                 "-o", str(out)]) == 0
    text = capsys.readouterr().out
    assert "time alignment" in text
    doc = json.loads(out.read_text())
    assert abs(doc["time_offset_s"] - 0.25) < 1e-3
    Xh = dk.Displacement.from_matrix(np.array(doc["X"]["matrix"]))
    assert np.abs((Xh @ X.inv()).as_exp_coords()).max() < 1e-4


@pytest.mark.skipif(not (DATA / "robot_arm_complete_bag_color_and_ir_target_ir.csv").exists(),
                    reason="real hand-eye streams not found in ../shared/data/handeye")
def test_real_streams(capsys) -> None:
    r = DATA / "robot_arm_complete_bag_color_and_ir_base_link_sr300_hinge.csv"
    c = DATA / "robot_arm_complete_bag_color_and_ir_target_ir.csv"
    assert main(["handeye", str(r), str(c), "--camera-pose", "cam2target", "--every", "4"]) == 0
    out = capsys.readouterr().out
    assert "time alignment" in out and "cam2gripper" in out


@pytest.mark.parametrize("content, needle", [
    ("1,2,3\n4,5,6\n", "rows of 3 numbers"),
    ("x,y\n1,2,3,0,0,0,1\nfoo,1,2,3,4,5,6\n", "not a number"),
    ("1,2,3,0,0,0,1\n1,2,3,0,0,0\n", "numbers but earlier"),
    ("1,2,3,0,0,0,0\n", "unit quaternion"),
    ("", "empty"),
    ("# only a comment\n", "no poses"),
])
def test_bad_files_one_line(capsys, tmp_path: Path, stations, content: str, needle: str) -> None:
    _, r, _ = stations
    bad = tmp_path / "bad.csv"
    bad.write_text(content)
    assert main(["handeye", str(r), str(bad)]) == 2
    err = capsys.readouterr().err
    assert ERROR_LINE.match(err) and needle in err


def test_other_errors(capsys, stations, tmp_path: Path) -> None:
    d, r, c = stations
    np.save(tmp_path / "short.npy", d.camera.as_matrix()[:10])
    cases = [
        (["handeye", str(r), str(tmp_path / "short.npy")], "same stations"),
        (["handeye", str(r), str(tmp_path / "missing.npy")], "no such file"),
        (["handeye", str(r), str(c), "-o", str(tmp_path / "x.csv")], ".json"),
        (["handeye", str(r), str(tmp_path / "x.dat")], "unknown pose file type"),
    ]
    ts = write_quat(tmp_path / "ts.csv", d.camera, np.arange(15.0))
    cases.append((["handeye", str(r), str(ts)], "time-stamped"))
    for argv, needle in cases:
        assert main(argv) == 2, argv
        err = capsys.readouterr().err
        assert ERROR_LINE.match(err) and needle in err, err


def test_replayed_rows_are_sorted_and_exact_duplicates_dropped(capsys, tmp_path: Path) -> None:
    """Streams replayed from a bag repeat earlier rows: sorted, duplicates dropped, said."""
    rng = np.random.default_rng(9)
    X, Z = dk.Displacement.random(rng), dk.Displacement.random(rng)
    ta = np.arange(0.0, 20.0, 0.02)
    tb = np.arange(0.1, 19.0, 1 / 30)

    def motion(t: np.ndarray) -> dk.Displacement:
        w = np.stack([0.6 * np.sin(0.5 * t), 0.5 * np.sin(0.9 * t + 1), 0.4 * np.cos(0.3 * t)], 1)
        return dk.Displacement.exp(dk.DualVector(w, 0.2 * w))

    order = np.r_[np.arange(500), np.arange(480, 500), np.arange(500, ta.size)]  # 20 repeated
    rf = write_quat(tmp_path / "robot.csv", motion(ta[order]), ta[order])
    cf = write_quat(tmp_path / "camera.csv", X.inv() @ motion(tb).inv() @ Z, tb)
    assert main(["handeye", str(rf), str(cf), "--every", "5"]) == 0
    text = capsys.readouterr().out
    assert "1 time step(s) go backwards; rows sorted by time and 20 exact duplicate row(s) " \
           "dropped" in text
    assert "do not close" not in text


def test_stream_options_need_time_stamps(capsys, stations) -> None:
    _, r, c = stations
    assert main(["handeye", str(r), str(c), "--every", "3"]) == 2
    err = capsys.readouterr().err
    assert ERROR_LINE.match(err) and "time-stamped" in err
