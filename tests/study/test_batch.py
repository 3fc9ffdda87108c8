"""``dualkin batch`` and :func:`dualkin.batch_axes`: a study at once.

The study is generated here (``studyfiles.make_study``): 24 simulated elbows with known axes (one
axis per subject, in S01..S04 sub-folders, TRC files and one C3D per subject, written by
``dualkin.io.write_trc``/``write_c3d``) plus truncated (TRC and C3D), empty, label-less,
one-frame, wrong-label and binary files.  Recordings are short
(120 frames) and the bootstrap small (3 replicates), so the whole module runs in seconds.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import dualkin as dk
from cli_helpers import _assert_one_line_error, _run
from dualkin import study as S
from dualkin.cli import main
from dualkin.study import executors, inputs, trials
from studyfiles import SUBJECT_AXES, make_study, write_bad_files

SEG, REF = ["--segment", "ForearmR*"], ["--reference", "ArmR*"]
N_BOOT = 3
ROOT = Path(__file__).resolve().parents[2]


def _has(module: str) -> bool:
    try:
        __import__(module)
    except ImportError:
        return False
    return True


def same_rows(a, b, skip=("elapsed_s",)) -> None:
    """Two tables have the same rows (NaN equals NaN), except the ``skip`` columns."""
    assert a.columns == b.columns
    assert len(a) == len(b)
    for ra, rb in zip(a, b, strict=True):
        for c in a.columns:
            if c in skip:
                continue
            va, vb = ra[c], rb[c]
            if isinstance(va, float) and isinstance(vb, float) and math.isnan(va):
                assert math.isnan(vb), (ra["file"], c, va, vb)
            else:
                assert va == vb, (ra["file"], c, va, vb)


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    """The study folder, its good trials (with true axes) and its bad files."""
    root = tmp_path_factory.mktemp("study")
    good = make_study(root / "data")
    bad = write_bad_files(root / "data" / "bad")
    return root, good, bad


@pytest.fixture(scope="module")
def serial(study, tmp_path_factory):
    """One run of ``dualkin batch`` over the study, in this process (``--workers 1``)."""
    root, _, _ = study
    out = tmp_path_factory.mktemp("out") / "study.csv"
    argv = ["batch", str(root / "data"), *SEG, *REF, "--bootstrap", str(N_BOOT),
            "--workers", "1", "-o", str(out)]
    code = main(argv)
    return code, out, S.BatchTable.read(out)


# --------------------------------------------------------------------- the acceptance test
def test_every_row_equals_dualkin_axes(serial, study, tmp_path, capsys) -> None:
    """Each good trial's row equals ``dualkin axes -o trial.json --seed SEED`` to 1e-12; each
    bad file's row has the one line ``dualkin axes`` prints; the batch exits 1."""
    code, _, table = serial
    _, good, bad = study
    capsys.readouterr()
    assert code == 1
    assert len(table) == len(good) + len(bad) >= 20 + 7
    assert table.n_ok == len(good) and table.n_failed == len(bad)
    for k, row in enumerate(table):
        out = tmp_path / f"t{k}.json"
        rc = main(["axes", row["file"], *SEG, *REF, "--bootstrap", str(N_BOOT),
                   "--seed", str(row["seed"]), "-o", str(out)])
        err = capsys.readouterr().err
        if row["status"] == "ok":
            assert rc == 0, err
            m = json.loads(out.read_text())["meta"]["mean_axis"]
            got = [row[f"direction_{c}"] for c in "xyz"] + [row[f"point_{c}"] for c in "xyz"]
            np.testing.assert_allclose(got, m["direction"] + m["point"], rtol=0, atol=1e-12)
            assert abs(row["angular_spread_deg"] - m["angular_spread_deg"]) <= 1e-12
            assert abs(row["distance_spread"] - m["distance_spread"]) <= 1e-12
            assert row["axes_in_mean"] == m["n"]
            u = m["uncertainty"]
            for c in ("direction_rms_deg", "direction_95_deg", "position_rms", "position_95"):
                assert abs(row[c] - u[c]) <= 1e-12, c
            assert row["replicates"] == u["replicates"] == N_BOOT
            assert row["error"] == ""
        else:
            assert rc == 2
            assert err == f"dualkin: error: {row['error']}\n"
            assert row["frames"] is None and math.isnan(row["direction_x"])


def test_bad_files_have_error_rows(serial, study) -> None:
    _, _, table = serial
    _, _, bad = study
    by_file = {Path(r["file"]).name: r for r in table}
    needles = {"truncated": "cut short", "empty": "empty", "labelless": "names no markers",
               "one_frame": "1 frame(s) selected", "wrong_labels": "ForearmR*",
               "garbage": "binary", "truncated_c3d": "c3d"}
    for key, path in bad.items():
        r = by_file[path.name]
        assert r["status"] == "error" and needles[key] in r["error"], (key, r["error"])


def test_known_axes_recovered(serial, study) -> None:
    _, _, table = serial
    _, good, _ = study
    rows = {Path(r["file"]): r for r in table}
    for g in good:
        r = rows[g.path]
        d = np.array([r[f"direction_{c}"] for c in "xyz"])
        ang = np.degrees(np.arccos(min(1.0, abs(float(d @ g.direction)))))
        assert ang < 1.5, (g.path, ang)
        assert r["frames"] == 120 and r["valid_axes"] > 80 and r["rate"] == 100.0
        assert r["trial"] == f"{g.subject}/{g.path.name}"


