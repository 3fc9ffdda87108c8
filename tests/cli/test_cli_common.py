"""What every ``dualkin`` command shares: input-file errors, usage errors, the output rules
(checked before any work, never over an input or an existing file without --force, all or
none), one-line errors, progress, and the installed command.

Shared helpers and fixtures: ``tests/cli_helpers.py`` and ``tests/conftest.py``.
"""

from __future__ import annotations

import errno
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from cli_helpers import (
    FHA_COLUMNS,
    RACING,
    SIM_AXES,
    TENNIS,
    USAGE_LINE,
    _assert_one_line_error,
    _assert_png_readable,
    _dir_snapshot,
    _env,
    _need,
    _no_temp_files,
    _read_csv_table,
    _run,
    console_script,
)
from dualkin import cli


def test_missing_file(capsys, tmp_path: Path) -> None:
    for cmd in (["info"], ["axes"]):
        f = tmp_path / "nope.c3d"
        extra = SIM_AXES if cmd == ["axes"] else []
        r = _run(capsys, [*cmd, f, *extra])
        _assert_one_line_error(r, "nope.c3d", "no such file")


def test_directory(capsys, tmp_path: Path) -> None:
    d = tmp_path / "trial.c3d"
    d.mkdir()
    _assert_one_line_error(_run(capsys, ["info", d]), "directory")
    _assert_one_line_error(_run(capsys, ["info", tmp_path]), "directory")


def test_unreadable_file(capsys, sim: Path) -> None:
    sim.chmod(0)
    try:
        if os.access(sim, os.R_OK):
            pytest.skip("running as root (or similar): chmod 000 does not prevent reading")
        r = _run(capsys, ["info", sim])
        _assert_one_line_error(r, "permission denied")
    finally:
        sim.chmod(0o644)


@pytest.mark.parametrize(
    ("name", "content", "needle"),
    [
        ("text.c3d", b"Trajectories\n100\nhello, world\n", "C3D"),
        ("binary.csv", bytes(range(256)) * 8, "binary"),
        ("binary.trc", b"\x00\x01\x02\x03" * 100, "binary"),
        ("empty.c3d", b"", "empty"),
        ("empty.csv", b"", "empty"),
        ("empty.trc", b"", "empty"),
        ("plain.csv", b"a,b,c\n1,2,3\n", "Trajectories"),
        ("trial.xyz", b"whatever", "unknown marker file type"),
        ("noext", b"whatever", "unknown marker file type"),
    ],
)
def test_wrong_content(capsys, tmp_path: Path, name: str, content: bytes, needle: str) -> None:
    f = tmp_path / name
    f.write_bytes(content)
    for argv in (["info", f], ["axes", f, *SIM_AXES]):
        r = _run(capsys, argv)
        _assert_one_line_error(r, name, needle)


def test_c3d_renamed_csv_and_truncated_c3d(capsys, tmp_path: Path) -> None:
    _need(TENNIS)
    as_csv = tmp_path / "serve.csv"
    shutil.copyfile(TENNIS, as_csv)
    _assert_one_line_error(_run(capsys, ["info", as_csv]), "binary")
    cut = tmp_path / "cut.c3d"
    cut.write_bytes(TENNIS.read_bytes()[:300_000])
    _assert_one_line_error(_run(capsys, ["info", "--strict", cut]), "truncated")
    r = _run(capsys, ["info", cut])  # the complete frames of the cut file, said (issue 19)
    assert r.code == 0 and "475 of 1092 announced frames are present" in r.err, r.err


@pytest.mark.parametrize("argv", [
    ["bogus"],
    [],
    ["axes", "x.c3d"],  # missing --segment
    ["axes", "x.c3d", "--segment", "A*", "--method", "foo"],
    ["info"],
    ["info", "a", "b"],
    ["screw", "p.npy", "--tol", "abc"],
    ["demo", "--seed", "x"],
    ["axes", "x.c3d", "--segment"],
])
def test_usage_errors(capsys, argv: list[str]) -> None:
    r = _run(capsys, argv)
    _assert_one_line_error(r, usage=True)
    assert "--help" in r.err


def test_help_and_version(capsys) -> None:
    r = _run(capsys, ["--help"])
    assert r.code == 0
    for cmd in ("info", "axes", "screw", "demo"):
        assert cmd in r.out
    r = _run(capsys, ["axes", "--help"])
    assert r.code == 0
    for opt in ("--segment", "--reference", "--method", "--min-angle", "--plot", "--force"):
        assert opt in r.out
    import dualkin

    r = _run(capsys, ["--version"])
    assert r.code == 0 and dualkin.__version__ in r.out


