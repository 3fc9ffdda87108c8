"""``dualkin robot``: the chain printed, --fk and --ik streamed on files, atomic outputs,
one-line errors for hostile URDFs and bad tables."""

from __future__ import annotations

import csv

import numpy as np
import pytest

import dualkin as dk
from dualkin.cli import main
from robots import SKEWED, random_q

TREE = SKEWED  # a tree: the tip must be named


@pytest.fixture
def urdf(tmp_path):
    p = tmp_path / "skewed.urdf"
    p.write_text(SKEWED)
    return p


def _run(argv, capsys):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def test_prints_the_chain(urdf, capsys):
    code, out, err = _run(["robot", urdf, "--tip", "tool"], capsys)
    assert code == 0 and err == ""
    assert "base -> tool, 4 joint variables" in out
    for name in ("j1", "j2", "j3", "j4", "prismatic", "continuous", "tip at home"):
        assert name in out
    code, _, err = _run(["robot", urdf], capsys)
    assert code == 2 and "tip is ambiguous" in err and err.count("\n") == 1
    assert err.endswith("give --tip\n")  # the option, not the library's keyword


def test_fk_then_ik_round_trip(urdf, tmp_path, capsys, rng):
    chain = dk.Chain.from_urdf(SKEWED, tip="tool")
    lo = np.where(np.isfinite(chain.limits[:, 0]), chain.limits[:, 0], -3)
    hi = np.where(np.isfinite(chain.limits[:, 1]), chain.limits[:, 1], 3)
    q = lo + (hi - lo) * rng.random((30, 4))
    qf = tmp_path / "q.csv"
    # a header of joint names in another order reorders the columns
    cols = ["j3", "j1", "j4", "j2"]
    idx = [chain.joint_names.index(c) for c in cols]
    np.savetxt(qf, q[:, idx], delimiter=",", header=",".join(cols), comments="")
    poses = tmp_path / "poses.csv"
    code, out, err = _run(["robot", urdf, "--tip", "tool", "--fk", qf, "-o", poses], capsys)
    assert code == 0 and err == "", err  # within the limits: no warning
    assert "wrote 30 poses" in out
    rows = list(csv.DictReader(poses.open()))
    T = np.array([[float(r[f"t{k // 4}{k % 4}"]) for k in range(16)] for r in rows])
    np.testing.assert_allclose(T.reshape(-1, 4, 4), chain.fk(q).as_matrix(), atol=1e-15)
    np.testing.assert_array_equal(dk.io.read_poses(poses), T.reshape(-1, 4, 4))  # a pose file
    qs = tmp_path / "qs.csv"
    code, out, err = _run(["robot", urdf, "--tip", "tool", "--ik", poses, "-o", qs], capsys)
    assert code == 0, err
    sol = list(csv.DictReader(qs.open()))
    assert len(sol) == 30 and all(r["success"] == "true" for r in sol)
    qq = np.array([[float(r[n]) for n in chain.joint_names] for r in sol])
    np.testing.assert_allclose(chain.fk(qq).translation, chain.fk(q).translation, atol=1e-4)
    # never over an existing output without --force
    code, _, err = _run(["robot", urdf, "--tip", "tool", "--ik", poses, "-o", qs], capsys)
    assert code == 2 and "exists" in err
    code, _, err = _run(["robot", urdf, "--tip", "tool", "--ik", poses, "-o", qs, "--force"],
                        capsys)
    assert code == 0