def test_table_metadata_states_units_and_frame(serial) -> None:
    _, out, table = serial
    side = json.loads(Path(str(out) + ".json").read_text())
    assert side == table.meta
    assert side["units"] == "mm" and side["angles"] == "degrees"
    assert "reference segment" in side["frame"]
    assert side["columns"]["point_x"]["unit"] == "mm"
    assert side["columns"]["pitch_median"]["unit"] == "mm/rad"
    assert side["columns"]["direction_95_deg"]["unit"] == "deg"
    assert side["options"]["bootstrap"] == N_BOOT and side["options"]["min_angle_deg"] == 5.0
    assert side["runs"][-1]["computed"] == len(table) and side["runs"][-1]["complete"]


def test_docs_describe_every_column() -> None:
    text = (ROOT / "docs" / "batch.md").read_text()
    missing = [c for c in S.COLUMNS if f"`{c}`" not in text]
    assert not missing, missing


def test_help_states_units_frame_and_columns(capsys) -> None:
    assert main(["batch", "--help"]) == 0
    text = " ".join(capsys.readouterr().out.split())
    for needle in ("--units (mm by default", "angles in degrees", "reference segment frame",
                   "direction_x", "angular_spread_deg", "status 1", "--resume", "--scheduler",
                   "sidecar"):
        assert needle in text, needle


# --------------------------------------------------------------------- parallel and Dask
def test_two_workers_give_the_same_table(serial, study) -> None:
    root, _, _ = study
    t2 = dk.batch_axes(root / "data", "ForearmR*", "ArmR*", bootstrap=N_BOOT, workers=2)
    same_rows(serial[2], t2)
    assert t2.meta["runs"][-1]["executor"] == "processes"


def test_order_of_inputs_does_not_matter(serial, study) -> None:
    """Seeds come from the names, so a reversed list of files gives the same rows."""
    _, _, table = serial
    files = [r["file"] for r in table][::-1]
    t = dk.batch_axes(files[:6], "ForearmR*", "ArmR*", bootstrap=N_BOOT, workers=1)
    rows = {r["file"]: r for r in table}
    for r in t:
        ref = rows[r["file"]]
        assert r["seed"] == S.trial_seed(r["trial"])
        for c in ("direction_x", "direction_rms_deg", "position_95"):
            assert r[c] == ref[c] or (math.isnan(r[c]) and math.isnan(ref[c]))