@pytest.mark.parametrize("option", ["-o", "--plot"])
@pytest.mark.parametrize("force", [False, True])
def test_output_is_the_input(capsys, sim: Path, option: str, force: bool) -> None:
    before = sim.read_bytes()
    r = _run(capsys, ["axes", sim, *SIM_AXES, option, sim, *(["--force"] if force else [])])
    _assert_one_line_error(r, "input")
    assert sim.read_bytes() == before


def test_output_is_the_input_by_another_name(capsys, sim: Path, monkeypatch) -> None:
    before = sim.read_bytes()
    link = sim.with_name("link.csv")
    link.symlink_to(sim)
    monkeypatch.chdir(sim.parent)
    for out in ("./sim.csv", "../" + sim.parent.name + "/sim.csv", str(link)):
        r = _run(capsys, ["axes", "sim.csv", *SIM_AXES, "-o", out, "--force"])
        _assert_one_line_error(r, "input")
        assert sim.read_bytes() == before
    assert link.is_symlink()


@pytest.mark.parametrize("option", ["-o", "--plot"])
def test_existing_output_needs_force(capsys, sim: Path, tmp_path: Path, option: str) -> None:
    if option == "--plot":
        pytest.importorskip("matplotlib")
    out = tmp_path / ("out.csv" if option == "-o" else "out.png")
    out.write_bytes(b"precious")
    r = _run(capsys, ["axes", sim, *SIM_AXES, option, out])
    _assert_one_line_error(r, "exists", "--force")
    assert out.read_bytes() == b"precious"
    r2 = _run(capsys, ["axes", sim, *SIM_AXES, option, out, "--force"])
    assert r2.code == 0, r2.err
    assert out.read_bytes() != b"precious"
    if option == "-o":
        assert _read_csv_table(out)[0] == FHA_COLUMNS
    else:
        _assert_png_readable(out)
    _no_temp_files(tmp_path)


def test_existing_plot_refused_before_any_output(capsys, sim: Path, tmp_path: Path) -> None:
    """An existing --plot file is refused before the table is written."""
    png = tmp_path / "fig.png"
    png.write_bytes(b"old")
    out = tmp_path / "table.csv"
    r = _run(capsys, ["axes", sim, *SIM_AXES, "-o", out, "--plot", png])
    _assert_one_line_error(r, "exists")
    assert not out.exists() and png.read_bytes() == b"old"


@pytest.mark.parametrize("option", ["-o", "--plot"])
def test_output_in_missing_directory(capsys, sim: Path, tmp_path: Path, option: str) -> None:
    name = "out.csv" if option == "-o" else "out.png"
    out = tmp_path / "no" / "such" / name
    r = _run(capsys, ["axes", sim, *SIM_AXES, option, out])
    _assert_one_line_error(r, "does not exist")
    assert not (tmp_path / "no").exists()


@pytest.mark.parametrize(("option", "name", "needle"), [
    ("-o", "out.txt", ".csv or .json"),
    ("-o", "out.png", ".csv or .json"),
    ("--plot", "out.pdf", ".png"),
    ("--plot", "out.csv", ".png"),
])
def test_wrong_output_extension(capsys, sim: Path, tmp_path: Path, option, name, needle) -> None:
    out = tmp_path / name
    r = _run(capsys, ["axes", sim, *SIM_AXES, option, out])
    _assert_one_line_error(r, needle)
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sim.csv"]


def test_output_and_plot_same_file(capsys, sim: Path, tmp_path: Path) -> None:
    out = tmp_path / "same.png"
    r = _run(capsys, ["axes", sim, *SIM_AXES, "-o", out, "--plot", out])
    _assert_one_line_error(r, "use a .csv or .json")  # tables and figures never share a name
    assert not out.exists()


def _enospc(*args, **kwargs):
    raise OSError(errno.ENOSPC, "No space left on device")


@pytest.mark.parametrize("ext", [".csv", ".json"])
def test_failed_write_leaves_nothing(capsys, sim: Path, tmp_path: Path, monkeypatch,
                                     ext: str) -> None:
    """The disk fills up after the data went to the temporary file: no output, no temp file."""
    import dualkin.io.atomic as atomic

    out = tmp_path / f"axes{ext}"
    before = _dir_snapshot(tmp_path)
    monkeypatch.setattr(atomic.os, "fsync", _enospc)
    r = _run(capsys, ["axes", sim, *SIM_AXES, "-o", out])
    _assert_one_line_error(r, "cannot write", "no space left")
    assert not out.exists()
    assert _dir_snapshot(tmp_path) == before
    _no_temp_files(tmp_path)


