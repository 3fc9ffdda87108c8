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
DATA = Path(__file__).resolve().parents[2].parent / "shared" / "data" / "handeye"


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


def _streams(tmp_path: Path, offset: float = 0.25, scale: float = 1.0, epoch: float = 0.0
             ) -> tuple[Path, Path, dk.Displacement]:
    """Robot (50 Hz) and camera (30 Hz, cam2target) streams; camera stamps ``offset`` early;
    stamps written as ``(epoch + t) * scale`` (scale 1e9: nanoseconds)."""
    rng = np.random.default_rng(8)
    X, Z = dk.Displacement.random(rng), dk.Displacement.random(rng)
    ta = np.arange(0.0, 30.0, 0.02)
    tb = np.arange(0.1, 29.0, 1 / 30)

    def motion(t: np.ndarray) -> dk.Displacement:
        w = np.stack([0.6 * np.sin(0.5 * t), 0.5 * np.sin(0.9 * t + 1), 0.4 * np.cos(0.3 * t)], 1)
        return dk.Displacement.exp(dk.DualVector(w, 0.2 * w))

    C = X.inv() @ motion(tb).inv() @ Z
    rf = write_quat(tmp_path / "robot.csv", motion(ta), (epoch + ta) * scale)
    cf = write_quat(tmp_path / "camera.csv", C.inv(), (epoch + tb - offset) * scale)
    return rf, cf, X


def test_time_stamped_streams_are_aligned(capsys, tmp_path: Path) -> None:
    rf, cf, X = _streams(tmp_path, 0.25)       # cam2target on a clock 0.25 s early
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


# ------------------------------------------------------------ review fixes
def test_max_offset_is_a_bound(capsys, tmp_path: Path) -> None:
    """An offset outside --max-offset is an error (it came back as a number at the bound)."""
    rf, cf, _ = _streams(tmp_path, 0.25)
    assert main(["handeye", str(rf), str(cf), "--camera-pose", "cam2target",
                 "--max-offset", "0.1"]) == 2
    err = capsys.readouterr().err
    assert ERROR_LINE.match(err), err
    assert "at the bound" in err and "larger --max-offset" in err and "max_offset" not in err
    assert main(["handeye", str(rf), str(cf), "--camera-pose", "cam2target", "--every", "5",
                 "--max-offset", "0.3"]) == 0
    assert "+0.2500 s = the robot's clock" in capsys.readouterr().out


def test_max_offset_zero_means_the_clocks_agree(capsys, tmp_path: Path) -> None:
    rf, cf, X = _streams(tmp_path, 0.0)
    out = tmp_path / "c.json"
    assert main(["handeye", str(rf), str(cf), "--camera-pose", "cam2target", "--every", "5",
                 "--max-offset", "0", "-o", str(out)]) == 0
    assert "time alignment: none (--max-offset 0: the clocks agree" in capsys.readouterr().out
    doc = json.loads(out.read_text())
    assert doc["time_offset_s"] == 0.0 and doc["time_offset_std_s"] == 0.0
    Xh = dk.Displacement.from_matrix(np.array(doc["X"]["matrix"]))
    assert np.abs((Xh @ X.inv()).as_exp_coords()).max() < 1e-4


@pytest.mark.skipif(not (DATA / "robot_arm_complete_bag_color_and_ir_target_ir.csv").exists(),
                    reason="real hand-eye streams not found in ../shared/data/handeye")
def test_real_streams_max_offset(capsys) -> None:
    r = DATA / "robot_arm_complete_bag_color_and_ir_base_link_sr300_hinge.csv"
    c = DATA / "robot_arm_complete_bag_color_and_ir_target_ir.csv"
    base = ["handeye", str(r), str(c), "--camera-pose", "cam2target", "--every", "8"]
    assert main([*base, "--max-offset", "0.001"]) == 2  # the offset is -0.0177 s
    assert "at the bound" in capsys.readouterr().err
    assert main([*base, "--max-offset", "0"]) == 0
    assert "the clocks agree" in capsys.readouterr().out


