"""Hostile inputs for the command line: each case runs ``python -m dualkin`` in its own process.

Every case asserts the exit status, the one line on stderr (``dualkin: error: ...``; no
traceback, no warning), that no output file — and no temporary file — is left in the working
directory, and the cost: at most 5 s of CPU time and at most 200 MB of peak memory (RSS) above
the baseline of ``dualkin --version``.  The child runs under resource limits (address space,
CPU time, file size) set in ``preexec_fn``, so a bomb cannot take the machine down, and under a
wall-clock limit that catches hangs (generous: the machine is shared; CPU time is what is
bounded).  Peak memory and CPU time come from ``os.wait4`` for exactly that child.

Cases: bad pose files (inf, NaN, huge, wrong shapes, empty, truncated, pickled), bad marker
files, special files, outputs that must be refused before any work (all or none), and
signals (Ctrl-C at several moments, imports included; SIGTERM).  Reading special input files
(``/dev/zero``, a FIFO) without hanging is the readers' part (branch io-trust of issue 9):
those cases skip, naming the dependency, until it is merged.

Linux only (``/proc``, ``wait4``, ``RLIMIT_AS``).
"""

from __future__ import annotations

import math
import os
import re
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

import dualkin
from cli_helpers import ERROR_LINE, _write_vicon_csv

if sys.platform != "linux":  # pragma: no cover
    pytest.skip("the hostile-input suite uses /proc, wait4 and rlimits (Linux)",
                allow_module_level=True)

import itertools
import resource  # POSIX only

CPU_LIMIT_S = 5.0
MEMORY_LIMIT_MB = 200.0
WALL_LIMIT_S = 60.0

SRC = str(Path(dualkin.__file__).resolve().parents[1])

#: The strict readers of issue 9 (regular files only, sizes checked, inf refused) live on the
#: io-trust branch; the reader-side cases need them.
try:
    from dualkin.io import _common as _io_common

    IO_TRUST = hasattr(_io_common, "show_path") and hasattr(_io_common, "check_values")
except ImportError:  # pragma: no cover
    IO_TRUST = False
needs_io_readers = pytest.mark.skipif(
    not IO_TRUST, reason="reading special files safely is the io readers' part (branch "
    "io-trust, issue 9: regular files only, size checked first); not merged yet")


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env.pop("DUALKIN_DEBUG", None)
    env["PYTHONPATH"] = SRC + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    env["MPLBACKEND"] = "Agg"
    env["OPENBLAS_NUM_THREADS"] = env["OMP_NUM_THREADS"] = env["MKL_NUM_THREADS"] = "1"
    env["PYTHONDONTWRITEBYTECODE"] = "1"
    return env


@dataclass
class Proc:
    code: int
    out: str
    err: str
    cpu: float  # s, user + system
    rss_mb: float  # peak resident memory
    wall: float


def _limits(address_space: int) -> Callable[[], None]:
    def apply() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (address_space, address_space))
        resource.setrlimit(resource.RLIMIT_CPU, (20, 20))
        resource.setrlimit(resource.RLIMIT_FSIZE, (64 << 20, 64 << 20))

    return apply


def _spawn(argv: list[str], cwd: Path, address_space: int) -> tuple[subprocess.Popen, Path]:
    logs = Path(tempfile.mkdtemp(prefix="dualkin-hostile-"))
    out, err = (logs / "out").open("wb"), (logs / "err").open("wb")
    try:
        p = subprocess.Popen([sys.executable, "-m", "dualkin", *argv], cwd=cwd, env=_env(),
                             stdin=subprocess.DEVNULL, stdout=out, stderr=err,
                             preexec_fn=_limits(address_space))
    finally:
        out.close()
        err.close()
    return p, logs


def _reap(p: subprocess.Popen, logs: Path, t0: float) -> Proc:
    """Wait for ``p`` (at most WALL_LIMIT_S), with its own rusage."""
    while True:
        pid, status, usage = os.wait4(p.pid, os.WNOHANG)
        if pid:
            break
        if time.monotonic() - t0 > WALL_LIMIT_S:
            p.kill()
            os.wait4(p.pid, 0)
            p.returncode = -9
            pytest.fail(f"no answer within {WALL_LIMIT_S} s (a hang?): {p.args}")
        time.sleep(0.005)
    wall = time.monotonic() - t0
    code = os.waitstatus_to_exitcode(status)
    p.returncode = code
    out = (logs / "out").read_text(errors="replace")
    err = (logs / "err").read_text(errors="replace")
    for f in logs.iterdir():
        f.unlink()
    logs.rmdir()
    return Proc(code, out, err, usage.ru_utime + usage.ru_stime, usage.ru_maxrss / 1024, wall)