def test_failed_rename_keeps_old_output(capsys, sim: Path, tmp_path: Path, monkeypatch) -> None:
    """--force over an existing file, and the rename fails: the old file is intact."""
    import dualkin.io.atomic as atomic

    out = tmp_path / "axes.csv"
    out.write_bytes(b"old contents")
    monkeypatch.setattr(atomic.os, "replace", _enospc)
    monkeypatch.setattr(atomic.os, "link", _enospc)
    r = _run(capsys, ["axes", sim, *SIM_AXES, "-o", out, "--force"])
    _assert_one_line_error(r, "cannot write")
    assert out.read_bytes() == b"old contents"
    _no_temp_files(tmp_path)


def test_interrupted_write_leaves_nothing(capsys, sim: Path, tmp_path: Path,
                                          monkeypatch) -> None:
    import dualkin.io.atomic as atomic

    def interrupt(*args, **kwargs):
        raise KeyboardInterrupt

    out = tmp_path / "axes.json"
    monkeypatch.setattr(atomic.os, "fsync", interrupt)
    r = _run(capsys, ["axes", sim, *SIM_AXES, "-o", out])
    assert r.code == 130
    assert r.err == "dualkin: interrupted\n"
    assert not out.exists()
    _no_temp_files(tmp_path)


def test_failed_plot_leaves_no_png(capsys, sim: Path, tmp_path: Path, monkeypatch) -> None:
    """The renderer fails midway (after drawing started): no PNG, no temp file."""
    pytest.importorskip("matplotlib")
    from matplotlib.figure import Figure

    def broken_savefig(self, fname, *args, **kwargs):
        if hasattr(fname, "write"):
            fname.write(b"\x89PNG\r\n\x1a\n partial")
        raise ValueError("renderer failed midway")

    monkeypatch.setattr(Figure, "savefig", broken_savefig)
    png = tmp_path / "fig.png"
    r = _run(capsys, ["axes", sim, *SIM_AXES, "--plot", png])
    _assert_one_line_error(r, "renderer failed")
    assert not png.exists()
    _no_temp_files(tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sim.csv"]


def test_failed_plot_write_leaves_no_png(capsys, sim: Path, tmp_path: Path, monkeypatch) -> None:
    pytest.importorskip("matplotlib")
    import dualkin.io.atomic as atomic

    monkeypatch.setattr(atomic.os, "fsync", _enospc)
    png = tmp_path / "fig.png"
    r = _run(capsys, ["axes", sim, *SIM_AXES, "--plot", png])
    _assert_one_line_error(r, "cannot write")
    assert not png.exists()
    _no_temp_files(tmp_path)


def test_failed_plot_leaves_no_table(capsys, sim: Path, tmp_path: Path, monkeypatch) -> None:
    import dualkin.plot.axes

    def no_matplotlib(*args, **kwargs):
        raise ImportError("plotting needs matplotlib: pip install 'dualkin[plot]'")

    monkeypatch.setattr(dualkin.plot.axes, "helical_axes_figure", no_matplotlib)
    out, png = tmp_path / "table.csv", tmp_path / "fig.png"
    r = _run(capsys, ["axes", sim, *SIM_AXES, "-o", out, "--plot", png])
    _assert_one_line_error(r, "matplotlib")
    assert not png.exists()
    assert not out.exists()


def test_unexpected_exception_is_one_line(capsys, sim: Path, monkeypatch) -> None:
    """A bug (not bad input) still prints one line, exit status 1, no traceback."""
    import dualkin.biomech.trial

    def boom(*args, **kwargs):
        raise RuntimeError("something broke")

    monkeypatch.delenv("DUALKIN_DEBUG", raising=False)
    monkeypatch.setattr(dualkin.biomech.trial, "finite_helical_axes", boom)
    r = _run(capsys, ["axes", sim, *SIM_AXES])
    assert r.code == 1
    assert "Traceback" not in r.err
    assert re.match(r"^dualkin: internal error: RuntimeError: something broke\n\Z", r.err)


def test_no_progress_when_stderr_is_not_a_terminal(capsys, sim: Path) -> None:
    r = _run(capsys, ["axes", sim, *SIM_AXES])
    assert r.code == 0
    assert r.err == ""
    assert "\r" not in r.out and "\x1b" not in r.out


def test_progress_enabled_writes_stages(capsys) -> None:
    p = cli._common.Progress(enabled=True)
    p("reading trial.c3d")
    p("fitting 700 poses")
    p.done()
    cap = capsys.readouterr()
    assert cap.out == ""
    assert "reading trial.c3d" in cap.err and "fitting 700 poses" in cap.err
    assert re.search(r"\[\s*\d+\.\d s\]", cap.err)
    assert cap.err.endswith("\r\x1b[K")  # the line is cleared at the end
    q = cli._common.Progress(enabled=False)
    q("hidden")
    q.done()
    assert capsys.readouterr().err == ""


def test_progress_on_a_terminal(capsys, sim: Path, monkeypatch) -> None:
    """With a terminal on stderr, axes reports its stages there; stdout is unchanged."""
    plain = _run(capsys, ["axes", sim, *SIM_AXES])
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True, raising=False)
    r = _run(capsys, ["axes", sim, *SIM_AXES])
    assert r.code == 0
    assert r.out == plain.out
    assert "reading" in r.err and "helical axes" in r.err
    assert r.err.endswith("\r\x1b[K")


