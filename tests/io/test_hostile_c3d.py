"""Hostile C3D files: none may crash, hang or exhaust the reader (issue 9, items 10-12).

Each case must end in a :class:`DataFileError` or in a valid reading equal to the
truth the file was built from; a 1.5 KB file must cost less than 50 MB and 2 s (the
time is a generous guard against hangs, not a benchmark).  Memory is measured with
tracemalloc (numpy reports its allocations to it), in this process.
"""

from __future__ import annotations

import math
import os
import time
import tracemalloc
import warnings
from pathlib import Path

import numpy as np
import pytest

import c3dgen as g
from dualkin.errors import DataFileError, DataWarning
from dualkin.io import MarkerData, read_c3d

MB = 1 << 20


def _read(path: Path, strict: bool = False) -> MarkerData | DataFileError:
    """Read, returning the DataFileError instead of raising; any other exception fails."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            return read_c3d(path, strict=strict)
        except DataFileError as exc:
            assert "\n" not in str(exc)
            return exc


def _bounded(path: Path, max_mb: float = 50, max_s: float = 2.0) -> MarkerData | DataFileError:
    tracemalloc.start()
    t0 = time.perf_counter()
    try:
        out = _read(path)
        elapsed = time.perf_counter() - t0
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak < max_mb * MB, f"{path.name}: {peak / MB:.1f} MB"
    assert elapsed < max_s, f"{path.name}: {elapsed:.2f} s"
    return out


def _small() -> tuple[g.Spec, bytes]:
    rng = np.random.default_rng(7)
    invalid = rng.random((40, 3)) < 0.1
    spec = g.Spec(g.sample_points(40, 3, seed=7), ["Sub:A", "Sub:B", "Sub:LKneeAngles"],
                  invalid=invalid, model_outputs={"ANGLES": ["Sub:LKneeAngles"]})
    return spec, spec.build()


def _truth(spec: g.Spec) -> np.ndarray:
    pts = np.array(spec.points, dtype=np.float64)
    if spec.invalid is not None:
        pts[spec.invalid] = np.nan
    return pts


@pytest.mark.parametrize("dims", [[255], [255, 255], [255, 255, 255]], ids=str)
@pytest.mark.parametrize("ptype", [4, 2, -1])
def test_item10_item12_declared_dims_past_the_end(tmp_path, dims, ptype):
    """Items 10 and 12: 1.5 KB files whose parameters declare [255], [255,255] or
    [255,255,255] values: a one-line error, no segfault, no gigabytes."""
    path = tmp_path / "bomb.c3d"
    path.write_bytes(g.param_bomb(dims, ptype))
    assert path.stat().st_size < 1600
    out = _bounded(path)
    if math.prod(dims) * abs(ptype) <= 400:  # 255 characters fit in the block: valid
        assert isinstance(out, MarkerData)
        return
    assert isinstance(out, DataFileError)
    assert "declares" in str(out) and "bytes remain" in str(out)


@pytest.mark.parametrize("back", [0, 1, 7, 200])
def test_item11_parameter_pointers_looping_back(tmp_path, back):
    """Item 11: a parameter whose offset points onto itself (or before) must not hang."""
    path = tmp_path / "loop.c3d"
    path.write_bytes(g.looping_parameters(back))
    out = _bounded(path)
    assert isinstance(out, DataFileError) and "loops" in str(out)


def test_item11_item06_every_truncation_of_a_small_file(tmp_path):
    """Items 6 and 11 (issue 9), 2 (issue 19): a cut at every offset of a small file's first
    4 KB gives a one-line error or, once whole frames are in the data, their reading (the
    complete frames, equal to the truth, with "N of 40 announced frames are present");
    strict=True refuses every cut one with the number of complete frames; when only block
    padding was cut, the full reading; never zeros, never a hang."""
    spec, raw = _small()
    full = read_c3d(_write(tmp_path / "full.c3d", raw))
    np.testing.assert_array_equal(full.points, _truth(spec)[:, :2])
    data_offset = (raw[16] | raw[17] << 8) * g.BLOCK - g.BLOCK
    stride = 3 * 16
    data_end = data_offset + 40 * stride
    assert data_end < len(raw) <= 4096
    path = tmp_path / "cut.c3d"
    path.write_bytes(raw)
    t0 = time.perf_counter()
    for cut in range(len(raw) - 1, -1, -1):  # shrink in place: cheap on every file system
        os.truncate(path, cut)
        out = _read(path)
        strict = _read(path, strict=True)
        if cut >= data_end:
            assert isinstance(out, MarkerData), cut
            assert isinstance(strict, MarkerData), cut
            np.testing.assert_array_equal(out.points, full.points)
            continue
        assert isinstance(strict, DataFileError), cut
        complete = (cut - data_offset) // stride
        if cut >= data_offset:
            assert f"only {complete} are complete" in str(strict), (cut, str(strict))
        if cut >= data_offset and complete > 0:
            assert isinstance(out, MarkerData), cut
            assert out.n_frames == complete
            np.testing.assert_array_equal(out.points, full.points[:complete])
            with pytest.warns(DataWarning, match=f"{complete} of 40 announced frames are "
                                                 "present"):
                read_c3d(path)
        else:
            assert isinstance(out, DataFileError), cut
    assert time.perf_counter() - t0 < 30  # a guard, ~1 s normally


@pytest.mark.parametrize("proc", [g.DEC, g.MIPS])
def test_truncations_of_dec_and_mips_files(tmp_path, proc):
    spec = g.Spec(g.sample_points(10, 2, storage="int"), ["A", "B"], processor=proc,
                  storage="int")
    raw = spec.build()
    path = tmp_path / "cut.c3d"
    path.write_bytes(raw)
    for cut in range(len(raw) - 1, -1, -3):
        os.truncate(path, cut)
        out = _read(path)
        assert isinstance(out, (DataFileError, MarkerData))
        if isinstance(out, MarkerData):  # all frames, or the complete ones of a cut file
            np.testing.assert_array_equal(out.points, spec.points[: out.n_frames])


def test_random_bit_flips(tmp_path):
    """Seeded random bit flips anywhere (mostly in the header and parameters): a one-line
    error or a reading of the declared shape; no other exception, bounded time."""
    _, raw = _small()
    rng = np.random.default_rng(20240531)
    n_read = 0
    t0 = time.perf_counter()
    for i in range(400):
        path = tmp_path / f"flip{i}.c3d"  # new files: rewriting one can be slow (ext4)
        buf = bytearray(raw)
        span = 2 * g.BLOCK if i % 4 else len(buf)
        for _ in range(int(rng.integers(1, 9))):
            pos = int(rng.integers(0, span))
            buf[pos] ^= 1 << int(rng.integers(0, 8))
        path.write_bytes(bytes(buf))
        out = _read(path)
        if isinstance(out, MarkerData):
            n_read += 1
            assert out.points.ndim == 3 and out.n_frames >= 1
            finite = out.points[np.isfinite(out.points)]
            assert np.all(np.abs(finite) <= 1e9)
    assert time.perf_counter() - t0 < 60
    assert 0 < n_read < 400  # some flips are harmless, many are caught


def test_random_flips_cost_little_memory(tmp_path):
    _, raw = _small()
    rng = np.random.default_rng(5)
    for i in range(20):
        path = tmp_path / f"flip{i}.c3d"
        buf = bytearray(raw[:1536])
        for _ in range(4):
            buf[int(rng.integers(0, 1536))] ^= 1 << int(rng.integers(0, 8))
        path.write_bytes(bytes(buf))
        _bounded(path)


@pytest.mark.parametrize(
    ("word", "value", "param", "pvalue", "expect"),
    [
        (5, 65534, "FRAMES", 32767, None),  # huge declared frame counts: the 40 present
        (5, 1, "FRAMES", 0, None),  # header 1 frame, POINT:FRAMES 0: the data hold 40
        (5, 0, "FRAMES", 0, None),  # zero counts (last < first: a wrap): the data hold 40
        (2, 0, "USED", 0, "no marker trajectories"),  # no points
        (2, 3, "USED", -1, None),  # POINT:USED -1 (65535): the header's count fits
        (9, 200, "DATA_START", 200, "data should start at byte 101888"),  # past EOF
        (9, 1, "DATA_START", 1, "must be >= 2"),
    ],
)
def test_declared_counts_and_pointers(tmp_path, word, value, param, pvalue, expect):
    spec, raw = _small()
    raw = g.set_header_word(raw, word, value)
    raw = g.set_param_int16(raw, "POINT", param, pvalue)
    path = tmp_path / "bad.c3d"
    path.write_bytes(raw)
    out = _bounded(path)
    if expect is None:  # a valid reading of (a prefix of) the frames, with a warning
        assert isinstance(out, MarkerData)
        np.testing.assert_array_equal(out.points, _truth(spec)[: out.n_frames, :2])
    else:
        assert isinstance(out, DataFileError) and expect in str(out), str(out)


def test_zero_scale_and_bad_data_start_parameter(tmp_path):
    spec = g.Spec(g.sample_points(5, 2, storage="int"), ["A", "B"], storage="int")
    raw = spec.build()
    zero = bytearray(raw)
    zero[12:16] = b"\x00" * 4  # header scale 0
    pos = g.find_param(raw, "POINT", "SCALE")
    zero[pos:pos + 4] = b"\x00" * 4  # POINT:SCALE 0: every coordinate would be 0
    out = _bounded(_write(tmp_path / "zero.c3d", bytes(zero)))
    assert isinstance(out, DataFileError) and "point scale is 0" in str(out)
    # a POINT:DATA_START inside the parameters, the header's is right: read
    out = _bounded(_write(tmp_path / "ds.c3d", g.set_param_int16(raw, "POINT", "DATA_START", 2)))
    assert isinstance(out, MarkerData)
    np.testing.assert_array_equal(out.points, spec.points)


def test_parameter_section_pointing_past_eof(tmp_path):
    _, raw = _small()
    buf = bytearray(raw)
    buf[0] = 250  # parameters "at" block 250
    path = tmp_path / "bad.c3d"
    path.write_bytes(bytes(buf))
    out = _bounded(path)
    assert isinstance(out, DataFileError) and "truncated" in str(out)
    buf[0] = 2
    buf[g.BLOCK + 2] = 200  # 200 parameter blocks announced
    path.write_bytes(bytes(buf))
    out = _bounded(path)
    assert isinstance(out, DataFileError) and "parameter section should span 200" in str(out)


def _write(path: Path, raw: bytes) -> Path:
    path.write_bytes(raw)
    return path