def test_unreachable_and_missing_rows(urdf, tmp_path, capsys):
    poses = tmp_path / "p.csv"
    far = "1,0,0,50, 0,1,0,0, 0,0,1,0\n"
    poses.write_text("# targets\n" + far + "nan,0,0,0, 0,1,0,0, 0,0,1,0\n")
    qs = tmp_path / "q.csv"
    code, out, err = _run(["robot", urdf, "--tip", "tool", "--ik", poses, "-o", qs], capsys)
    assert code == 0, err
    assert "2 configurations (0 converged, 2 not)" in out
    assert err == ("dualkin: warning: 2 of 2 targets did not converge within the tolerances: "
                   "their rows have success false and a reason\n")
    rows = list(csv.DictReader(qs.open()))
    assert rows[0]["success"] == "false" and "not converged" in rows[0]["reason"]
    assert rows[1]["reason"] == "target has non-finite entries"
    # the --ik table goes back into --fk: its joint columns are read, the text ones skipped
    # (a reason with commas is quoted, one with blanks is not)
    back = tmp_path / "back.csv"
    code, out, err = _run(["robot", urdf, "--tip", "tool", "--fk", qs, "-o", back], capsys)
    assert code == 0, err
    chain = dk.Chain.from_urdf(SKEWED, tip="tool")
    q = np.array([[float(r[n]) for n in chain.joint_names] for r in rows])
    T = np.loadtxt(back, delimiter=",", skiprows=1).reshape(-1, 4, 4)
    np.testing.assert_array_equal(T[0], chain.fk(q[0]).as_matrix())
    assert np.isnan(T[1, :3]).all()


def test_fk_outside_the_limits_says_so(urdf, tmp_path, capsys):
    chain = dk.Chain.from_urdf(SKEWED, tip="tool")
    q = np.zeros((3, chain.dof))
    j = int(np.flatnonzero(np.isfinite(chain.limits[:, 1]))[0])
    q[1, j] = chain.limits[j, 1] + 0.5
    qf = tmp_path / "q.csv"
    np.savetxt(qf, q, delimiter=",", header=",".join(chain.joint_names), comments="")
    out = tmp_path / "p.csv"
    code, _, err = _run(["robot", urdf, "--tip", "tool", "--fk", qf, "-o", out], capsys)
    assert code == 0 and out.exists()
    assert err.count("\n") == 1 and err.startswith(
        "dualkin: warning: 1 of 3 configurations are outside the joint limits (the first: "
        f"configuration 1, {chain.joint_names[j]} = {q[1, j]:g} not in ")


def test_picked_columns_name_a_bad_cell(urdf, tmp_path, capsys):
    qf = tmp_path / "q.csv"
    qf.write_text("time,j1,j2,j3,j4,note\n0,0.1,0.1,0.1,0.1,\"a, b\"\n1,0.1,x,0.1,0.1,c d\n")
    code, _, err = _run(["robot", urdf, "--tip", "tool", "--fk", qf, "-o",
                         tmp_path / "o.csv"], capsys)
    assert code == 2 and "line 3: column j2 is 'x', not a number" in err
    assert err.count("\n") == 1 and not (tmp_path / "o.csv").exists()


def test_bad_tables_leave_no_output(urdf, tmp_path, capsys):
    qf = tmp_path / "q.csv"
    out = tmp_path / "poses.csv"
    good = "0.1,0.1,0.1,0.1\n" * 5000
    for text, match in [(good + "0.1,0.1,0.1\n", "line 5001: 3 values, expected 4"),
                        ("0.1,0.2\n", "2 values a row, expected 4"),
                        (good + "0.1,x,0.1,0.1\n", "line 5001"),
                        ("a,b,c,d\n0,0,0,0\n", "the header has no column"),
                        ("", "holds no rows"),
                        ("1" * 70000 + "\n", "longer than")]:
        qf.write_text(text)
        code, _, err = _run(["robot", urdf, "--tip", "tool", "--fk", qf, "-o", out], capsys)
        assert code == 2 and match in err and err.count("\n") == 1, (match, err)
        assert not out.exists()
    code, _, err = _run(["robot", urdf, "--tip", "tool", "--fk", qf], capsys)
    assert code == 2 and "need -o" in err
    code, _, err = _run(["robot", urdf, "--tip", "tool", "--fk", tmp_path / "none.csv", "-o",
                         out], capsys)
    assert code == 2 and "cannot read" in err