def _needs_plot_backend(argv: Sequence[object]) -> None:
    """Skip a case that draws (``--plot``) when the plotting extra is not installed."""
    args = [str(a) for a in argv]
    for flag, value in itertools.pairwise(args):
        if flag == "--plot":
            pytest.importorskip("plotly" if value.lower().endswith(".html") else "matplotlib")


@pytest.fixture(scope="module")
def baseline() -> dict[str, float]:
    """Peak RSS of ``dualkin --version``, and the address-space limit of the children."""
    probe = ("import dualkin\n"
             "try:\n"
             "    import matplotlib.figure, matplotlib.backends.backend_agg\n"
             "except ImportError:\n"
             "    pass  # a minimal installation: the plotting cases skip\n"
             "print([l.split()[1] for l in open('/proc/self/status') "
             "if l.startswith('VmPeak')][0])")
    vm_kb = float(subprocess.run([sys.executable, "-c", probe], env=_env(), check=True,
                                 capture_output=True, text=True, timeout=120).stdout)
    t0 = time.monotonic()
    p, logs = _spawn(["--version"], Path.cwd(), 1 << 40)
    r = _reap(p, logs, t0)
    assert r.code == 0, r.err
    return {"rss_mb": r.rss_mb, "address_space": int(vm_kb * 1024 + (400 << 20))}


@pytest.fixture
def run(baseline: dict[str, float], tmp_path: Path) -> Callable[..., Proc]:
    """Run the CLI in ``tmp_path``; check the cost, and that nothing appeared or changed there."""

    def go(*argv: object, files_may_change: bool = False) -> Proc:
        _needs_plot_backend(argv)
        before = _snapshot(tmp_path)
        t0 = time.monotonic()
        p, logs = _spawn([str(a) for a in argv], tmp_path, int(baseline["address_space"]))
        r = _reap(p, logs, t0)
        assert "Traceback" not in r.err + r.out, r.err
        assert "Warning" not in r.err, r.err
        assert r.cpu <= CPU_LIMIT_S, f"{r.cpu:.1f} s of CPU"
        assert r.rss_mb <= baseline["rss_mb"] + MEMORY_LIMIT_MB, \
            f"peak RSS {r.rss_mb:.0f} MB, baseline {baseline['rss_mb']:.0f} MB"
        if not files_may_change:
            assert _snapshot(tmp_path) == before, "files appeared or changed"
        return r

    return go


def _snapshot(d: Path) -> dict[str, tuple[str, int, float]]:
    """Every entry of ``d`` (hidden ones too: temporary files), with its kind, size and mtime."""
    out = {}
    for name in os.listdir(d):
        st = os.lstat(d / name)
        kind = "d" if os.path.isdir(d / name) else "f"
        out[name] = (kind, st.st_size, st.st_mtime)
    return out


def _one_error(r: Proc, *needles: str, code: int = 2) -> None:
    assert r.code == code, (r.code, r.err, r.out)
    assert r.out == ""
    assert ERROR_LINE.match(r.err), repr(r.err)
    for n in needles:
        assert n in r.err, (n, r.err)


# ------------------------------------------------------------------ inputs
def _poses(n: int = 3) -> np.ndarray:
    return np.tile(np.eye(4), (n, 1, 1))


def _npy_with(edit: Callable[[np.ndarray], None]) -> Callable[[Path], Path]:
    def make(d: Path) -> Path:
        T = _poses()
        edit(T)
        np.save(d / "poses.npy", T)
        return d / "poses.npy"

    return make


def _write(name: str, data: bytes) -> Callable[[Path], Path]:
    def make(d: Path) -> Path:
        (d / name).write_bytes(data)
        return d / name

    return make


def _truncated_npy(d: Path) -> Path:
    np.save(d / "poses.npy", _poses(1000))
    raw = (d / "poses.npy").read_bytes()
    (d / "poses.npy").write_bytes(raw[:400])
    return d / "poses.npy"