@pytest.fixture(scope="module")
def dask_cluster():
    """A Dask LocalCluster in this process (2 workers of 1 thread: no ports, quick to start)."""
    distributed = pytest.importorskip("distributed", reason="the Dask tests need distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster:
        yield cluster


def test_dask_local_cluster_gives_the_same_table(serial, study, dask_cluster, tmp_path,
                                                 capsys) -> None:
    import distributed

    root, _, _ = study
    with distributed.Client(dask_cluster) as client:
        t = dk.batch_axes(root / "data", "ForearmR*", "ArmR*", bootstrap=N_BOOT, client=client)
    same_rows(serial[2], t)
    assert t.meta["runs"][-1]["executor"] == "dask"
    out = tmp_path / "dask.json"
    code = main(["batch", str(root / "data"), *SEG, *REF, "--bootstrap", str(N_BOOT),
                 "--scheduler", dask_cluster.scheduler_address, "-o", str(out)])
    assert code == 1
    assert "dask" in capsys.readouterr().out
    same_rows(serial[2], S.BatchTable.read(out))


def test_a_failing_dask_task_is_an_error_row(study, dask_cluster, monkeypatch) -> None:
    import distributed

    def boom(trial, opts):
        raise RuntimeError("the worker fell over\nsecond line")

    monkeypatch.setattr(executors, "run_trial", boom)
    root, _, _ = study
    with distributed.Client(dask_cluster) as client:
        t = dk.batch_axes(root / "data" / "S01", "ForearmR*", "ArmR*", client=client)
    assert t.n_failed == len(t) == 6
    assert {r["error"] for r in t} == {"dask worker failed: RuntimeError: the worker fell over"}


def test_a_dead_worker_process_message() -> None:
    from concurrent.futures.process import BrokenProcessPool

    rec = trials.failure(BrokenProcessPool("A child process terminated abruptly"), "worker process")
    assert rec["status"] == "error"
    assert rec["error"] == ("worker process failed: BrokenProcessPool: A child process "
                            "terminated abruptly")


def test_scheduler_without_distributed(study, tmp_path, capsys, monkeypatch) -> None:
    monkeypatch.setitem(sys.modules, "distributed", None)
    root, _, _ = study
    code = main(["batch", str(root / "data"), *SEG, "--scheduler", "tcp://127.0.0.1:1",
                 "-o", str(tmp_path / "x.csv")])
    assert code == 2
    assert capsys.readouterr().err == ("dualkin: error: --scheduler needs dask.distributed: "
                                       "pip install 'dualkin[dask]'\n")


# --------------------------------------------------------------------- resume, chunks, Ctrl-C
def _copy_subjects(src: Path, dst: Path, subjects) -> None:
    for s in subjects:
        shutil.copytree(src / s, dst / s)


def test_resume_recomputes_only_new_and_failed(study, tmp_path, capsys) -> None:
    root, _, _ = study
    data = tmp_path / "data"
    _copy_subjects(root / "data", data, ["S01", "S02"])
    (data / "S02" / "broken.trc").write_text("PathFileType\n")
    out = tmp_path / "study.csv"
    argv = ["batch", str(data), *SEG, *REF, "--bootstrap", "2", "-o", str(out), "--workers", "1"]
    assert main(argv) == 1
    first = S.BatchTable.read(out)
    assert (first.n_ok, first.n_failed) == (12, 1)
    _copy_subjects(root / "data", data, ["S03"])
    (data / "S02" / "broken.trc").unlink()
    dk.io.write_trc(data / "S02" / "broken.trc",
                    dk.io.MarkerData(["ArmR1"], np.ones((3, 1, 3)), 100.0, "mm"))
    capsys.readouterr()
    assert main([*argv, "--resume"]) == 1  # broken.trc is still bad (one marker only)
    text = capsys.readouterr().out
    assert "computed 7, reused 12" in text
    second = S.BatchTable.read(out)
    assert second.computed == 7 and second.reused == 12
    assert len(second) == 19
    old = {r["file"]: r for r in first}
    for r in second:
        if r["file"] in old and old[r["file"]]["status"] == "ok":
            assert r["run"] == 1
            assert dict(r) == dict(old[r["file"]])  # reused exactly, timing included
        else:
            assert r["run"] == 2
    assert [r["run"] for r in second].count(2) == 7
    assert second.meta["runs"][0]["computed"] == 13
    # a third resume has nothing new to compute but the failed trial
    assert main([*argv, "--resume"]) == 1
    third = S.BatchTable.read(out)
    assert third.computed == 1 and third.reused == 18
    # removed files are dropped, and the report says so
    shutil.rmtree(data / "S03")
    capsys.readouterr()
    main([*argv, "--resume"])
    assert "dropped 6 rows" in capsys.readouterr().out
    assert len(S.BatchTable.read(out)) == 13


def test_resume_refuses_other_options(study, tmp_path, capsys) -> None:
    root, _, _ = study
    out = tmp_path / "study.json"
    files = [str(root / "data" / "S01" / f"elbow_{k}.trc") for k in (2, 3)]
    assert main(["batch", *files, *SEG, *REF, "-o", str(out), "--workers", "1"]) == 0
    capsys.readouterr()
    assert main(["batch", *files, *SEG, *REF, "-o", str(out), "--resume",
                 "--min-angle", "10"]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"dualkin: error: cannot resume '{out}': it was made with "
                          "min_angle_deg = 5.0, this run asks 10.0")
    assert main(["batch", *files, *SEG, *REF, "-o", str(out)]) == 2
    assert "use --force to overwrite or --resume" in capsys.readouterr().err


def test_table_is_rewritten_after_each_chunk(study, tmp_path, monkeypatch) -> None:
    root, _, _ = study
    sizes = []
    real = S.BatchTable.write

    def spy(self, path, *, force=False):
        sizes.append(len(self))
        real(self, path, force=force)
        assert len(S.BatchTable.read(path)) == len(self)

    monkeypatch.setattr(S.BatchTable, "write", spy)
    dk.batch_axes(root / "data" / "S01", "ForearmR*", "ArmR*", workers=1, chunk=2,
                  output=tmp_path / "t.parquet" if _has("pyarrow") else tmp_path / "t.csv")
    assert sizes == [2, 4, 6, 6]


def test_ctrl_c_leaves_a_valid_table_and_resume_finishes(study, tmp_path, monkeypatch) -> None:
    root, _, _ = study
    out = tmp_path / "t.csv"
    real, calls = executors.run_trial, []

    def interrupt_at_the_fifth(trial, opts):
        calls.append(trial.file)
        if len(calls) == 5:
            raise KeyboardInterrupt
        return real(trial, opts)

    monkeypatch.setattr(executors, "run_trial", interrupt_at_the_fifth)
    with pytest.raises(S.BatchInterrupted) as info:
        dk.batch_axes(root / "data" / "S01", "ForearmR*", "ArmR*", workers=1, chunk=3,
                      output=out)
    assert len(info.value.table) == 4
    on_disk = S.BatchTable.read(out)
    same_rows(on_disk, info.value.table, skip=())
    assert not on_disk.meta["runs"][-1]["complete"]
    monkeypatch.setattr(executors, "run_trial", real)
    t = dk.batch_axes(root / "data" / "S01", "ForearmR*", "ArmR*", workers=1, output=out,
                      resume=True)
    assert (t.computed, t.reused, len(t)) == (2, 4, 6)
    assert t.meta["runs"][-1]["complete"]


@pytest.mark.skipif(os.name != "posix", reason="sends SIGINT to a process group")
def test_sigint_to_a_parallel_batch(study, tmp_path) -> None:
    """A real Ctrl-C (SIGINT to the whole process group) during a 2-worker batch: exit 130,
    a valid table of the trials done, and a hint to resume."""
    root, _, _ = study
    out = tmp_path / "t.csv"
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"))
    cmd = [sys.executable, "-m", "dualkin", "batch", str(root / "data"), *SEG, *REF,
           "--bootstrap", "40", "--workers", "2", "--chunk", "2", "-o", str(out)]
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, start_new_session=True)
    deadline = time.monotonic() + 60
    while not out.exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    assert out.exists(), proc.communicate()
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "--resume" in err and "Traceback" not in err
    t = S.BatchTable.read(out)
    assert 2 <= len(t) < 30
    assert all(r["status"] in ("ok", "error") for r in t)


_POOL_RACE = """
import sys, time
import concurrent.futures.process as cfp
from concurrent.futures import ProcessPoolExecutor

def slow_wakeup(self):  # Python < 3.12's unlocked check-then-write, its gap made wide
    if not self._closed:
        time.sleep(0.5)
        self._writer.send_bytes(b"")

if __name__ == "__main__":
    from dualkin.study import executors as E
    Pool = E.Pool
    cfp._ThreadWakeup.wakeup = slow_wakeup
    runner = Pool.__new__(Pool)
    runner.pool = ProcessPoolExecutor(max_workers=2, mp_context=E._pool_context(),
                                      initializer=E._init_worker)
    runner.futures = {runner.pool.submit(time.sleep, 60): i for i in range(4)}
    time.sleep(1.0)  # the workers run their trials
    runner.close(True)
"""


