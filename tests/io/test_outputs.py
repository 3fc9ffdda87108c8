"""Writing outputs: :class:`dualkin.io.OutputSet` (checked before any work, all or none) and the
streamed tables of :mod:`dualkin.io.tables`."""

from __future__ import annotations

import errno
import io
import json
import os
from pathlib import Path

import numpy as np
import pytest

from dualkin import _interrupt
from dualkin.errors import DataFileError
from dualkin.io import OutputExistsError, OutputSet, write_table
from dualkin.io import atomic as atomic_mod
from dualkin.io.tables import TableWriter, table_text


def _names(d: Path) -> list[str]:
    return sorted(os.listdir(d))


# ------------------------------------------------------------------ checks
def test_add_checks_every_path_at_once(tmp_path: Path) -> None:
    (tmp_path / "dir.csv").mkdir()
    (tmp_path / "old.csv").write_text("old")
    os.mkfifo(tmp_path / "pipe.csv")
    (tmp_path / "input.csv").write_text("in")
    (tmp_path / "alias.csv").symlink_to(tmp_path / "input.csv")
    outs = OutputSet(inputs=[tmp_path / "input.csv"])
    cases = [
        ("dir.csv", DataFileError, "it is a directory"),
        ("old.csv", OutputExistsError, "exists; use --force"),
        ("pipe.csv", DataFileError, "pipe (FIFO)"),
        ("alias.csv", DataFileError, "over the input file"),
        ("input.csv", DataFileError, "over the input file"),
        ("no/such/x.csv", DataFileError, "does not exist"),
        ("old.csv/x.csv", DataFileError, "not a directory"),
    ]
    for name, exc, text in cases:
        with pytest.raises(exc, match=text.replace("(", r"\(").replace(")", r"\)")):
            outs.add(tmp_path / name)
    with pytest.raises(DataFileError, match=r"use a \.csv or \.json file name"):
        outs.add(tmp_path / "x.txt", suffixes=(".csv", ".json"))
    assert outs.add(None) is None
    outs.discard()
    assert _names(tmp_path) == ["alias.csv", "dir.csv", "input.csv", "old.csv", "pipe.csv"]


def test_force_still_refuses_directories_specials_and_inputs(tmp_path: Path) -> None:
    (tmp_path / "dir.csv").mkdir()
    os.mkfifo(tmp_path / "pipe.csv")
    (tmp_path / "in.csv").write_text("in")
    outs = OutputSet(force=True, inputs=[tmp_path / "in.csv"])
    for name, text in (("dir.csv", "directory"), ("pipe.csv", "FIFO"), ("in.csv", "input")):
        with pytest.raises(DataFileError, match=text):
            outs.add(tmp_path / name)
    outs.discard()


def test_an_output_given_twice(tmp_path: Path) -> None:
    outs = OutputSet()
    outs.add(tmp_path / "a.csv")
    with pytest.raises(DataFileError, match="same file as another output"):
        outs.add(tmp_path / "a.csv")
    outs.discard()
    assert _names(tmp_path) == []


def test_add_reserves_a_temporary_file(tmp_path: Path) -> None:
    """The directory is proved writable at once: the temporary file exists after add()."""
    outs = OutputSet()
    outs.add(tmp_path / "a.csv")
    names = _names(tmp_path)
    assert len(names) == 1 and names[0].startswith(".a.csv.") and names[0].endswith(".tmp")
    outs.discard()
    assert _names(tmp_path) == []


def test_unwritable_directory_is_refused_at_add(tmp_path: Path, monkeypatch) -> None:
    real_open = os.open

    def refuse(path, flags, *args):
        if str(path).startswith(str(tmp_path / "ro")):
            raise PermissionError(errno.EACCES, "Permission denied", str(path))
        return real_open(path, flags, *args)

    (tmp_path / "ro").mkdir()
    monkeypatch.setattr(atomic_mod.os, "open", refuse)
    outs = OutputSet()
    outs.add(tmp_path / "ok.csv")
    with pytest.raises(DataFileError, match=r"cannot write .*fig\.png.*: permission denied"):
        outs.add(tmp_path / "ro" / "fig.png")
    outs.discard()
    assert _names(tmp_path) == ["ro"]


# ---------------------------------------------------------- all or none
def test_commit_writes_all(tmp_path: Path) -> None:
    with OutputSet() as outs:
        a = outs.add(tmp_path / "a.txt")
        b = outs.add(tmp_path / "b.bin")
        outs.write_text(a, "alpha")
        with outs.open(b) as fh:
            for chunk in (b"be", b"ta"):
                fh.write(chunk)
        assert _names(tmp_path) != ["a.txt", "b.bin"]  # nothing in place before the end
    assert (tmp_path / "a.txt").read_text() == "alpha"
    assert (tmp_path / "b.bin").read_bytes() == b"beta"
    assert _names(tmp_path) == ["a.txt", "b.bin"]