def _pickled_npy(d: Path) -> Path:
    np.save(d / "poses.npy", np.array([{"a": 1}], dtype=object), allow_pickle=True)
    return d / "poses.npy"


def _npy_header(d: Path, shape: bytes) -> Path:
    """An .npy of one pose whose header declares ``shape`` instead (issue 19)."""
    np.save(d / "poses.npy", _poses(1))
    raw = (d / "poses.npy").read_bytes().replace(b"(1, 4, 4)", shape.ljust(9))
    (d / "poses.npy").write_bytes(raw)
    return d / "poses.npy"


def _set(i: int, j: int, k: int, v: float) -> Callable[[np.ndarray], None]:
    def edit(T: np.ndarray) -> None:
        T[i, j, k] = v

    return edit


def _nan_hides_scale(T: np.ndarray) -> None:
    T[1, :3, :3] = 2 * np.eye(3)
    T[1, 0, 0] = np.nan


EYE_ROW = " ".join(["1", "0", "0", "0", "0", "1", "0", "0", "0", "0", "1", "0", "0", "0", "0", "1"])

POSE_CASES = {
    "npy-inf-entry": (_npy_with(_set(1, 0, 0, math.inf)), ["inf"]),
    "npy-inf-translation": (_npy_with(_set(1, 0, 3, -math.inf)), ["inf"]),
    "npy-huge-rotation": (_npy_with(_set(1, 1, 1, 1e300)), []),
    "npy-nan-does-not-hide-2I": (_npy_with(_nan_hides_scale), ["not a rotation", "(1,)"]),
    "npy-bottom-row": (_npy_with(_set(2, 3, 0, 0.5)), ["bottom row"]),
    "npy-wrong-shape": (lambda d: (np.save(d / "p.npy", np.zeros((3, 3, 3))), d / "p.npy")[1],
                        ["(3, 3, 3)"]),
    "npy-no-poses": (lambda d: (np.save(d / "p.npy", np.zeros((0, 4, 4))), d / "p.npy")[1],
                     []),  # the message: see test_npy_without_poses_message
    "npy-zero-bytes": (_write("p.npy", b""), ["cannot read"]),
    "npy-truncated": (_truncated_npy, ["cannot read"]),
    "npy-pickled": (_pickled_npy, ["cannot read"]),
    "npy-garbage": (_write("p.npy", bytes(range(256)) * 4), ["cannot read"]),
    "npy-negative-shape": (lambda d: _npy_header(d, b"(-1, 4, 4)"), ["negative shape"]),
    "csv-inf-token": (_write("p.csv", (EYE_ROW + "\n" + EYE_ROW.replace("1", "inf", 1)
                                       + "\n").encode()), ["inf"]),
    "csv-overflowing-number": (_write("p.csv", (EYE_ROW.replace("1", "1e999", 1) + "\n")
                                      .encode()), ["inf"]),
    "csv-wrong-width": (_write("p.csv", b"1 0 0 0 0\n"), ["5 numbers"]),
    "csv-empty": (_write("p.csv", b""), ["empty"]),
    "csv-binary": (_write("p.csv", b"\x00\x01\x02" * 100), ["binary"]),
    "txt-words": (_write("p.txt", b"hello world\nfoo bar\n"), ["cannot read"]),
}


@pytest.mark.parametrize("case", list(POSE_CASES))
def test_bad_pose_file(run: Callable[..., Proc], tmp_path: Path, case: str) -> None:
    make, needles = POSE_CASES[case]
    src = make(tmp_path)
    _one_error(run("screw", src.name, "-o", "out.json"), *needles)


def test_npy_without_poses_message(run: Callable[..., Proc], tmp_path: Path) -> None:
    np.save(tmp_path / "p.npy", np.zeros((0, 4, 4)))
    _one_error(run("screw", "p.npy"), "no poses")


def test_bad_pose_file_printed(run: Callable[..., Proc], tmp_path: Path) -> None:
    """Printing to stdout: every pose is validated before the first row is printed."""
    T = _poses(200_000)
    T[-1, :3, :3] = 2 * np.eye(3)
    T[-1, 0, 0] = np.nan  # NaN passes the reader; the rest of the pose is still checked
    np.save(tmp_path / "poses.npy", T)
    _one_error(run("screw", "poses.npy"), "not a rotation", "(199999,)")