def test_an_interrupted_pool_is_closed_before_the_interpreter_exits(tmp_path) -> None:
    """The cause of the rare "Bad file descriptor" traceback after Ctrl-C: the executor's
    manager thread, left running by shutdown(wait=False), closed its wake-up pipe while the
    interpreter's exit wrote to it.  With the write slowed down the race is certain; the pool
    must be closed (and its manager thread joined) before the process exits."""
    script = tmp_path / "race.py"
    script.write_text(_POOL_RACE)
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"))
    t0 = time.monotonic()
    r = subprocess.run([sys.executable, str(script)], env=env, capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 0 and r.stderr == "", r.stderr
    assert time.monotonic() - t0 < 30  # the workers' trials were stopped, not waited for


# --------------------------------------------------------------------- manifest and summary
def _manifest(study) -> Path:
    """A manifest in the study's folder: subject and condition columns, one segment override."""
    root, good, _ = study
    tmp_path = root
    lines = ["subject,file,condition,segment"]
    for g in good:
        rel = os.path.relpath(g.path, tmp_path)
        lines.append(f"{g.subject},{rel},{'fast' if g.path.stem.endswith('1') else 'slow'},")
    # an S03 recording filed under S01: an outlier within S01
    s03 = next(g for g in good if g.subject == "S03" and g.path.suffix == ".trc")
    lines.append(f"S01,{os.path.relpath(s03.path, tmp_path)},odd,ForearmR1 ForearmR2 ForearmR3")
    lines.append("S09,missing.trc,slow,")
    path = tmp_path / "trials.csv"
    path.write_text("\n".join(lines) + "\n")
    return path


def test_manifest_columns_overrides_and_summary(study, tmp_path, capsys) -> None:
    man = _manifest(study)
    out = tmp_path / "study.json"
    code = main(["batch", "--manifest", str(man), *SEG, *REF, "-o", str(out), "--workers", "1",
                 "--summary", "--group-by", "subject"])
    text = capsys.readouterr().out
    assert code == 1
    t = S.BatchTable.read(out)
    assert t.columns[:4] == ("file", "trial", "subject", "condition")
    odd = [r for r in t if r["condition"] == "odd"]
    assert len(odd) == 1 and odd[0]["segment"] == "ForearmR1 ForearmR2 ForearmR3"
    assert odd[0]["status"] == "ok" and odd[0]["trial"].startswith("data/S03/")
    missing = next(r for r in t if r["subject"] == "S09")
    assert missing["status"] == "error" and "no such file" in missing["error"]
    groups = {g.value: g for g in t.groups("subject")}
    assert list(groups) == ["S01", "S02", "S03", "S04", "S09"]
    for subject, axis in SUBJECT_AXES.items():
        g = groups[subject]
        truth = study[1][[x.subject for x in study[1]].index(subject)].direction
        ang = np.degrees(np.arccos(min(1.0, abs(float(g.direction @ truth)))))
        assert ang < 1.0, (subject, ang)
        assert 0 < g.angular_dispersion_deg < 1.0
        assert axis is not None
    s01 = groups["S01"]
    assert [name for name, _ in s01.outliers] == [odd[0]["trial"]]
    assert s01.outliers[0][1] > 5.0 and s01.n_used == 6 and s01.n_trials == 7
    assert all(not g.outliers for k, g in groups.items() if k != "S01")
    assert groups["S09"].n_ok == 0 and "no mean axis" in groups["S09"].line()
    assert "subject = S01: 7 trials, 7 ok; mean direction (" in text
    assert f"  outlier: {odd[0]['trial']} (" in text


@pytest.mark.parametrize(("content", "needle"), [
    ("name,segment\na.trc,X\n", "has no 'file' column"),
    ("file,status\na.trc,1\n", "'status' is an output column"),
    ("file\na.trc\na.trc\n", "line 3 repeats line 2"),
    ("file,file\na.trc,b.trc\n", "repeated columns file"),
    ("", "the file is empty"),
    ("# only a comment\n", "it is empty"),
    ("file\n", "names no trial"),
    ("file\na.trc,x\n", "line 2 has 2 cells"),
])
def test_manifest_errors(tmp_path, capsys, content, needle) -> None:
    man = tmp_path / "m.csv"
    man.write_text(content)
    code = main(["batch", "--manifest", str(man), *SEG, "-o", str(tmp_path / "o.csv")])
    err = capsys.readouterr().err
    assert code == 2 and needle in err and err.count("\n") == 1, err


def test_summary_of_the_whole_study(serial) -> None:
    _, _, table = serial
    (g,) = table.groups()
    assert g.by is None and g.n_trials == len(table) and g.n_ok == table.n_ok
    assert g.line().startswith("all trials: ")
    with pytest.raises(KeyError, match="no column 'subject'"):
        table.groups("subject")


# --------------------------------------------------------------------- inputs
def test_inputs_directories_globs_and_files(study, tmp_path) -> None:
    root, _, _ = study
    d = tmp_path / "d"
    _copy_subjects(root / "data", d, ["S02"])
    (d / "S02" / "notes.txt").write_text("x")
    (d / "S02" / "table.csv").write_text("x")
    (d / ".hidden").mkdir()
    shutil.copy(d / "S02" / "elbow_2.trc", d / ".hidden" / "elbow_2.trc")
    shutil.copy(d / "S02" / "elbow_2.trc", d / "S02" / ".elbow_9.trc")
    trials, _ = inputs.collect_trials([d], None, ("F*",), None, S.KNOWN_EXTENSIONS, 0)
    names = [t.trial for t in trials]
    assert names == sorted(names) and all(n.startswith("S02/elbow_") for n in names)
    assert len(names) == 6  # not the .txt, .csv or hidden files
    # a pattern, the same files again (dropped), a missing file (kept: it gets an error row)
    trials, _ = inputs.collect_trials([str(d / "**" / "elbow_[23].trc"), d, d / "nope.trc"], None,
                                  ("F*",), None, S.KNOWN_EXTENSIONS, 0)
    assert [t.trial for t in trials][:2] == ["S02/elbow_2.trc", "S02/elbow_3.trc"]
    assert len(trials) == 7 and trials[-1].trial == "nope.trc"
    with pytest.raises(ValueError, match="no file matches"):
        inputs.collect_trials([str(d / "*.c3d")], None, ("F*",), None, S.KNOWN_EXTENSIONS, 0)
    with pytest.raises(ValueError, match=r"directory .*nodir/' does not exist"):
        inputs.collect_trials([str(tmp_path / "nodir") + "/"], None, ("F*",), None,
                          S.KNOWN_EXTENSIONS, 0)
    (tmp_path / "empty").mkdir()
    with pytest.raises(ValueError, match=r"holds no \.c3d or \.trc file"):
        inputs.collect_trials([tmp_path / "empty"], None, ("F*",), None, S.KNOWN_EXTENSIONS, 0)


@pytest.mark.parametrize(("argv", "needle"), [
    (["batch", "-o", "x.csv", *SEG], "give marker files, directories or patterns"),
    (["batch", "-o", "x.csv", "--segment", "F*", "--reference", "A*", "data/"],
     "'data/' was taken as a --reference value; put the inputs before --reference"),
    (["batch", "d", *SEG, "-o", "x.txt"], "use a .csv or .json or .parquet file name"),
    (["batch", "d", *SEG, "-o", "x.csv", "--workers", "2", "--scheduler", "tcp://a:1"],
     "--workers and --scheduler exclude each other"),
    (["batch", "d", *SEG, "-o", "x.csv", "--group-by", "subject"],
     "--group-by subject: no such text column"),
    (["batch", "d", *SEG, "-o", "x.csv", "--workers", "0"], "expected a whole number >= 1"),
    (["batch", "d", *SEG, "-o", "x.csv", "--bootstrap", "1"], "0 (off) or at least 2"),
])
def test_usage_errors(tmp_path, capsys, monkeypatch, argv, needle) -> None:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "d").mkdir()
    code = main(argv)
    err = capsys.readouterr().err
    assert code == 2 and needle in err and err.count("\n") == 1, err