def test_console_script_help(tmp_path: Path) -> None:
    p = subprocess.run([*console_script(tmp_path), "--help"], capture_output=True, text=True,
                       timeout=60, env=_env())
    assert p.returncode == 0, p.stderr
    assert "axes" in p.stdout and p.stderr == ""


def test_python_m_dualkin_info(synthetic_csv: Path) -> None:
    p = subprocess.run([sys.executable, "-m", "dualkin", "info", str(synthetic_csv)],
                       capture_output=True, text=True, timeout=60, env=_env())
    assert p.returncode == 0, p.stderr
    assert "Sim:ForearmR1" in p.stdout and "rate:" in p.stdout


def test_python_m_dualkin_info_real_file() -> None:
    path = _need(RACING)
    p = subprocess.run([sys.executable, "-m", "dualkin", "info", str(path)],
                       capture_output=True, text=True, timeout=60, env=_env())
    assert p.returncode == 0, p.stderr
    assert "ForearmR1" in p.stdout


@pytest.mark.parametrize("argv", [["info", "/nonexistent/x.c3d"], ["nonsense"]])
def test_console_script_error(argv: list[str], tmp_path: Path) -> None:
    p = subprocess.run([*console_script(tmp_path), *argv], capture_output=True, text=True,
                       timeout=60, env=_env())
    assert p.returncode == 2
    assert "Traceback" not in p.stderr
    assert USAGE_LINE.match(p.stderr), p.stderr
    assert p.stdout == ""


def test_closed_stdout_no_traceback(synthetic_csv: Path) -> None:
    """``dualkin info f | head -1``: at most one line on stderr, never a traceback."""
    p = subprocess.Popen([sys.executable, "-m", "dualkin", "info", str(synthetic_csv)],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=_env())
    assert p.stdout is not None and p.stderr is not None
    p.stdout.close()
    err = p.stderr.read().decode()
    p.wait(timeout=60)
    p.stderr.close()
    assert "Traceback" not in err
    assert err.count("\n") <= 1


# ============================================ outputs checked before any work (issue 9)
def _no_reading(monkeypatch) -> None:
    import dualkin.io

    def fail(*args, **kwargs):
        raise AssertionError("the input was read before every output was checked")

    monkeypatch.setattr(dualkin.io, "read_markers", fail)
    monkeypatch.setattr(dualkin.io, "read_poses", fail)


@pytest.mark.parametrize("force", [False, True])
@pytest.mark.parametrize(("argv", "needle"), [
    (["-o", "new.csv", "--plot", "DIR.png"], "DIR.png': it is a directory"),
    (["-o", "DIR.png.csv"], "it is a directory"),
    (["-o", "new.csv", "--plot", "no/such/dir/f.png"], "does not exist"),
    (["-o", "new.csv", "--plot", "sim.csv.png"], "input"),
])
def test_outputs_are_checked_before_any_work(capsys, sim: Path, monkeypatch, argv, needle,
                                             force: bool) -> None:
    d = sim.parent
    (d / "DIR.png").mkdir()
    (d / "DIR.png.csv").mkdir()
    (d / "sim.csv.png").symlink_to(sim)
    monkeypatch.chdir(d)
    before = sorted(os.listdir(d))
    _no_reading(monkeypatch)
    r = _run(capsys, ["axes", "sim.csv", *SIM_AXES, *argv, *(["--force"] if force else [])])
    _assert_one_line_error(r, needle)
    assert sorted(os.listdir(d)) == before