@pytest.mark.parametrize("failure", [RuntimeError("the work failed"), KeyboardInterrupt()])
def test_failure_leaves_nothing(tmp_path: Path, failure: BaseException) -> None:
    (tmp_path / "old.txt").write_text("old")
    with pytest.raises(type(failure)), OutputSet(force=True) as outs:
        a = outs.add(tmp_path / "new.txt")
        b = outs.add(tmp_path / "old.txt")
        outs.write_text(a, "new")
        outs.write_text(b, "replaced")
        raise failure
    assert _names(tmp_path) == ["old.txt"]
    assert (tmp_path / "old.txt").read_text() == "old"


def test_a_failed_write_leaves_nothing(tmp_path: Path, monkeypatch) -> None:
    def enospc(fd):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(atomic_mod.os, "fsync", enospc)
    with pytest.raises(DataFileError, match="no space left"), OutputSet() as outs:
        a = outs.add(tmp_path / "a.txt")
        outs.write_text(a, "x")
    assert _names(tmp_path) == []


def test_a_failed_rename_takes_back_the_others(tmp_path: Path, monkeypatch) -> None:
    """The second rename fails: the first output (new) is removed, the replaced one restored."""
    (tmp_path / "b.txt").write_text("old b")
    real_replace = os.replace
    calls: list[str] = []

    def flaky(src, dst):
        calls.append(str(dst))
        if str(dst).endswith("c.txt"):
            raise OSError(errno.EIO, "Input/output error")
        return real_replace(src, dst)

    monkeypatch.setattr(atomic_mod.os, "replace", flaky)
    with pytest.raises(DataFileError, match=r"c\.txt.*input/output error"), \
            OutputSet(force=True) as outs:
        for name in ("a.txt", "b.txt", "c.txt"):
            p = outs.add(tmp_path / name)
            outs.write_text(p, f"new {name}")
    assert _names(tmp_path) == ["b.txt"]
    assert (tmp_path / "b.txt").read_text() == "old b"


def test_a_file_appearing_meanwhile_is_not_overwritten(tmp_path: Path) -> None:
    with pytest.raises(OutputExistsError), OutputSet() as outs:
        a = outs.add(tmp_path / "a.txt")
        b = outs.add(tmp_path / "b.txt")
        outs.write_text(a, "mine")
        outs.write_text(b, "mine")
        (tmp_path / "b.txt").write_text("someone else's")
    assert (tmp_path / "b.txt").read_text() == "someone else's"
    assert _names(tmp_path) == ["b.txt"]


def test_unwritten_outputs_are_not_created(tmp_path: Path) -> None:
    with OutputSet() as outs:
        a = outs.add(tmp_path / "a.txt")
        outs.add(tmp_path / "b.txt")
        outs.write_text(a, "a")
    assert _names(tmp_path) == ["a.txt"]


def test_interrupt_cleanup_is_registered_while_open(tmp_path: Path) -> None:
    outs = OutputSet()
    outs.add(tmp_path / "a.txt")
    assert outs._token in _interrupt._cleanups
    _interrupt._cleanups[outs._token]()  # what the signal handler runs
    assert _names(tmp_path) == []
    outs.discard()
    assert outs._token is None


def test_deferred_holds_the_signal_until_the_end(monkeypatch) -> None:
    finished: list[int] = []
    monkeypatch.setattr(_interrupt, "_finish", finished.append)
    with _interrupt.deferred():
        _interrupt._handler(2, None)
        assert finished == []
    assert finished == [2]
    _interrupt._handler(15, None)
    assert finished == [2, 15]


@pytest.mark.parametrize(("argv", "expected"), [
    (["python", "-m", "dualkin", "info", "x"], True),
    (["python", "-X", "importtime", "-m", "dualkin"], True),
    (["python", "-mdualkin"], True),
    (["python", "-m", "pytest", "-q"], False),
    (["python", "-c", "import dualkin"], False),
    (["python", "script.py"], False),
])
def test_the_handlers_go_in_only_for_the_command(monkeypatch, argv, expected) -> None:
    import sys

    monkeypatch.setattr(sys, "orig_argv", argv, raising=False)
    monkeypatch.setattr(sys, "argv", argv[1:] if expected else ["script.py"])
    assert _interrupt._is_command() is expected


# ----------------------------------------------------------------- tables
def _columns(n: int) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(3)
    x = rng.standard_normal(n)
    x[::7] = np.nan
    x[3::11] = np.inf
    x[5::13] = -np.inf
    return {"frame": np.arange(n) + 100, "x": x, "flag": x > 0,
            "y": rng.standard_normal(n).astype(np.float32)}


@pytest.mark.parametrize("fmt", ["csv", "json", "text"])
def test_chunks_give_the_same_table(fmt: str) -> None:
    cols = _columns(50)
    whole, parts = io.BytesIO(), io.BytesIO()
    with TableWriter(whole, fmt, meta={"a": 1}) as w:
        w.write(cols)
    with TableWriter(parts, fmt, meta={"a": 1}) as w:
        for lo in range(0, 50, 7):
            w.write({k: v[lo:lo + 7] for k, v in cols.items()})
    assert whole.getvalue() == parts.getvalue()