def test_nothing_to_analyse(tmp_path, capsys) -> None:
    (tmp_path / "empty").mkdir()
    assert main(["batch", str(tmp_path / "empty"), *SEG, "-o", str(tmp_path / "o.csv")]) == 2
    assert "holds no .c3d or .trc file" in capsys.readouterr().err
    assert not (tmp_path / "o.csv").exists()


def test_a_directory_scan_leaves_out_the_table_and_the_manifest(study, tmp_path) -> None:
    """With --ext csv the table, its sidecar and the manifest in the scanned folder are not
    taken for (Vicon CSV) recordings."""
    root, _, _ = study
    d = tmp_path / "d"
    _copy_subjects(root / "data", d, ["S02"])
    (d / "trials.csv").write_text("file\nS02/elbow_2.trc\n")
    kw = {"extensions": ("trc", "csv"), "output": d / "study.csv", "workers": 1}
    t = dk.batch_axes(d, "ForearmR*", "ArmR*", manifest=d / "trials.csv", **kw)
    assert len(t) == 5 and t.n_failed == 0  # the manifest's trial, then the other 4 .trc
    t = dk.batch_axes(d, "ForearmR*", "ArmR*", manifest=d / "trials.csv", resume=True, **kw)
    assert len(t) == 5 and t.computed == 0


def test_table_not_written_over_an_input(tmp_path, capsys) -> None:
    f = tmp_path / "t.csv"
    f.write_text("x")
    assert main(["batch", str(f), *SEG, "-o", str(f), "--force"]) == 2
    assert "refusing to write the table over the input file" in capsys.readouterr().err
    assert f.read_text() == "x"


# --------------------------------------------------------------------- outputs
def test_all_ok_exits_zero(study, tmp_path, capsys) -> None:
    root, _, _ = study
    code = main(["batch", str(root / "data" / "S04"), *SEG, *REF, "-o", str(tmp_path / "a.csv")])
    out = capsys.readouterr()
    assert code == 0 and out.err == ""
    assert "6 trials: 6 ok, 0 failed; computed 6, reused 0" in out.out


@pytest.mark.parametrize("ext", [".csv", ".json", ".parquet"])
def test_formats_round_trip(serial, tmp_path, ext) -> None:
    if ext == ".parquet":
        pytest.importorskip("pyarrow", reason="parquet tables need pyarrow")
    _, _, table = serial
    out = tmp_path / f"t{ext}"
    table.write(out)
    back = S.BatchTable.read(out)
    same_rows(table, back, skip=())
    assert back.meta == table.meta
    with pytest.raises(FileExistsError):
        table.write(out)
    if ext == ".parquet":
        import pyarrow.parquet as pq

        md = json.loads(pq.read_schema(out).metadata[b"dualkin"])
        assert md["units"] == "mm" and "reference segment" in md["frame"]
    if ext == ".json":
        assert json.loads(out.read_text())["meta"]["units"] == "mm"