@pytest.mark.parametrize(("text", "match"), [
    ('<?xml version="1.0"?><!DOCTYPE r [<!ENTITY a "aaaa">]><robot name="&a;"/>', "DOCTYPE"),
    ('<robot name="r"><link name="a"/><link name="b"/><joint name="j" type="revolute">'
     '<parent link="a"/><child link="b"/><axis xyz="0 0 0"/></joint></robot>', "zero axis"),
    ('<robot name="r"><link name="a"/><link name="b"/><joint name="j" type="revolute">'
     '<parent link="x"/><child link="b"/></joint></robot>', "not defined"),
    ('<robot name="r"><link name="a"/><link name="b"/><joint name="j" type="fixed">'
     '<parent link="a"/><child link="b"/><origin xyz="nan 0 0"/></joint></robot>',
     "non-finite"),
    ('<robot name="r"><link name="a"/><link name="b"/>'
     '<joint name="j1" type="revolute"><parent link="a"/><child link="b"/></joint>'
     '<joint name="j2" type="revolute"><parent link="b"/><child link="a"/></joint></robot>',
     "cycle"),
])
def test_hostile_urdfs_are_one_line_errors(tmp_path, capsys, text, match):
    p = tmp_path / "bad.urdf"
    p.write_text(text)
    code, _, err = _run(["robot", p], capsys)
    assert code == 2 and match in err and err.count("\n") == 1 and err.startswith("dualkin: ")


def test_huge_urdf_is_refused_before_reading(tmp_path, capsys):
    p = tmp_path / "huge.urdf"
    with p.open("wb") as fh:
        fh.truncate(1 << 30)  # sparse
    code, _, err = _run(["robot", p], capsys)
    assert code == 2 and "more than the limit" in err


def test_a_variable_off_the_path_is_listed(tmp_path, capsys):
    p = tmp_path / "gripper.urdf"
    p.write_text('<robot name="g"><link name="a"/><link name="b"/><link name="c"/>'
                 '<joint name="left" type="prismatic"><parent link="a"/><child link="b"/>'
                 '<axis xyz="0 1 0"/><limit lower="0" upper="0.04"/></joint>'
                 '<joint name="right" type="prismatic"><parent link="a"/><child link="c"/>'
                 '<axis xyz="0 -1 0"/><limit lower="0" upper="0.04"/>'
                 '<mimic joint="left"/></joint></robot>')
    code, out, err = _run(["robot", p, "--tip", "c"], capsys)
    assert code == 0, err
    assert "a -> c, 1 joint variable" in out
    assert "right" in out and "mimic" in out
    assert "left" in out and "off the path" in out
    assert "= 1 × left" in out  # the rule of the mimic joint


def test_long_joint_names_and_mimic_rules_are_printed_whole(tmp_path, capsys):
    long = "gripper_right_inner_single_joint_of_a_long_name"
    p = tmp_path / "g.urdf"
    p.write_text('<robot name="g"><link name="a"/><link name="b"/><link name="c"/>'
                 f'<joint name="{long}_src" type="revolute"><parent link="a"/><child link="b"/>'
                 '<axis xyz="0 0 1"/><limit lower="-1" upper="1"/></joint>'
                 f'<joint name="{long}" type="revolute"><parent link="a"/><child link="c"/>'
                 '<axis xyz="1 0 0"/><limit lower="-1" upper="1"/>'
                 f'<mimic joint="{long}_src" multiplier="-0.5" offset="0.25"/></joint></robot>')
    code, out, err = _run(["robot", p, "--tip", "c"], capsys)
    assert code == 0, err
    assert f"  {long} " in out and f"  {long}_src " in out
    assert f"= -0.5 × {long}_src + 0.25" in out