def test_constant_time_column(capsys, tmp_path: Path) -> None:
    rf, cf, _ = _streams(tmp_path)
    lines = cf.read_text().splitlines()
    cf.write_text("\n".join([lines[0]] + ["5," + ln.split(",", 1)[1] for ln in lines[1:]]) + "\n")
    assert main(["handeye", str(rf), str(cf)]) == 2
    err = capsys.readouterr().err
    assert ERROR_LINE.match(err) and "the camera stream times do not increase" in err, err


def test_json_is_strict_and_labels_the_noise_pairs(capsys, tmp_path: Path, monkeypatch) -> None:
    """Non-finite numbers are null (``Infinity`` is not JSON); (robot, camera) pairs are named."""
    import dualkin.estimate as estimate

    real = estimate.align_streams

    def no_std(*a, **k):  # an offset whose standard error is unknown (inf)
        al = real(*a, **k)
        return estimate.AlignedStreams(al.offset, al.times, al.a, al.b, al.correlation,
                                       np.inf, al.dropped)

    monkeypatch.setattr(estimate, "align_streams", no_std)
    rf, cf, _ = _streams(tmp_path)
    out = tmp_path / "c.json"
    assert main(["handeye", str(rf), str(cf), "--camera-pose", "cam2target", "--every", "5",
                 "-o", str(out)]) == 0
    capsys.readouterr()

    def refuse(name: str) -> None:
        raise AssertionError(f"{name} is not JSON")

    doc = json.loads(out.read_text(), parse_constant=refuse)
    assert doc["time_offset_std_s"] is None
    assert set(doc["rotation_sigma_deg"]) == {"robot", "camera"}
    assert set(doc["translation_sigma"]) == {"robot", "camera"}
    assert doc["noise_estimated"] == {"rotation": True, "translation": True}


def test_json_ready() -> None:
    from dualkin.cli.handeye import json_ready

    doc = json_ready({"a": np.array([[1.0, np.nan]]), "b": (np.float64(np.inf), -np.inf, 2),
                      "c": np.int64(3), "d": [True, "x"]})
    assert doc == {"a": [[1.0, None]], "b": [None, None, 2], "c": 3, "d": [True, "x"]}
    json.dumps(doc, allow_nan=False)


def test_hints_use_command_line_words() -> None:
    """The library's messages carry the parameters they name (structured hints); the CLI
    writes them in option syntax, relative to the conventions in use."""
    from dualkin._hints import Hint, Hinted
    from dualkin.cli.handeye import cli_hints

    text = Hinted("check the pose conventions ",
                  Hint("conventions", "(robot: gripper2base, camera: target2cam, the setup)",
                       form="conventions"),
                  " and look for outliers (", Hint("robust", "robust=True", value=True),
                  "); with ", Hint("setup", "setup='eye-to-hand'", value="eye-to-hand"),
                  " they close")
    assert str(text) == ("check the pose conventions (robot: gripper2base, camera: target2cam, "
                         "the setup) and look for outliers (robust=True); with "
                         "setup='eye-to-hand' they close")
    assert text.spell(cli_hints()) == ("check the pose conventions (--robot-pose, "
                                       "--camera-pose, --setup) and look for outliers "
                                       "(--robust); with --setup eye-to-hand they close")
    inv = Hinted("with ", Hint("camera", "the camera poses inverted", form="inverted"),
                 " they close best; also, less well, with ",
                 Hint("robot", "the robot poses inverted", form="inverted"), ", ",
                 Hint("poses", "both inverted", form="inverted"))
    assert inv.spell(cli_hints()) == ("with --camera-pose cam2target they close best; also, "
                                      "less well, with --robot-pose base2gripper, --robot-pose "
                                      "base2gripper --camera-pose cam2target")
    # relative to the options in use: the other convention is suggested
    assert "--camera-pose target2cam" in inv.spell(cli_hints("base2gripper", "cam2target"))
    assert "--robot-pose gripper2base" in inv.spell(cli_hints("base2gripper", "cam2target"))
    # units: the library's radians are the option's degrees
    rad = Hinted(Hint("rotation_sigma", "rotation_sigma is in radians", unit="rad",
                      form="unit"))
    assert rad.spell(cli_hints()) == "--rotation-sigma is in degrees"
    # a reader's hint names the option of the file it read
    fmt = Hinted(Hint("fmt", "fmt='tum'", value="tum"), " needs 8 numbers a row")
    assert fmt.spell(cli_hints(file="camera")) == "--camera-format tum needs 8 numbers a row"