def test_json_table_values() -> None:
    cols = _columns(30)
    buf = io.BytesIO()
    with TableWriter(buf, "json", meta={"units": "mm", "n": 30}) as w:
        w.write(cols)
    doc = json.loads(buf.getvalue())
    assert doc["meta"] == {"units": "mm", "n": 30}
    rows = doc["rows"]
    assert len(rows) == 30 and list(rows[0]) == ["frame", "x", "flag", "y"]
    for r, x, f, y in zip(rows, cols["x"], cols["flag"], cols["y"], strict=True):
        if not np.isfinite(x):
            assert r["x"] is None  # strict JSON: null for NaN and ±inf (the package's rule)
        else:
            assert r["x"] == float(x)  # exact round trip
        assert r["flag"] is bool(f) and r["y"] == float(y)
    # one row a line, the same rows as the list-of-rows form
    lines = buf.getvalue().decode().splitlines()
    assert sum(ln.startswith('  {"frame": ') for ln in lines) == 30
    assert [json.dumps(r) for r in rows] == [
        json.dumps(r) for r in json.loads(table_text(cols, "json"))]


def test_json_is_strict_and_old_inf_strings_read() -> None:
    """Every JSON document is strict (no NaN/Infinity tokens, which json.loads would accept);
    the strings "inf"/"-inf" of older files read back as floats."""
    from dualkin.io.tables import json_float, json_text

    cols = _columns(30)
    assert np.isinf(cols["x"]).any() and np.isnan(cols["x"]).any()
    buf = io.BytesIO()
    with TableWriter(buf, "json", meta={"sigma": float("nan"), "x": [np.inf]}) as w:
        w.write(cols)
    for text in (buf.getvalue().decode(), table_text(cols, "json"),
                 json_text({"a": -np.inf})):
        json.loads(text, parse_constant=lambda c: pytest.fail(f"non-strict JSON: {c}"))
    assert json.loads(buf.getvalue())["meta"] == {"sigma": None, "x": [None]}
    assert [json_float(v) for v in ("inf", "-inf", 1, None)][:3] == [np.inf, -np.inf, 1.0]
    assert np.isnan(json_float(None)) and np.isnan(json_float("nan"))
    with pytest.raises(ValueError):
        json_float("x")


def test_text_columns_in_every_format() -> None:
    """Object columns (text, with None for missing cells, ints) in CSV, JSON and text."""
    cols = {"name": np.array(["a", 'b "q", c', None], dtype=object),
            "n": np.array([1, None, 3], dtype=object), "x": np.array([0.5, np.nan, 2.0])}
    assert table_text(cols, "csv") == 'name,n,x\na,1,0.5\n"b ""q"", c",,nan\n,3,2.0\n'
    assert json.loads(table_text(cols, "json"))[1] == {"name": 'b "q", c', "n": None, "x": None}
    buf = io.BytesIO()
    with TableWriter(buf, "json") as w:
        w.write(cols)
    assert json.loads(buf.getvalue())["rows"][2] == {"name": None, "n": 3, "x": 2.0}
    lines = table_text(cols, "text").splitlines()
    assert len({len(ln) for ln in lines}) == 1 and lines[1].split() == ["a", "1", "0.5"]


def test_empty_json_table_is_valid() -> None:
    buf = io.BytesIO()
    TableWriter(buf, "json", meta={"n": 0}).close()
    assert json.loads(buf.getvalue()) == {"meta": {"n": 0}, "rows": []}


def test_text_table_is_aligned() -> None:
    text = table_text(_columns(20), "text")
    lines = text.splitlines()
    assert len({len(ln) for ln in lines}) == 1
    assert lines[0].split() == ["frame", "x", "flag", "y"]
    assert {ln.split()[2] for ln in lines[1:]} <= {"yes", "no"}


def test_write_table_in_chunks(tmp_path: Path, monkeypatch) -> None:
    import dualkin.io.tables as tables

    cols = _columns(40)
    write_table(tmp_path / "a.csv", cols)
    monkeypatch.setattr(tables, "CHUNK_ROWS", 3)
    write_table(tmp_path / "b.csv", cols)
    assert (tmp_path / "a.csv").read_bytes() == (tmp_path / "b.csv").read_bytes()
    assert (tmp_path / "a.csv").read_text() == table_text(cols, "csv")
    with pytest.raises(OutputExistsError):
        write_table(tmp_path / "a.csv", cols)
    with pytest.raises(ValueError, match=r"\.csv, \.json or \.parquet"):
        write_table(tmp_path / "a.txt", cols)


def test_an_output_may_override_the_sets_force(tmp_path) -> None:
    """A sidecar that always follows its table: overwritten while the table is protected."""
    from dualkin.io import OutputSet
    from dualkin.io.atomic import OutputExistsError

    side = tmp_path / "t.csv.json"
    side.write_text("old")
    with OutputSet() as out:
        out.add(tmp_path / "t.csv")
        out.add(side, force=True)
        out.write_text(tmp_path / "t.csv", "a\n")
        out.write_text(side, "new")
    assert side.read_text() == "new" and (tmp_path / "t.csv").read_text() == "a\n"
    with pytest.raises(OutputExistsError), OutputSet() as out:
        out.add(side, force=True)
        out.add(tmp_path / "t.csv")  # exists, not forced
    assert side.read_text() == "new"