def test_a_bad_target_or_a_doubled_column_is_named(urdf, tmp_path, capsys):
    poses = tmp_path / "p.csv"
    poses.write_text("1,0,0,0, 0,1,0,0, 0,0,1,0\n2,0,0,0, 0,1,0,0, 0,0,1,0\n")
    code, out, err = _run(["robot", urdf, "--tip", "tool", "--ik", poses, "-o",
                           tmp_path / "q.csv"], capsys)
    assert code == 2 and out == "" and err.count("\n") == 1, err
    assert "target 1 (data row 2): not a rotation" in err and "batch index" not in err
    assert not (tmp_path / "q.csv").exists()
    qf = tmp_path / "q2.csv"
    qf.write_text("j1,j2,j1,j3,j4\n0,0,0,0,0\n")
    code, _, err = _run(["robot", urdf, "--tip", "tool", "--fk", qf, "-o", tmp_path / "o.csv"],
                        capsys)
    assert code == 2 and "the header names column j1 2 times" in err


def test_npy_inputs(urdf, tmp_path, capsys, rng):
    chain = dk.Chain.from_urdf(SKEWED, tip="tool")
    lo = np.where(np.isfinite(chain.limits[:, 0]), chain.limits[:, 0], -3)
    hi = np.where(np.isfinite(chain.limits[:, 1]), chain.limits[:, 1], 3)
    q = lo + (hi - lo) * rng.random((7, chain.dof))  # within the limits: reachable
    qn = tmp_path / "q.npy"
    np.save(qn, q)
    code, _, err = _run(["robot", urdf, "--tip", "tool", "--fk", qn, "-o", tmp_path / "p.csv"],
                        capsys)
    assert code == 0, err
    T = np.loadtxt(tmp_path / "p.csv", delimiter=",", skiprows=1).reshape(-1, 4, 4)
    np.testing.assert_array_equal(T, chain.fk(q).as_matrix())
    pn = tmp_path / "p.npy"
    np.save(pn, chain.fk(q).as_matrix())
    code, _, err = _run(["robot", urdf, "--tip", "tool", "--ik", pn, "-o", tmp_path / "q.csv"],
                        capsys)
    assert code == 0, err
    rows = list(csv.DictReader((tmp_path / "q.csv").open()))
    assert len(rows) == 7 and all(r["success"] == "true" for r in rows)
    np.save(qn, q[:, :2])  # the wrong width, a pickle: one-line errors, no output
    code, _, err = _run(["robot", urdf, "--tip", "tool", "--fk", qn, "-o", tmp_path / "x.csv"],
                        capsys)
    assert code == 2 and "expected an array of shape (T, 4) or (4,), got (7, 2)" in err
    np.save(qn, np.array([{"a": 1}], dtype=object), allow_pickle=True)
    code, _, err = _run(["robot", urdf, "--tip", "tool", "--fk", qn, "-o", tmp_path / "x.csv"],
                        capsys)
    assert code == 2 and "must be numbers" in err and err.count("\n") == 1
    assert not (tmp_path / "x.csv").exists()


@pytest.mark.parametrize("joint", ["success", "index", "reason"])
def test_a_joint_named_like_an_ik_column_keeps_its_column(tmp_path, capsys, joint):
    """A joint named ``success`` lost its column of the --ik table to the flags (``index``:
    the row numbers lost theirs); the table's own column is then ``ik_success``, …"""
    text = SKEWED.replace('name="j4"', f'name="{joint}"')
    p = tmp_path / "r.urdf"
    p.write_text(text)
    chain = dk.Chain.from_urdf(text, tip="tool")
    q = np.array([[0.3, 0.1, -0.4, 0.5], [-1.0, 0.2, 1.1, -0.3]])
    qf, poses, qs = tmp_path / "q.csv", tmp_path / "poses.csv", tmp_path / "qs.csv"
    np.savetxt(qf, q, delimiter=",")
    assert _run(["robot", p, "--tip", "tool", "--fk", qf, "-o", poses], capsys)[0] == 0
    code, _, err = _run(["robot", p, "--tip", "tool", "--ik", poses, "-o", qs], capsys)
    assert code == 0 and err == "", err
    rows = list(csv.DictReader(qs.open()))
    header = list(rows[0])
    assert len(set(header)) == len(header) and f"ik_{joint}" in header
    sol = np.array([[float(r[n]) for n in chain.joint_names] for r in rows])
    reached = chain.fk(sol)
    assert np.all(np.linalg.norm(reached.translation - chain.fk(q).translation, axis=-1) < 1e-4)
    assert [r["ik_index" if joint == "index" else "index"] for r in rows] == ["0", "1"]
    assert all(r["ik_success" if joint == "success" else "success"] == "true" for r in rows)
    back = tmp_path / "back.csv"  # the table goes back into --fk as it is
    assert _run(["robot", p, "--tip", "tool", "--fk", qs, "-o", back], capsys)[0] == 0