def test_library_messages_carry_their_hints() -> None:
    """What the library says is hinted where it names a parameter: the loop-closure note,
    the given-noise note (warnings and result messages alike)."""
    from dualkin._hints import Hinted

    d = simulate_hand_eye(15, seed=3)
    with pytest.warns(dk.errors.LoopClosureWarning) as rec:
        res = dk.calibrate_hand_eye(d.robot, d.camera.inv())
    msg = next(w.message.args[0] for w in rec
               if issubclass(w.category, dk.errors.LoopClosureWarning))
    assert isinstance(msg, Hinted) and {h.param for h in msg.hints} >= {"camera"}
    assert isinstance(res.messages[-1], Hinted) and "camera poses inverted" in res.messages[-1]
    with pytest.warns(dk.errors.DataWarning) as rec:
        dk.calibrate_hand_eye(d.robot, d.camera, rotation_sigma=1e-5, translation_sigma=1e-3)
    msg = next(w.message.args[0] for w in rec if issubclass(w.category, dk.errors.DataWarning))
    assert [(h.param, h.unit) for h in msg.hints] == [("rotation_sigma", "rad")]


def test_loop_closure_hint_in_command_line_words(capsys, tmp_path: Path) -> None:
    d = simulate_hand_eye(15, seed=3)
    r, c = tmp_path / "r.npy", tmp_path / "c.npy"
    np.save(r, d.robot.as_matrix())
    np.save(c, d.camera.inv().as_matrix())  # cam2target given as target2cam
    assert main(["handeye", str(r), str(c)]) == 0
    err = capsys.readouterr().err
    assert "do not close" in err and "--camera-pose cam2target" in err, err
    assert "=" not in err.replace("= ", ""), err  # no API syntax (name=value)
    assert main(["handeye", str(r), str(c), "--camera-pose", "cam2target"]) == 0
    assert "do not close" not in capsys.readouterr().err