def test_huge_translation(run: Callable[..., Proc], tmp_path: Path) -> None:
    """1e300 in a translation: a corrupt file for the readers of issue 9; before them a valid
    (if absurd) displacement.  Never a warning either way."""
    _npy_with(_set(1, 0, 3, 1e300))(tmp_path)
    r = run("screw", "poses.npy")
    if IO_TRUST:
        _one_error(r, "1e+300")
    else:
        assert r.code == 0 and r.err == "" and "1e+300" in r.out, r


def test_nan_poses_are_missing_rows(run: Callable[..., Proc], tmp_path: Path) -> None:
    """NaN stays per element: the row is NaN, the count is said on stderr, never an error."""
    _npy_with(_set(1, 2, 3, math.nan))(tmp_path)
    r = run("screw", "poses.npy")
    assert r.code == 0, r.err
    assert r.err == "dualkin: note: 1 of 3 poses have NaN entries (missing); their rows are NaN\n"
    rows = r.out.splitlines()
    assert len(rows) == 4 and rows[2].startswith("1,0.0,nan,")


def _sparse(name: str, size: int, head: bytes = b"") -> Callable[[Path], Path]:
    """A sparse file of ``size`` bytes (no disk used beyond ``head``)."""
    def make(d: Path) -> Path:
        with open(d / name, "wb") as f:
            f.write(head)
            f.truncate(size)
        return d / name

    return make


_QUAT_ROW = b"0.1,0.2,0.3,0,0,0,1\n"


@pytest.mark.parametrize("make, needle", [
    (_sparse("sparse.csv", 1 << 30), "more than the"),  # over the text pose limit
    (_sparse("sparse.txt", 200 << 20), "binary"),  # under it: NUL in the first bytes
    (_sparse("rows.csv", (256 << 20) + 1, _QUAT_ROW * 1000), "store long pose sequences as .npy"),
    (_sparse("rows.txt", 200 << 20, _QUAT_ROW * 1000), "binary"),  # NUL after 19 KB of rows
], ids=["1GiB-sparse", "200MiB-sparse", "text-over-limit", "text-then-NUL"])
@pytest.mark.parametrize("command", ["handeye", "screw"])
def test_huge_pose_file_is_refused_before_it_is_read(run: Callable[..., Proc], tmp_path: Path,
                                                     make: Callable[[Path], Path], needle: str,
                                                     command: str) -> None:
    """A 1 GB sparse file as a pose file cost 5–12 s and 2.1 GB before being refused: binary
    content is seen in the first bytes, and text pose files have a size limit."""
    src = make(tmp_path)
    np.save(tmp_path / "c.npy", _poses())
    argv = ["handeye", src.name, "c.npy"] if command == "handeye" else ["screw", src.name]
    r = run(*argv)
    _one_error(r, src.name, needle)
    assert r.cpu < 1.5, f"{r.cpu:.2f} s of CPU"


# ------------------------------------------------------------ marker files
def _sim(d: Path, n_frames: int = 120, labels: list[str] | None = None) -> Path:
    from dualkin.demo import simulate_joint

    md = simulate_joint(n_frames=max(n_frames, 2), seed=1).markers
    path = d / "sim.csv"
    _write_vicon_csv(path, labels or list(md.labels), np.asarray(md.points)[:n_frames], md.rate)
    return path


AXES = ["--segment", "ForearmR*", "--reference", "ArmR*"]

MARKER_CASES = {
    "trc-zero-bytes": (_write("t.trc", b""), ["empty"]),
    "c3d-zero-bytes": (_write("t.c3d", b""), ["empty"]),
    "csv-zero-bytes": (_write("t.csv", b""), ["empty"]),
    "trc-garbage": (_write("t.trc", bytes(range(1, 256)) * 64), ["t.trc"]),
    "c3d-garbage": pytest.param(_write("t.c3d", bytes(range(256)) * 16), ["t.c3d"],
                                marks=needs_io_readers),
    "c3d-text": (_write("t.c3d", b"PathFileType\t4\t(X/Y/Z)\tx.trc\n" * 10), ["t.c3d"]),
    "csv-one-frame": (lambda d: _sim(d, n_frames=1), ["1 frame"]),
    "trc-one-row": (lambda d: _sim_as(d, "one.trc", n_frames=1), ["1 frame"]),
    "c3d-absurd-rate": (lambda d: _absurd_rate(d), ["no usable point rate", "1e+30"]),
}