def test_quaternion_and_tum_pose_files(urdf, tmp_path, capsys):
    """--fk --pose-format quat writes x y z qx qy qz qw; --ik reads it (by its header, or
    headerless by its width: 7 quat, 8 tum with the time kept in the table); bad
    quaternions and tum for --fk are one-line errors."""
    chain = dk.Chain.from_urdf(SKEWED, tip="tool")
    q = random_q(chain, np.random.default_rng(4), (5,))
    qf = tmp_path / "q.csv"
    qf.write_text(",".join(chain.joint_names) + "\n"
                  + "\n".join(",".join(repr(float(x)) for x in r) for r in q) + "\n")
    pq = tmp_path / "pq.csv"
    code, _, err = _run(["robot", urdf, "--tip", "tool", "--fk", qf, "-o", pq,
                         "--pose-format", "quat"], capsys)
    assert code == 0, err
    lines = pq.read_text().splitlines()
    assert lines[0] == "x,y,z,qx,qy,qz,qw"
    vals = np.array([[float(c) for c in ln.split(",")] for ln in lines[1:]])
    T = chain.fk(q)
    quat, xyz = T.as_quaternion_translation(scalar_first=False)
    np.testing.assert_allclose(vals, np.concatenate([xyz, quat], axis=1), atol=1e-15)
    tum = tmp_path / "tum.txt"  # headerless, blank-separated, a time column first
    tum.write_text("\n".join(f"{0.1 * k:.1f} " + " ".join(repr(float(x)) for x in r)
                             for k, r in enumerate(vals)) + "\n")
    for src, fmt in ((pq, "auto"), (tum, "auto"), (tum, "tum")):
        out = tmp_path / f"sol_{src.stem}_{fmt}.csv"
        code, _, err = _run(["robot", urdf, "--tip", "tool", "--ik", src, "-o", out,
                             "--pose-format", fmt], capsys)
        assert code == 0, err
        header = out.read_text().splitlines()[0].split(",")
        assert ("t" in header) == (src is tum)
        rows = [ln.split(",") for ln in out.read_text().splitlines()[1:]]
        sol = np.array([[float(r[header.index(n)]) for n in chain.joint_names] for r in rows])
        assert all(r[header.index("success")] == "true" for r in rows)
        assert chain.fk(sol).allclose(T, atol=1e-9)  # polished solutions
        if src is tum:
            np.testing.assert_allclose([float(r[header.index("t")]) for r in rows],
                                       0.1 * np.arange(5))
    code, _, err = _run(["robot", urdf, "--tip", "tool", "--fk", qf, "-o", tmp_path / "x.csv",
                         "--pose-format", "tum"], capsys)
    assert code == 2 and "no time stamps" in err and err.count("\n") == 1
    bad = tmp_path / "bad.csv"
    bad.write_text("1,2,3,0,0,0,3\n")
    code, _, err = _run(["robot", urdf, "--tip", "tool", "--ik", bad, "-o", tmp_path / "y.csv"],
                        capsys)
    assert code == 2 and "target 0 (data row 1)" in err and "unit quaternion" in err
    assert not (tmp_path / "y.csv").exists()
    code, _, err = _run(["robot", urdf, "--tip", "tool", "--ik", pq, "-o", tmp_path / "z.csv",
                         "--pose-format", "matrix"], capsys)
    assert code == 2 and "no column t00" in err