def test_to_pandas(serial) -> None:
    pd = pytest.importorskip("pandas", reason="to_pandas needs pandas")
    _, _, table = serial
    df = table.to_pandas()
    assert list(df.columns) == list(table.columns) and len(df) == len(table)
    assert str(df["frames"].dtype) == "Int64" and df["frames"].isna().sum() == table.n_failed
    assert df["direction_x"].dtype == np.float64
    assert df.attrs["dualkin"]["units"] == "mm"
    assert (df["status"] == "ok").sum() == table.n_ok
    assert isinstance(pd.DataFrame, type)


def test_table_object(serial) -> None:
    _, _, table = serial
    r = table[0]
    with pytest.raises(TypeError):
        r["status"] = "x"  # read-only records
    assert isinstance(table[1:3], S.BatchTable) and len(table[1:3]) == 2
    assert table.column("frames").dtype == np.float64  # missing for the failed trials
    assert table.column("file").dtype == object
    assert repr(table).startswith(f"BatchTable({len(table)} trials: ")
    with pytest.raises(KeyError):
        table.column("nope")



def test_csv_without_its_sidecar(serial, tmp_path) -> None:
    _, out, _ = serial
    shutil.copy(out, tmp_path / "x.csv")
    with pytest.raises(dk.errors.DataFileError, match=r"metadata sidecar .* is missing"):
        S.BatchTable.read(tmp_path / "x.csv")


def test_read_refuses_other_tables(tmp_path) -> None:
    f = tmp_path / "x.json"
    f.write_text(json.dumps({"meta": {"units": "mm"}, "rows": []}))
    with pytest.raises(dk.errors.DataFileError, match="does not say 'dualkin batch table'"):
        S.BatchTable.read(f)
    f.write_text("{")
    with pytest.raises(dk.errors.DataFileError, match="bad JSON"):
        S.BatchTable.read(f)


def test_progress_bar_only_on_a_terminal(study, tmp_path, capsys, monkeypatch) -> None:
    root, _, _ = study
    args = ["batch", str(root / "data" / "S02"), *SEG, *REF, "--workers", "1"]
    assert main([*args, "-o", str(tmp_path / "a.csv")]) == 0
    assert capsys.readouterr().err == ""
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True)
    assert main([*args, "-o", str(tmp_path / "b.csv")]) == 0
    err = capsys.readouterr().err
    assert "\r\x1b[K[" in err and "6/6 trials, 0 failed" in err and "ETA" in err
    assert err.endswith("\r\x1b[K")


@pytest.mark.skipif(not _has("matplotlib"), reason="plots need matplotlib")
def test_plots_dir(study, tmp_path, capsys) -> None:
    root, _, bad = study
    files = [str(root / "data" / "S01" / "elbow_2.trc"), str(root / "data" / "S02" /
                                                             "elbow_2.trc"), str(bad["empty"])]
    plots = tmp_path / "figs"
    assert main(["batch", *files, *SEG, *REF, "-o", str(tmp_path / "t.csv"), "--plots",
                 str(plots), "--workers", "1"]) == 1
    t = S.BatchTable.read(tmp_path / "t.csv")
    names = sorted(p.name for p in plots.iterdir())
    assert names == ["elbow_2-2.png", "elbow_2.png"]  # same trial name twice: made unique
    assert [r["plot"] for r in t][:2] == [str(plots / "elbow_2.png"),
                                          str(plots / "elbow_2-2.png")]
    assert t[2]["plot"] == ""
    assert (plots / "elbow_2.png").read_bytes()[:4] == b"\x89PNG"
    capsys.readouterr()
    assert main(["batch", *files[:1], *SEG, *REF, "-o", str(tmp_path / "u.csv"), "--plots",
                 str(plots)]) == 2
    assert "elbow_2.png' exists; use --force" in capsys.readouterr().err


# --------------------------------------------------------------------- seeds
def test_seeds_come_from_the_names(serial) -> None:
    _, _, table = serial
    seeds = [r["seed"] for r in table]
    assert seeds == [S.trial_seed(r["trial"]) for r in table]
    assert len(set(seeds)) == len(seeds)
    assert S.trial_seed("S01/elbow_1.trc", 1) != S.trial_seed("S01/elbow_1.trc", 0)
    assert S.trial_seed("a") == int.from_bytes(
        __import__("hashlib").sha256(b"0:a").digest()[:4], "big")


def test_axes_seed_option(study, tmp_path, capsys) -> None:
    _, good, _ = study
    f = str(good[1].path)
    outs = {}
    for seed in (0, 5):
        out = tmp_path / f"s{seed}.json"
        assert main(["axes", f, *SEG, *REF, "--bootstrap", "3", "--seed", str(seed),
                     "-o", str(out)]) == 0
        outs[seed] = json.loads(out.read_text())["meta"]["mean_axis"]
    assert outs[0]["direction"] == outs[5]["direction"]  # the data's mean axis
    assert outs[0]["uncertainty"] != outs[5]["uncertainty"]  # other replicates
    res = dk.analyse_axes(dk.io.read_markers(f), ["ForearmR*"], ["ArmR*"], bootstrap=3, seed=5)
    assert res.uncertainty.direction_rms_deg == outs[5]["uncertainty"]["direction_rms_deg"]
    capsys.readouterr()
    assert main(["axes", "--help"]) == 0
    assert "--seed" in capsys.readouterr().out


def test_library_argument_checks(study) -> None:
    root, _, _ = study
    d = root / "data" / "S01"
    with pytest.raises(ValueError, match="not both"):
        dk.batch_axes(d, "F*", workers=1, client=object())
    with pytest.raises(ValueError, match="no segment"):
        dk.batch_axes(d)
    with pytest.raises(ValueError, match="kind must be"):
        dk.batch_axes(d, "F*", kind="xyz")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="units must be"):
        dk.batch_axes(d, "F*", units="cm")  # type: ignore[arg-type]