def _sim_as(d: Path, name: str, n_frames: int = 120) -> Path:
    """The simulated trial written by dualkin's own TRC/C3D writer."""
    from dualkin.demo import simulate_joint
    from dualkin.io import write_c3d, write_trc

    md = simulate_joint(n_frames=max(n_frames, 2), seed=1).markers.frames(0, n_frames)
    (write_trc if name.endswith(".trc") else write_c3d)(d / name, md)
    return d / name


def _absurd_rate(d: Path) -> Path:
    """Issue 19: a point rate of 1e30 Hz in the header and in POINT:RATE: one error line."""
    import c3dgen as g

    path = _sim_as(d, "absurd.c3d", 40)
    raw = bytearray(path.read_bytes())
    pos = g.find_param(bytes(raw), "POINT", "RATE")
    raw[pos:pos + 4] = raw[20:24] = np.array([1e30], "<f4").tobytes()
    path.write_bytes(bytes(raw))
    return path


@pytest.mark.parametrize(("make", "needles"), list(MARKER_CASES.values()),
                         ids=list(MARKER_CASES))
def test_bad_marker_file(run: Callable[..., Proc], tmp_path: Path, make: Callable[[Path], Path],
                         needles: list[str]) -> None:
    case = "csv-one-frame" if needles == ["1 frame"] else ""  # (and the one-row TRC)
    src = make(tmp_path)
    for argv in (["info", src.name], ["axes", src.name, *AXES, "-o", "out.csv"]):
        if case == "csv-one-frame" and argv[0] == "info":
            continue
        _one_error(run(*argv), *needles)


def test_control_characters_in_labels_are_escaped(run: Callable[..., Proc],
                                                  tmp_path: Path) -> None:
    """Labels with ESC sequences and carriage returns are shown escaped, never raw."""
    from dualkin.demo import simulate_joint

    labels = list(simulate_joint(n_frames=2).markers.labels)
    labels[0] = "Arm\x1b[2J\x1b[31mR1"
    labels[1] = "ArmR2\b\bFAKE\x9b2J"
    _sim(tmp_path, labels=labels)
    r = run("info", "sim.csv")
    assert r.code == 0, r.err
    assert not any(c in r.out for c in "\x1b\b\x9b")
    assert "Arm\\x1b[2J\\x1b[31mR1" in r.out and "ArmR2\\x08\\x08FAKE\\x9b2J" in r.out
    r2 = run("axes", "sim.csv", "--segment", "ForearmR*", "--reference", "Arm*", "--bootstrap",
             "0")
    assert r2.code == 0, r2.err
    assert not any(c in r2.out for c in "\x1b\b\x9b") and "ArmR2\\x08" in r2.out
    r3 = run("axes", "sim.csv", "--segment", "ForearmR*", "--reference", "Arm\x1b*")
    _one_error(r3, "Arm\\x1b*")
    assert "\x1b" not in r3.err


@needs_io_readers
@pytest.mark.parametrize("name", ["zero.trc", "zero.npy", "zero.c3d", "random.csv"])
def test_device_as_input(run: Callable[..., Proc], tmp_path: Path, name: str) -> None:
    dev = "/dev/urandom" if name.startswith("random") else "/dev/zero"
    (tmp_path / name).symlink_to(dev)
    cmd = ["screw", name] if name.endswith(".npy") else ["info", name]
    _one_error(run(*cmd), "not a regular file")


@needs_io_readers
@pytest.mark.parametrize("name", ["fifo.trc", "fifo.npy"])
def test_fifo_as_input(run: Callable[..., Proc], tmp_path: Path, name: str) -> None:
    os.mkfifo(tmp_path / name)
    cmd = ["screw", name] if name.endswith(".npy") else ["info", name]
    _one_error(run(*cmd), "FIFO")


# ----------------------------------------------------------------- outputs
def test_plot_path_is_a_directory(run: Callable[..., Proc], tmp_path: Path) -> None:
    """``axes -o new.csv --plot DIR.png``: refused before the work, and new.csv not written."""
    _sim(tmp_path)
    (tmp_path / "DIR.png").mkdir()
    r = run("axes", "sim.csv", *AXES, "--bootstrap", "400", "-o", "new.csv", "--plot", "DIR.png")
    _one_error(r, "DIR.png", "directory")
    assert r.cpu < CPU_LIMIT_S / 2  # refused before the (long) bootstrap