def test_a_quaternion_row_with_nan_is_a_failed_row_not_the_end(urdf, tmp_path, capsys):
    """A TUM or quaternion row with a NaN (a tracker's lost frame) is a row that says "target
    has non-finite entries", as a NaN matrix row is; the run used to stop at it ('not a
    position and a unit quaternion (norm nan)') and wrote nothing."""
    chain = dk.Chain.from_urdf(SKEWED, tip="tool")
    q = random_q(chain, np.random.default_rng(5), (2,))
    quat, xyz = chain.fk(q).as_quaternion_translation(scalar_first=False)
    good = [" ".join(repr(float(x)) for x in (*p, *r)) for p, r in zip(xyz, quat, strict=True)]
    tum = tmp_path / "tum.txt"
    tum.write_text(f"0.0 {good[0]}\n0.1 nan nan nan nan nan nan nan\n"
                   f"0.2 0 0 0 0 0 0 nan\n0.3 {good[1]}\n")
    out = tmp_path / "sol.csv"
    code, text, err = _run(["robot", urdf, "--tip", "tool", "--ik", tum, "-o", out], capsys)
    assert code == 0, err
    assert "4 configurations (2 converged, 2 not)" in text
    rows = list(csv.DictReader(out.open()))
    assert [r["t"] for r in rows] == ["0.0", "0.1", "0.2", "0.3"]
    assert [r["success"] for r in rows] == ["true", "false", "false", "true"]
    assert rows[1]["reason"] == rows[2]["reason"] == "target has non-finite entries"
    assert all(r[n] == "nan" for r in rows[1:3] for n in chain.joint_names)
    sol = np.array([[float(rows[i][n]) for n in chain.joint_names] for i in (0, 3)])
    assert chain.fk(sol).allclose(chain.fk(q), atol=1e-9)
    # a finite row that is not a unit quaternion is still an error naming it
    tum.write_text(f"0.0 {good[0]}\n0.1 1 2 3 0 0 0 0.2\n")
    code, _, err = _run(["robot", urdf, "--tip", "tool", "--ik", tum, "-o", out, "--force"],
                        capsys)
    assert code == 2 and "target 1 (data row 2)" in err and "norm 0.2" in err


@pytest.mark.parametrize("header", ["timestamp,TX,TY,TZ,QX,QY,QZ,QW", "Time x y z qx qy qz qw",
                                    "stamp;tx;ty;tz;qx;qy;qz;qw"])
def test_pose_headers_in_any_case_with_aliases(urdf, tmp_path, capsys, header):
    """Headers name the pose columns in any case, tx ty tz for x y z, time / timestamp /
    stamp for t: the time is kept in the table, never dropped."""
    chain = dk.Chain.from_urdf(SKEWED, tip="tool")
    q = random_q(chain, np.random.default_rng(6), (3,))
    quat, xyz = chain.fk(q).as_quaternion_translation(scalar_first=False)
    sep = "," if "," in header else (";" if ";" in header else " ")
    f = tmp_path / "poses.txt"
    f.write_text(header + "\n" + "\n".join(
        sep.join(repr(float(v)) for v in [0.5 * k, *xyz[k], *quat[k]]) for k in range(3)) + "\n")
    out = tmp_path / "q.csv"
    code, _, err = _run(["robot", urdf, "--tip", "tool", "--ik", f, "-o", out], capsys)
    assert code == 0, err
    head = out.read_text().splitlines()[0].split(",")
    rows = [ln.split(",") for ln in out.read_text().splitlines()[1:]]
    assert head[:2] == ["index", "t"]
    np.testing.assert_allclose([float(r[1]) for r in rows], [0.0, 0.5, 1.0])
    sol = np.array([[float(r[head.index(n)]) for n in chain.joint_names] for r in rows])
    assert chain.fk(sol).allclose(chain.fk(q), atol=1e-9)