def test_units_m_converts_every_length(study, serial) -> None:
    root, _, _ = study
    t = dk.batch_axes(root / "data" / "S01", "ForearmR*", "ArmR*", units="m", workers=1)
    mm = {r["file"]: r for r in serial[2]}
    for r in t:
        ref = mm[r["file"]]
        assert r["point_x"] == pytest.approx(ref["point_x"] / 1000, rel=1e-9)
        assert r["direction_x"] == pytest.approx(ref["direction_x"], abs=1e-12)
    assert t.meta["units"] == "m" and t.meta["columns"]["point_x"]["unit"] == "m"


def test_warnings_go_into_the_notes(study, tmp_path) -> None:
    """A reader's warning (here: the header's NumFrames disagrees with the rows) is noted in
    the row, not printed in the middle of a progress bar."""
    _, good, _ = study
    text = good[1].path.read_text().replace("\t120\t8\tmm", "\t999\t8\tmm", 1)
    f = tmp_path / "miscounted.trc"
    f.write_text(text)
    (r,) = dk.batch_axes(f, "ForearmR*", "ArmR*", workers=1)
    assert r["status"] == "ok"
    assert "warning: " in r["notes"] and "NumFrames" in r["notes"], r["notes"]


def _dirs_table(ys, subject="S1"):
    return S.BatchTable([{"trial": f"t{k}", "subject": subject, "status": "ok",
                          "direction_x": 0.0, "direction_y": y, "direction_z": 1.0}
                         for k, y in enumerate(ys)])


@pytest.mark.parametrize(("ys", "outliers"), [
    ([0.01, -0.01, 0.0, 0.02, 0.5], ["t4"]),  # one wild trial drags a plain mean: caught
    ([0.01, -0.01, 0.0, 0.02, 0.5, -0.6], ["t4", "t5"]),  # two of six
    ([0.0] * 5, []),  # identical directions: no outlier from rounding
    ([0.0, 0.3], []),  # two trials: no outlier test
    ([0.01, -0.01, 0.0, 0.02, 0.015, -0.005], []),  # plain scatter
])
def test_group_outliers(ys, outliers) -> None:
    (g,) = _dirs_table(ys).groups("subject")
    assert [n for n, _ in g.outliers] == outliers
    assert g.n_used == len(ys) - len(outliers)
    if len(ys) > 2:  # the inliers' direction
        assert np.degrees(np.arccos(abs(g.direction @ np.array([0.0, 0.0, 1.0])))) < 1.5


def test_group_directions_have_no_sign() -> None:
    """A flipped trial (u and -u are one axis) is no outlier."""
    t = S.BatchTable([{"trial": f"t{k}", "subject": "S", "status": "ok", "direction_x": 0.0,
                       "direction_y": y, "direction_z": z}
                      for k, (y, z) in enumerate([(0.01, 1.0), (0.0, -1.0), (-0.01, 1.0)])])
    (g,) = t.groups("subject")
    assert not g.outliers and g.angular_dispersion_deg < 1.0


@pytest.mark.skipif(not _has("matplotlib"), reason="plots need matplotlib")
def test_batch_figure_is_the_axes_figure(study, tmp_path, capsys) -> None:
    """The figure of --plots is the one dualkin axes --plot draws (same pixels)."""
    _, good, _ = study
    f = good[1].path
    assert main(["axes", str(f), *SEG, *REF, "--bootstrap", "0", "--plot",
                 str(tmp_path / "a.png")]) == 0
    assert main(["batch", str(f), *SEG, *REF, "-o", str(tmp_path / "t.csv"), "--plots",
                 str(tmp_path / "p")]) == 0
    assert (tmp_path / "p" / f"{f.stem}.png").read_bytes() == (tmp_path / "a.png").read_bytes()


# --------------------------------------------------------------------- renames and old files
def test_dualkin_batch_is_a_deprecated_alias_of_dualkin_study() -> None:
    import importlib
    import warnings

    old = importlib.import_module("dualkin.batch")
    for name in ("batch_axes", "BatchTable", "GroupSummary", "BatchInterrupted", "trial_seed",
                 "COLUMNS", "KNOWN_EXTENSIONS"):
        with pytest.warns(DeprecationWarning, match=rf"use dualkin\.study\.{name}"):
            assert getattr(old, name) is getattr(S, name)
    with pytest.raises(AttributeError, match=r"dualkin\.study"):
        old._run_trial  # noqa: B018
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the top-level names: no warning
        assert dk.batch_axes is S.batch_axes and dk.BatchTable is S.BatchTable
        assert dk.study is S


def test_options_object_equals_the_keywords(study) -> None:
    root, _, _ = study
    files = [root / "data" / "S01" / f"elbow_{k}.trc" for k in (2, 3)]
    opts = dk.biomech.AxesOptions(kind="isa", smoothing=4.0, bootstrap=0)
    a = dk.batch_axes(files, "ForearmR*", "ArmR*", options=opts, workers=1)
    b = dk.batch_axes(files, "ForearmR*", "ArmR*", kind="isa", smoothing=4.0, workers=1)
    same_rows(a, b)
    assert a.meta["options"]["kind"] == "isa" and "method" not in a.meta["options"]
    with pytest.raises(TypeError, match="unknown analysis option 'method'"):
        dk.batch_axes(files, "ForearmR*", method="isa")