def test_nanosecond_stamps(capsys, tmp_path: Path) -> None:
    """Epoch nanoseconds read as seconds are refused with the option that reads them."""
    rf, cf, X = _streams(tmp_path, 0.25, scale=1e9, epoch=1.7e9)
    assert main(["handeye", str(rf), str(cf), "--camera-pose", "cam2target"]) == 2
    err = capsys.readouterr().err
    assert ERROR_LINE.match(err), err
    assert "do not look like seconds" in err and "give --time-unit ns" in err
    out = tmp_path / "ns.json"
    assert main(["handeye", str(rf), str(cf), "--camera-pose", "cam2target", "--time-unit",
                 "ns", "--every", "5", "-o", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert abs(doc["time_offset_s"] - 0.25) < 2e-3
    Xh = dk.Displacement.from_matrix(np.array(doc["X"]["matrix"]))
    assert np.abs((Xh @ X.inv()).as_exp_coords()).max() < 1e-3


@pytest.mark.parametrize("scale, unit", [(1e3, "ms"), (1e6, "us")])
def test_other_time_units_are_suggested(capsys, tmp_path: Path, scale: float, unit: str) -> None:
    rf, cf, _ = _streams(tmp_path, 0.25, scale=scale, epoch=1.7e9)
    assert main(["handeye", str(rf), str(cf), "--camera-pose", "cam2target"]) == 2
    assert f"give --time-unit {unit}" in capsys.readouterr().err
    assert main(["handeye", str(rf), str(cf), "--camera-pose", "cam2target", "--every", "5",
                 "--time-unit", unit]) == 0
    assert "+0.2500 s = the robot's clock" in capsys.readouterr().out


def test_time_unit_needs_time_stamps(capsys, stations) -> None:
    _, r, c = stations
    assert main(["handeye", str(r), str(c), "--time-unit", "ns"]) == 2
    assert "--time-unit" in capsys.readouterr().err


@pytest.mark.parametrize("first", ["x0.8,-0.29,0.012,0.93,0.018,0.0099,0.354",
                                   "0.8,-0.29,0.012,0.93,0.018,0.0099,0.354x",
                                   "1 2 3 x y z w"])
def test_a_broken_first_line_is_not_a_header(capsys, tmp_path: Path, stations,
                                             first: str) -> None:
    """Only a line of names is a header; a broken data line is reported with its number."""
    d, r, _ = stations
    good = write_quat(tmp_path / "cam.csv", d.camera, header=False).read_text()
    bad = tmp_path / "bad.csv"
    bad.write_text("# comment\n" + first + "\n" + good)
    assert main(["handeye", str(r), str(bad)]) == 2
    err = capsys.readouterr().err
    assert ERROR_LINE.match(err) and "line 2" in err and "not a number" in err, err
    named = tmp_path / "named.csv"
    named.write_text("# comment\nx y z qx qy qz qw\n" + good)
    assert main(["handeye", str(r), str(named)]) == 0
    assert "15 stations" in capsys.readouterr().out


def test_read_poses_takes_only_names_as_a_header(tmp_path: Path) -> None:
    """The same rule in dualkin.io.read_poses (matrix rows), which the CLI uses too."""
    eye = ",".join(str(v) for v in np.eye(4).ravel())
    f = tmp_path / "p.csv"
    f.write_text("x" + eye + "\n" + eye + "\n")
    with pytest.raises(dk.errors.DataFileError, match=r"line 1: value 1 is 'x1\.0', not a number"):
        dk.io.read_poses(f)
    f.write_text(",".join(dk.io.poses.POSE_COLUMNS) + "\n" + eye + "\n" + eye + "\n")
    assert dk.io.read_poses(f).shape == (2, 4, 4)


def test_noise_level_hint_speaks_of_the_option(capsys, tmp_path: Path) -> None:
    """--rotation-sigma is in degrees: the library's "rotation_sigma is in radians" would
    mislead on the command line."""
    d = simulate_hand_eye(20, seed=0)
    r, c = tmp_path / "r.npy", tmp_path / "c.npy"
    np.save(r, d.robot.as_matrix())
    np.save(c, d.camera.as_matrix())
    assert main(["handeye", str(r), str(c), "--rotation-sigma", "20",
                 "--translation-sigma", "0.001"]) == 0
    err = capsys.readouterr().err
    assert "--rotation-sigma is in degrees" in err and "radians" not in err, err


def test_matrices_rounded_in_the_file_are_projected_with_a_note(capsys, tmp_path: Path) -> None:
    """4x4 rows printed with 4 or 6 decimals are rotations only to ~1e-4: they are projected
    to the nearest rotation, and the report says so; a matrix that is no rotation at all is
    an error naming the file and the pose."""
    d = simulate_hand_eye(12, seed=4)
    r, c = tmp_path / "r.txt", tmp_path / "c.txt"
    np.savetxt(r, d.robot.as_matrix().reshape(-1, 16), fmt="%.4f")
    np.savetxt(c, d.camera.as_matrix().reshape(-1, 16), fmt="%.6f")
    assert main(["handeye", str(r), str(c)]) == 0
    out = capsys.readouterr().out
    assert re.search(r"robot '.*r\.txt': 12 rotation block\(s\) orthogonal only to", out)
    assert "projected to the nearest rotations" in out
    M = d.robot.as_matrix()
    M[3, :3, :3] *= 1.01
    np.savetxt(r, M.reshape(-1, 16))
    assert main(["handeye", str(r), str(c)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert "robot" in err and "r.txt" in err and "pose 4 is not a rigid displacement" in err
