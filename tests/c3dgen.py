"""A test-side C3D writer: valid files of every class dualkin reads, and hostile ones.

Written from the C3D format description (not from any library), so that the readers
under test (dualkin's, and the ``c3d`` package and ezc3d as oracles) are checked against
bytes built independently of all of them.

Valid classes: processors Intel (84), DEC (85, VAX floats) and MIPS (86, big-endian);
int16 (positive POINT:SCALE) or float storage (negative scale); analog values between
frames, declared in the header only (the Elite/BTS case) or with ANALOG:USED; header
frame counts that disagree with POINT:FRAMES (the Optotrak case); model outputs
(POINT:ANGLES, MOMENTS…); invalid samples (negative fourth word).

Contradictions (issue 19): a parameter section declared shorter than its parameters
(``declared_param_blocks``); a descriptive parameter declaring more values than it holds
(``Param.declared_dims``); header and POINT:FRAMES both announcing more frames than the
data hold (``header_frames`` and ``point_frames`` above ``T``); a header scale, rate or
point count that contradicts the parameters (``header_scale``, ``header_rate``,
``header_points``).

Hostile helpers: :func:`param_bomb` (declared dims far beyond the bytes present),
:func:`looping_parameters` (an item pointing back onto itself), :func:`set_header_word`,
:func:`set_param_int16` to corrupt counts, and plain byte slicing for truncations.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

INTEL, DEC, MIPS = 84, 85, 86
BLOCK = 512


# --------------------------------------------------------------------- encoders
def _order(proc: int) -> str:
    return ">" if proc == MIPS else "<"


def dec_bytes(values: Sequence[float] | np.ndarray) -> bytes:
    """Encode floats as VAX F-floats (the DEC C3D format), exactly for float32 values."""
    out = bytearray()
    for v in np.asarray(values, dtype=np.float32).ravel():
        x = float(v)
        if x == 0.0:
            out += b"\x00\x00\x00\x00"
            continue
        if not math.isfinite(x):
            raise ValueError("VAX floats have no inf/NaN")
        m, e = math.frexp(abs(x))  # abs(x) = m 2**e, 0.5 <= m < 1
        exp = e + 128
        frac = round((m - 0.5) * 2**24)
        if not 1 <= exp <= 255:
            raise ValueError(f"{x} is out of the VAX F range")
        hi = (0x8000 if x < 0 else 0) | (exp << 7) | (frac >> 16)
        lo = frac & 0xFFFF
        out += struct.pack("<HH", hi, lo)
    return bytes(out)


def float_bytes(values, proc: int) -> bytes:
    if proc == DEC:
        return dec_bytes(values)
    return np.asarray(values, dtype=f"{_order(proc)}f4").tobytes()


def int16_bytes(values, proc: int) -> bytes:
    return np.asarray(values, dtype=np.int64).astype(f"{_order(proc)}i2").tobytes()


# ------------------------------------------------------------------- parameters
@dataclass
class Param:
    """One parameter: ``kind`` is "char", "int16", "float" or "byte"."""

    group: str
    name: str
    kind: str
    value: object
    #: dimensions written in the file instead of the true ones (a parameter that declares
    #: more values than it holds: the overflowing descriptive parameter of old writers)
    declared_dims: tuple[int, ...] | None = None

    def body(self, proc: int) -> bytes:
        raw = self._body(proc)
        if self.declared_dims is None:
            return raw
        ndims = raw[1]
        dims = bytes(self.declared_dims)
        return raw[:1] + bytes([len(dims)]) + dims + raw[2 + ndims:]

    def _body(self, proc: int) -> bytes:
        if self.kind == "char":
            if isinstance(self.value, str):
                raw = self.value.encode("latin-1")
                dims: tuple[int, ...] = (len(raw),)
            else:
                items = [s.encode("latin-1") if isinstance(s, str) else s
                         for s in self.value]  # type: ignore[union-attr]
                width = max((len(s) for s in items), default=0) or 1
                raw = b"".join(s.ljust(width) for s in items)
                dims = (width, len(items))
            return struct.pack("bB", -1, len(dims)) + bytes(dims) + raw
        vals = np.atleast_1d(np.asarray(self.value))
        dims = () if np.ndim(self.value) == 0 else tuple(vals.shape[::-1])
        if self.kind == "int16":
            data, t = int16_bytes(vals.ravel(), proc), 2
        elif self.kind == "float":
            data, t = float_bytes(vals.ravel(), proc), 4
        else:
            data, t = np.asarray(vals, dtype=np.int8).tobytes(), 1
        return struct.pack("bB", t, len(dims)) + bytes(dims) + data


@dataclass
class Spec:
    """Everything that goes into one file; :meth:`build` gives its bytes."""

    points: np.ndarray  # (T, n, 3)
    labels: Sequence[str] | None  # None: no POINT:LABELS (give it in ``extra``)
    rate: float = 100.0
    units: str | None = "mm"
    processor: int = INTEL
    storage: str = "float"  # or "int"
    scale: float = 0.1  # magnitude of POINT:SCALE for int storage
    invalid: np.ndarray | None = None  # (T, n) bool: fourth word -1
    analog: np.ndarray | None = None  # (T, A) values stored after the points
    analog_used: int | None = None  # ANALOG:USED; None: no ANALOG group at all
    analog_rate: float | None = None
    header_analog_total: int | None = None  # header word 3 (default A)
    header_analog_per_frame: int | None = None  # header word 10 (default 1 if A)
    first_frame: int = 1
    header_frames: int | None = None  # frame count in the header (default T)
    point_frames: int | None = None  # POINT:FRAMES (default T); -1 omits it
    model_outputs: dict[str, Sequence[str]] = field(default_factory=dict)
    extra: list[Param] = field(default_factory=list)
    param_blocks: int | None = None  # default: as many as needed
    #: block count written in the parameter header (default: the true one); smaller: the
    #: parameters run past the declared end (old writers)
    declared_param_blocks: int | None = None
    header_scale: float | None = None  # header scale (default: the scale the data use)
    param_scale: float | None = None  # POINT:SCALE (default: the scale the data use)
    header_rate: float | None = None  # header rate (default: POINT:RATE's)
    header_points: int | None = None  # header point count (default: POINT:USED's)
    data_start: int | None = None  # data block number (header and POINT:DATA_START)
    pad: bool = True  # pad the data to a whole block

    def params(self) -> list[Param]:
        T = self.points.shape[0]
        n = self.points.shape[1]
        scale = -1.0 if self.storage == "float" else abs(self.scale)
        frames = T if self.point_frames is None else self.point_frames
        ps = [
            Param("POINT", "USED", "int16", n),
            Param("POINT", "SCALE", "float", scale if self.param_scale is None
                  else self.param_scale),
            Param("POINT", "RATE", "float", self.rate),
            Param("POINT", "DATA_START", "int16", 0),  # patched in build()
        ]
        if self.labels is not None:
            ps.append(Param("POINT", "LABELS", "char", list(self.labels)))
        if frames != -1:
            ps.insert(3, Param("POINT", "FRAMES", "int16", frames))
        if self.units is not None:
            ps.append(Param("POINT", "UNITS", "char", self.units))
        for key, labs in self.model_outputs.items():
            ps.append(Param("POINT", key, "char", list(labs)))
        if self.analog_used is not None:
            ps.append(Param("ANALOG", "USED", "int16", self.analog_used))
            ps.append(Param("ANALOG", "RATE", "float",
                            self.analog_rate if self.analog_rate is not None else self.rate))
        return ps + list(self.extra)

    def build(self) -> bytes:
        proc = self.processor
        order = _order(proc)
        params = self.params()
        groups: list[str] = []
        for p in params:
            if p.group not in groups:
                groups.append(p.group)
        section = self._section(params, groups, data_block=0)
        n_blocks = self.param_blocks or max(1, math.ceil((len(section) + 4) / BLOCK))
        data_block = self.data_start if self.data_start is not None else 2 + n_blocks
        section = self._section(params, groups, data_block=data_block)
        declared = n_blocks if self.declared_param_blocks is None else \
            self.declared_param_blocks
        section = struct.pack("BBBB", 1, 0x50, declared, proc) + section
        section = section.ljust(n_blocks * BLOCK, b"\x00")

        T, n, _ = self.points.shape
        A = 0 if self.analog is None else self.analog.shape[1]
        header = bytearray(BLOCK)
        header[0] = 2
        header[1] = 0x50
        h_total = A if self.header_analog_total is None else self.header_analog_total
        h_per = (1 if A else 0) if self.header_analog_per_frame is None else \
            self.header_analog_per_frame
        h_frames = T if self.header_frames is None else self.header_frames
        last = self.first_frame + h_frames - 1
        h_points = n if self.header_points is None else self.header_points
        struct.pack_into(f"{order}HHHHH", header, 2, h_points, h_total, self.first_frame,
                         last & 0xFFFF, 0)
        scale = -1.0 if self.storage == "float" else abs(self.scale)
        header[12:16] = float_bytes([scale if self.header_scale is None else self.header_scale],
                                    proc)
        struct.pack_into(f"{order}HH", header, 16, data_block & 0xFFFF, h_per)
        header[20:24] = float_bytes([self.rate if self.header_rate is None else self.header_rate],
                                    proc)
        struct.pack_into(f"{order}H", header, 2 * 147, 12345)  # no label/range section

        data = self._data()
        out = bytes(header) + section
        gap = (data_block - 1) * BLOCK - len(out)
        out += b"\x00" * max(gap, 0)
        out = out[: (data_block - 1) * BLOCK] + data
        if self.pad and len(out) % BLOCK:
            out += b"\x00" * (BLOCK - len(out) % BLOCK)
        return out

    def _section(self, params: list[Param], groups: list[str], data_block: int) -> bytes:
        proc = self.processor
        order = _order(proc)
        out = bytearray()
        items: list[tuple[str, int, bytes]] = []
        for gid, g in enumerate(groups, start=1):
            items.append((g, -gid, b"\x00"))
            for p in params:
                if p.group != g:
                    continue
                if p.group == "POINT" and p.name == "DATA_START":
                    p = Param("POINT", "DATA_START", "int16", data_block)
                items.append((p.name, gid, p.body(proc) + b"\x00"))
        for k, (name, gid, body) in enumerate(items):
            raw = name.encode("latin-1")
            last = k == len(items) - 1
            out += struct.pack("bb", len(raw), gid) + raw
            out += struct.pack(f"{order}h", 0 if last else len(body) + 2) + body
        return bytes(out)

    def _data(self) -> bytes:
        proc = self.processor
        T, n, _ = self.points.shape
        invalid = np.zeros((T, n), bool) if self.invalid is None else self.invalid
        if self.storage == "float":
            block = np.zeros((T, n, 4))
            block[..., :3] = self.points
            block[..., 3] = np.where(invalid, -1.0, 0.0)
            parts = [block.reshape(T, 4 * n)]
            if self.analog is not None:
                parts.append(self.analog)
            frame = np.concatenate(parts, axis=1)
            return float_bytes(frame.ravel(), proc)
        block16 = np.zeros((T, n, 4), dtype=np.int64)
        block16[..., :3] = np.round(self.points / abs(self.scale))
        block16[..., 3] = np.where(invalid, -1, 0)
        parts16 = [block16.reshape(T, 4 * n)]
        if self.analog is not None:
            parts16.append(np.round(self.analog).astype(np.int64))
        return int16_bytes(np.concatenate(parts16, axis=1).ravel(), proc)


def sample_points(T: int = 20, n: int = 3, seed: int = 0, storage: str = "float",
                  scale: float = 0.1) -> np.ndarray:
    """Marker positions (T, n, 3) in mm that every format holds exactly.

    float32-exact values for float storage; multiples of ``scale`` (in int16 range)
    for int storage.
    """
    rng = np.random.default_rng(seed)
    pts = rng.uniform(-1500, 1500, size=(T, n, 3))
    if storage == "int":  # the file holds int16 times the float32 scale
        return np.round(pts / scale) * float(np.float32(scale))
    return pts.astype(np.float32).astype(np.float64)


# ------------------------------------------------------------------ hostile files
def param_bomb(dims: Sequence[int], ptype: int = 4, proc: int = INTEL) -> bytes:
    """A 1.5 KB file whose one parameter declares ``dims`` values, most of them missing."""
    order = _order(proc)
    header = bytearray(BLOCK)
    header[0], header[1] = 2, 0x50
    struct.pack_into(f"{order}HHHHH", header, 2, 1, 0, 1, 10, 0)
    header[12:16] = float_bytes([-1.0], proc)
    struct.pack_into(f"{order}HH", header, 16, 3, 0)
    header[20:24] = float_bytes([100.0], proc)
    sec = bytearray(struct.pack("BBBB", 1, 0x50, 1, proc))
    sec += struct.pack("bb", 5, -1) + b"POINT" + struct.pack(f"{order}h", 3) + b"\x00"
    body = struct.pack("bB", ptype, len(dims)) + bytes(dims) + b"\x01\x02\x03\x04" * 16
    sec += struct.pack("bb", 6, 1) + b"LABELS" + struct.pack(f"{order}h", 0) + body
    out = bytes(header) + bytes(sec)
    return out.ljust(3 * BLOCK - 24, b"\x00")  # ~1.5 KB, data "present" but short


def looping_parameters(back: int = 0) -> bytes:
    """A valid-looking file whose second parameter points back ``back`` bytes before itself
    (0: onto itself), a hang vector for readers that follow pointers blindly."""
    spec = Spec(sample_points(5, 2), ["A", "B"])
    raw = bytearray(spec.build())
    pos = BLOCK + 4  # first item: the POINT group
    items = []
    for _ in range(3):
        n = abs(struct.unpack_from("b", raw, pos)[0])
        step = struct.unpack_from("<h", raw, pos + 2 + n)[0]
        items.append((pos, n))
        pos = pos + 2 + n + step
    pos, n = items[2]
    struct.pack_into("<h", raw, pos + 2 + n, -(2 + n) - back)
    return bytes(raw)


def set_header_word(raw: bytes, word: int, value: int, proc: int = INTEL) -> bytes:
    """Overwrite 1-based 16-bit header word ``word``."""
    out = bytearray(raw)
    struct.pack_into(f"{_order(proc)}H", out, 2 * (word - 1), value & 0xFFFF)
    return bytes(out)


def find_param(raw: bytes, group_name: str, name: str, proc: int = INTEL) -> int:
    """Byte offset of the values of parameter ``GROUP:NAME`` in ``raw`` (a built file)."""
    order = _order(proc)
    pos = (raw[0] - 1) * BLOCK + 4
    groups: dict[int, str] = {}
    while True:
        n, gid = struct.unpack_from("bb", raw, pos)
        if n == 0:
            raise KeyError(name)
        n = abs(n)
        pname = raw[pos + 2:pos + 2 + n].decode("latin-1")
        step = struct.unpack_from(f"{order}h", raw, pos + 2 + n)[0]
        if gid < 0:
            groups[-gid] = pname
        elif groups.get(gid) == group_name and pname == name:
            ndims = raw[pos + 2 + n + 3]
            return pos + 2 + n + 4 + ndims
        if step == 0:
            raise KeyError(name)
        pos = pos + 2 + n + step


def set_param_int16(raw: bytes, group: str, name: str, value: int, proc: int = INTEL) -> bytes:
    out = bytearray(raw)
    struct.pack_into(f"{_order(proc)}h", out, find_param(raw, group, name, proc), value)
    return bytes(out)