def _can_create_in(d: Path) -> bool:
    try:
        fd = os.open(d / ".dualkin-probe", os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    except OSError:
        return False
    os.close(fd)
    os.unlink(d / ".dualkin-probe")
    return True


def test_plot_in_a_read_only_directory(run: Callable[..., Proc], tmp_path: Path) -> None:
    """The plot's directory cannot be written: refused before the work, nothing left."""
    _sim(tmp_path)
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    locked = next((d for d in (ro, Path("/sys")) if not _can_create_in(d)), None)
    if locked is None:
        pytest.skip("no read-only directory available (root, and /sys writable)")
    r = run("axes", "sim.csv", *AXES, "--bootstrap", "400", "-o", "new.csv",
            "--plot", str(locked / "fig.png"))
    _one_error(r, "fig.png", "permission denied")
    assert r.cpu < CPU_LIMIT_S / 2
    assert not (tmp_path / "new.csv").exists()


@pytest.mark.parametrize("force", [False, True])
@pytest.mark.parametrize("command", ["axes", "screw"])
def test_table_path_is_a_directory(run: Callable[..., Proc], tmp_path: Path, force: bool,
                                   command: str) -> None:
    (tmp_path / "d.csv").mkdir()
    if command == "axes":
        _sim(tmp_path)
        argv = ["axes", "sim.csv", *AXES, "--bootstrap", "400"]
    else:
        np.save(tmp_path / "poses.npy", _poses())
        argv = ["screw", "poses.npy"]
    r = run(*argv, "-o", "d.csv", *(["--force"] if force else []))
    _one_error(r, "d.csv", "it is a directory")
    assert r.cpu < CPU_LIMIT_S / 2


@pytest.mark.parametrize("option", ["-o", "--plot"])
def test_output_is_a_fifo(run: Callable[..., Proc], tmp_path: Path, option: str) -> None:
    _sim(tmp_path)
    name = "out.csv" if option == "-o" else "out.png"
    os.mkfifo(tmp_path / name)
    r = run("axes", "sim.csv", *AXES, option, name, "--force")
    _one_error(r, name, "FIFO")


def test_output_is_the_input(run: Callable[..., Proc], tmp_path: Path) -> None:
    _sim(tmp_path)
    (tmp_path / "alias.csv").symlink_to(tmp_path / "sim.csv")
    _one_error(run("axes", "sim.csv", *AXES, "-o", "alias.csv", "--force"), "input")


def test_all_outputs_or_none_when_the_work_fails(run: Callable[..., Proc],
                                                 tmp_path: Path) -> None:
    """The outputs pass their checks, then the analysis fails: nothing is written."""
    _sim(tmp_path)
    r = run("axes", "sim.csv", "--segment", "ForearmR*", "--reference", "ArmR*",
            "--reference-frame", "100000", "-o", "t.json", "--plot", "f.png")
    _one_error(r, "--reference-frame 100000 is outside")


def test_all_outputs_on_success(run: Callable[..., Proc], tmp_path: Path) -> None:
    _sim(tmp_path)
    r = run("axes", "sim.csv", *AXES, "--bootstrap", "0", "-o", "t.json", "--plot", "f.png",
            files_may_change=True)
    assert r.code == 0, r.err
    assert sorted(os.listdir(tmp_path)) == ["f.png", "sim.csv", "t.json"]


# ----------------------------------------------------------------- signals
def _handlers_installed(pid: int) -> bool:
    """Whether the child catches SIGTERM yet (dualkin's handlers are in place)."""
    try:
        text = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return False
    m = re.search(r"^SigCgt:\s*([0-9a-f]+)$", text, re.M)
    return bool(m) and bool(int(m.group(1), 16) & (1 << (signal.SIGTERM - 1)))


def _interrupt(baseline: dict[str, float], d: Path, delay: float, sig: int) -> Proc:
    _needs_plot_backend(["--plot", "f.png"])
    before = _snapshot(d)
    t0 = time.monotonic()
    # enough replicates that the analysis is still running at the last delay (1.5 s): the
    # bootstrap reuses the fitted poses, so 400 replicates of 120 frames take under a second
    p, logs = _spawn(["axes", "sim.csv", *AXES, "--bootstrap", "20000", "-o", "t.json",
                      "--plot", "f.png"], d, int(baseline["address_space"]))
    while not _handlers_installed(p.pid):
        if p.poll() is not None or time.monotonic() - t0 > WALL_LIMIT_S:
            break
        time.sleep(0.002)
    time.sleep(delay)
    os.kill(p.pid, sig)
    r = _reap(p, logs, t0)
    assert _snapshot(d) == before, "an output or a temporary file was left"
    return r


@pytest.mark.parametrize("delay", [0.0, 0.03, 0.1, 0.25, 0.5, 1.5])
def test_ctrl_c_at_any_moment(baseline: dict[str, float], tmp_path: Path, delay: float) -> None:
    """SIGINT ``delay`` s after dualkin's handlers are in place — during the imports of numpy,
    dualkin and matplotlib for the small delays, in the analysis for the larger ones."""
    _sim(tmp_path)
    r = _interrupt(baseline, tmp_path, delay, signal.SIGINT)
    assert (r.code, r.err, r.out) == (130, "dualkin: interrupted\n", ""), r


def test_sigterm(baseline: dict[str, float], tmp_path: Path) -> None:
    _sim(tmp_path)
    r = _interrupt(baseline, tmp_path, 0.3, signal.SIGTERM)
    assert (r.code, r.err, r.out) == (143, "dualkin: terminated\n", ""), r


def test_ctrl_c_in_the_console_script(baseline: dict[str, float], tmp_path: Path) -> None:
    """The installed ``dualkin`` script (pip's wrapper: ``from dualkin.cli import main``)
    answers Ctrl-C the same way, from the start of ``import dualkin``."""
    script = tmp_path / "bin" / "dualkin"
    script.parent.mkdir()
    script.write_text(f"#!{sys.executable}\nimport re\nimport sys\nfrom dualkin.cli import main\n"
                      "if __name__ == '__main__':\n"
                      "    sys.argv[0] = re.sub(r'(-script\\.pyw|\\.exe)?$', '', sys.argv[0])\n"
                      "    sys.exit(main())\n")
    script.chmod(0o755)
    _sim(tmp_path)
    before = _snapshot(tmp_path)
    t0 = time.monotonic()
    p = subprocess.Popen([str(script), "axes", "sim.csv", *AXES, "--bootstrap", "20000", "-o",
                          "t.json"], cwd=tmp_path, env=_env(), stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE,
                         preexec_fn=_limits(int(baseline["address_space"])))
    while not _handlers_installed(p.pid) and p.poll() is None:
        if time.monotonic() - t0 > WALL_LIMIT_S:
            break
        time.sleep(0.002)
    os.kill(p.pid, signal.SIGINT)
    out, err = p.communicate(timeout=WALL_LIMIT_S)
    assert (p.returncode, err, out) == (130, b"dualkin: interrupted\n", b"")
    assert _snapshot(tmp_path) == before


def test_ctrl_c_in_a_renamed_entry_script(baseline: dict[str, float], tmp_path: Path) -> None:
    """Issue 19: the console script of ``[project.scripts]`` (``dualkin.cli._entry:main``) under
    another name (``dualkin3``, a launcher) still installs the handlers before numpy is
    imported: Ctrl-C at that moment is one line, no traceback."""
    script = tmp_path / "bin" / "dk-renamed"
    script.parent.mkdir()
    script.write_text(f"#!{sys.executable}\nimport re\nimport sys\n"
                      "from dualkin.cli._entry import main\n"
                      "if __name__ == '__main__':\n    sys.exit(main())\n")
    script.chmod(0o755)
    _sim(tmp_path)
    t0 = time.monotonic()
    p = subprocess.Popen([str(script), "axes", "sim.csv", *AXES, "--bootstrap", "20000"],
                         cwd=tmp_path, env=_env(), stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE,
                         preexec_fn=_limits(int(baseline["address_space"])))
    while not _handlers_installed(p.pid) and p.poll() is None:
        if time.monotonic() - t0 > WALL_LIMIT_S:
            break
        time.sleep(0.001)
    maps = Path(f"/proc/{p.pid}/maps").read_text() if p.poll() is None else ""
    os.kill(p.pid, signal.SIGINT)
    out, err = p.communicate(timeout=WALL_LIMIT_S)
    assert (p.returncode, err, out) == (130, b"dualkin: interrupted\n", b"")
    assert "_multiarray_umath" not in maps  # the handlers were in before numpy