def test_method_is_a_deprecated_alias_of_kind(study, tmp_path, capsys) -> None:
    """--method keeps working one release, with a one-line note on stderr."""
    root, _, _ = study
    f = str(root / "data" / "S01" / "elbow_2.trc")
    outs = {}
    for opt in ("--kind", "--method"):
        out = tmp_path / f"b{opt}.json"
        assert main(["batch", f, *SEG, *REF, opt, "isa", "-o", str(out), "--workers", "1"]) == 0
        err = capsys.readouterr().err
        assert err == ("" if opt == "--kind" else
                       "dualkin: note: --method is deprecated (it goes in the next release); "
                       "use --kind\n")
        outs[opt] = S.BatchTable.read(out)
        a = tmp_path / f"a{opt}.json"
        assert main(["axes", f, *SEG, *REF, opt, "isa", "--bootstrap", "0", "-o", str(a)]) == 0
        assert ("deprecated" in capsys.readouterr().err) == (opt == "--method")
        assert json.loads(a.read_text())["meta"]["kind"] == "isa"
    same_rows(outs["--kind"], outs["--method"])
    assert outs["--method"].meta["options"]["kind"] == "isa"


def _old_table(study, tmp_path, ext=".json"):
    """A table as dualkin 0.1 wrote it: options say "method" and nothing of frame_numbering
    (its start, stop, reference_frame count 0-based rows); JSON cells say "inf"."""
    root, _, _ = study
    files = [root / "data" / "S01" / f"elbow_{k}.trc" for k in (2, 3)]
    out = tmp_path / "old.json"
    dk.batch_axes(files, "ForearmR*", "ArmR*", workers=1, output=out)
    doc = json.loads(out.read_text())
    opts = doc["meta"]["options"]
    del opts["frame_numbering"]
    opts["reference_frame"] = 0  # the old default: row 0 after start
    doc["meta"]["options"] = {("method" if k == "kind" else k): v for k, v in opts.items()}
    doc["meta"]["format_version"] = 1
    for r in doc["rows"]:
        r["reference_frame"] = 0
        del r["first_frame"], r["last_frame"]
    doc["rows"][0]["pitch_median"] = "inf"
    doc["rows"][1]["pitch_median"] = "-inf"
    out.write_text(json.dumps(doc, indent=1))
    return files, out


def test_tables_of_dualkin_0_1_are_read(study, tmp_path) -> None:
    """Reading turns the strings "inf" back into floats."""
    _, out = _old_table(study, tmp_path)
    old = S.BatchTable.read(out)
    assert old[0]["pitch_median"] == math.inf and old[1]["pitch_median"] == -math.inf


def test_resume_refuses_tables_that_count_rows(study, tmp_path, capsys) -> None:
    """A table whose options do not state the file's frame numbering (dualkin 0.1, and main
    before this change) counts rows in start, stop and its reference_frame column: resume
    refuses to mix it with rows counting the file's frames (one line; --force starts again)."""
    files, out = _old_table(study, tmp_path)
    before = out.read_text()
    with pytest.raises(ValueError, match=r"its start, stop and reference_frame count 0-based "
                       r"rows \(written by dualkin .*\), this version the file's frame "
                       r"numbers; use --force to start again"):
        dk.batch_axes(files, "ForearmR*", "ArmR*", workers=1, output=out, resume=True)
    r = _run(capsys, ["batch", *files, *SEG, *REF, "--workers", "1", "-o", out, "--resume"])
    _assert_one_line_error(r, f"cannot resume '{out}': its start, stop and reference_frame "
                           "count 0-based rows")
    assert out.read_text() == before  # untouched
    t = dk.batch_axes(files, "ForearmR*", "ArmR*", workers=1, output=out, force=True)
    assert t.computed == 2 and t.meta["options"]["frame_numbering"] == "file"
    assert t.meta["format_version"] == 2
    assert [r["reference_frame"] for r in t] == [1, 1]  # the file's first frame
    # a table of this version resumes; other options are still refused
    t = dk.batch_axes(files, "ForearmR*", "ArmR*", workers=1, output=out, resume=True)
    assert (t.computed, t.reused) == (0, 2)
    with pytest.raises(ValueError, match="it was made with kind = 'fha', this run asks 'isa'"):
        dk.batch_axes(files, "ForearmR*", "ArmR*", kind="isa", output=out, resume=True)
    with pytest.raises(ValueError, match="it was made with start = None, this run asks 5"):
        dk.batch_axes(files, "ForearmR*", "ArmR*", start=5, output=out, resume=True)


def test_text_cells_with_commas_and_quotes_round_trip(tmp_path) -> None:
    """Manifest values and file names are CSV-quoted by the one table writer."""
    rows = [{"file": 'a "b", c.trc', "trial": "x\ny", "status": "ok", "frames": None,
             "direction_x": math.inf}, {"file": "plain", "trial": "", "status": "error",
                                        "frames": 3, "direction_x": math.nan}]
    t = S.BatchTable(rows, meta={"format": "dualkin batch table", "sigma": math.nan})
    assert t.meta["sigma"] is None  # metadata is strict JSON too
    for ext in (".csv", ".json", *((".parquet",) if _has("pyarrow") else ())):
        t.write(tmp_path / f"t{ext}")
        back = S.BatchTable.read(tmp_path / f"t{ext}")
        assert [r["file"] for r in back] == [r["file"] for r in rows], ext
        assert back[0]["trial"] == "x\ny" and back[0]["frames"] is None
        assert back[1]["frames"] == 3 and math.isnan(back[1]["direction_x"])
        if ext == ".json":
            assert math.isnan(back[0]["direction_x"])  # null: the one JSON rule
        else:
            assert back[0]["direction_x"] == math.inf