def test_screw_output_checked_before_reading(capsys, tmp_path: Path, monkeypatch) -> None:
    (tmp_path / "d.json").mkdir()
    (tmp_path / "p.npy").write_bytes(b"whatever")
    _no_reading(monkeypatch)
    for extra in ([], ["--force"]):
        r = _run(capsys, ["screw", tmp_path / "p.npy", "-o", tmp_path / "d.json", *extra])
        _assert_one_line_error(r, "d.json': it is a directory")


def test_plot_without_matplotlib_is_refused_before_any_work(capsys, sim: Path,
                                                            monkeypatch) -> None:
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a: None if name == "matplotlib" else real(name, *a))
    _no_reading(monkeypatch)
    out, png = sim.parent / "t.csv", sim.parent / "f.png"
    r = _run(capsys, ["axes", sim, *SIM_AXES, "-o", out, "--plot", png])
    _assert_one_line_error(r, "--plot .png needs matplotlib")
    assert not out.exists() and not png.exists()
    _no_temp_files(sim.parent)
    r2 = _run(capsys, ["demo", "--plot", png])
    _assert_one_line_error(r2, "needs matplotlib", "--no-plot")
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a: None if name == "plotly" else real(name, *a))
    r3 = _run(capsys, ["axes", sim, *SIM_AXES, "--plot", sim.parent / "page.html"])
    _assert_one_line_error(r3, "--plot .html needs plotly")


# ========================================================= messages (issue 9)
def test_warnings_are_one_line_and_numpy_noise_is_not_shown(capsys, sim: Path,
                                                            monkeypatch) -> None:
    import warnings

    import dualkin.biomech.trial as trial

    real = trial.analyse_axes

    def noisy(*args, **kwargs):
        np.log(np.zeros(3))  # RuntimeWarning: divide by zero
        warnings.warn("the file says\nsomething odd \x1b[31m", UserWarning, stacklevel=1)
        return real(*args, **kwargs)

    monkeypatch.setattr(trial, "analyse_axes", noisy)
    r = _run(capsys, ["axes", sim, *SIM_AXES])
    assert r.code == 0, r.err
    assert r.err == "dualkin: warning: the file says something odd \\x1b[31m\n", r.err

    def failing(*args, **kwargs):
        warnings.warn("said before the error", UserWarning, stacklevel=1)
        raise ValueError("bad label 'A\x1b[2JB'\nsecond line")

    monkeypatch.setattr(trial, "analyse_axes", failing)
    r = _run(capsys, ["axes", sim, *SIM_AXES])
    assert r.code == 2
    assert r.err == "dualkin: error: bad label 'A\\x1b[2JB'\n", r.err  # the one line


def test_out_of_memory_is_one_line(capsys, sim: Path, monkeypatch) -> None:
    import dualkin.biomech.trial as trial

    def hungry(*args, **kwargs):
        raise MemoryError

    monkeypatch.setattr(trial, "analyse_axes", hungry)
    r = _run(capsys, ["axes", sim, *SIM_AXES])
    assert (r.code, r.err, r.out) == (1, "dualkin: error: out of memory\n", "")


def test_in_process_calls_keep_the_signal_handlers(capsys) -> None:
    """main([...]) from Python leaves SIGINT alone (only the command installs handlers)."""
    import signal

    before = signal.getsignal(signal.SIGINT)
    _run(capsys, ["--version"])
    assert signal.getsignal(signal.SIGINT) is before


def test_every_command_has_typed_options_matching_its_parser() -> None:
    """Each subcommand's frozen options class lists exactly the parser's options."""
    import argparse
    import dataclasses

    from dualkin import cli
    from dualkin.cli import axes, batch, demo, handeye, info, robot, screw

    classes = {"info": info.InfoArgs, "screw": screw.ScrewArgs, "axes": axes.AxesArgs,
               "batch": batch.BatchArgs, "handeye": handeye.HandEyeArgs, "demo": demo.DemoArgs,
               "robot": robot.RobotArgs}
    parser = cli.build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    assert set(sub.choices) == set(classes)
    for name, sp in sub.choices.items():
        dests = {a.dest for a in sp._actions if a.dest not in ("help", cli._STRICT)}
        if name in ("axes", "batch"):  # the analysis options arrive as one AxesOptions
            assert set(axes.ANALYSIS_OPTIONS) <= dests
            dests = dests - set(axes.ANALYSIS_OPTIONS) | {"analysis"}
        fields = {f.name for f in dataclasses.fields(classes[name])}
        assert fields == dests, (name, fields ^ dests)
        assert classes[name].__dataclass_params__.frozen
    ns = argparse.Namespace(file="x.c3d", func=None, command="info", extra=1)
    with pytest.raises(AssertionError, match="extra"):
        cli._common.typed(info.InfoArgs, ns)
