"""``dualkin robot ROBOT.urdf``: a URDF chain, its FK and IK on files (streamed)."""

from __future__ import annotations

import argparse
import re
import warnings
from collections.abc import Iterator
from dataclasses import dataclass
from typing import IO, Any

import numpy as np

from ..errors import DataWarning
from ._common import CLIError, output_set, positive_float, typed

#: Rows per chunk of the streamed --fk / --ik (memory stays bounded).
CHUNK_ROWS = 2048
#: Longest line of an input table (a longer one is an error, not a memory bomb).
MAX_LINE = 1 << 16
_SPLIT = re.compile(r"[,;\s]+")


def _cells(text: str) -> list[str]:
    """The non-empty cells of a line: a line with commas is CSV (quoted cells, and text cells
    with blanks such as the ``reason`` of an --ik table, stay one cell); other lines split
    at semicolons and blanks."""
    if "," not in text:
        return [c for c in _SPLIT.split(text) if c != ""]
    import csv

    return [c for c in (c.strip() for c in next(csv.reader([text]))) if c != ""]


def add_parser(sub: Any) -> None:
    """Register ``dualkin robot``."""
    pr = sub.add_parser(
        "robot", help="a URDF chain: joints, screws, FK and IK on files",
        description="Print the serial chain of a URDF from --base to --tip (joints, kinds, "
        "limits, each joint's screw at home and the tip's home pose). With --fk Q.csv, write "
        "the tip pose of each configuration (one row of joint values per line; a header of "
        "joint names may reorder the columns; only those are read, so --ik's output goes "
        "back in) as 16 numbers, the 4x4 matrix row-major (x y z qx qy qz qw with "
        "--pose-format quat). With --ik POSES.csv (16 or 12 numbers a row, or x y z qx qy qz "
        "qw, or t x y z qx qy qz qw), write a configuration per pose, with "
        "success, the position and rotation errors and the reason. Either input may also be a "
        ".npy array: (N, dof) configurations, or (N, 4, 4) poses. Rows are streamed; the "
        "output is written atomically and never over an existing file without --force.")
    pr.add_argument("urdf", help="the robot description (.urdf; xacro is not expanded)")
    pr.add_argument("--base", help="base link (default: the root)")
    pr.add_argument("--tip", help="tip link (default: the only leaf; needed for trees)")
    mode = pr.add_mutually_exclusive_group()
    mode.add_argument("--fk", metavar="Q.csv", help="configurations to tip poses (.csv or .npy)")
    mode.add_argument("--ik", metavar="POSES.csv",
                      help="tip poses to configurations (.csv or .npy)")
    pr.add_argument("-o", "--output", help="the .csv table of --fk or --ik")
    pr.add_argument("--position-tol", type=positive_float, default=1e-4,
                    help="IK position tolerance, in the URDF's unit (default 1e-4)")
    pr.add_argument("--rotation-tol", type=positive_float, default=1e-3,
                    help="IK rotation tolerance, radians (default 1e-3)")
    pr.add_argument("--pose-format", choices=("auto", "matrix", "tum", "quat"), default="auto",
                    help="pose rows: matrix (16 or 12 numbers, the 4x4 row-major), quat (x y z "
                    "qx qy qz qw, Hamilton, scalar last), tum (t x y z qx qy qz qw); --ik reads "
                    "it (auto: from the header or the row width), --fk writes it (auto: "
                    "matrix)")
    pr.add_argument("--seed", type=int, default=0, help="IK random starts' seed (default 0)")
    pr.add_argument("--force", action="store_true", help="overwrite an existing output")
    pr.set_defaults(func=_cmd_robot)


@dataclass(frozen=True)
class RobotArgs:
    """The options of ``dualkin robot``."""

    urdf: str
    base: str | None
    tip: str | None
    fk: str | None
    ik: str | None
    output: str | None
    position_tol: float
    rotation_tol: float
    pose_format: str
    seed: int
    force: bool


def _rows(path: str, width_ok: tuple[int, ...], pick: Any = None,
          npy: Any = None) -> Iterator[tuple[list[str] | None, np.ndarray]]:
    """Chunks (header or None, values (k, width)) of a numeric table, read line by line.

    With a header, ``pick(header)`` gives the indices of the columns to read (the others,
    e.g. ``success`` and ``reason`` of an --ik table, may hold text); the values are then
    those columns, in that order.  A ``.npy`` file is read whole by ``npy()`` (the hardened
    reader of dualkin.io: its header checked against its size) and given in chunks."""
    from .._text import printable
    from ..io._common import cells_to_array

    if npy is not None and path.lower().endswith(".npy"):
        values = npy()
        for i in range(0, len(values), CHUNK_ROWS):
            yield None, values[i:i + CHUNK_ROWS]
        return

    name = printable(path)
    try:
        fh: IO[str] = open(path, encoding="utf-8", newline="")
    except OSError as exc:
        raise CLIError(f"cannot read '{name}': {exc.strerror or exc}") from None
    header: list[str] | None = None
    width: int | None = None
    idx: list[int] | None = None  # the picked columns of a header
    with fh:
        lineno = 0
        rows: list[list[str]] = []
        lines: list[int] = []
        while True:
            try:
                line = fh.readline(MAX_LINE + 1)
            except UnicodeDecodeError:
                raise CLIError(f"'{name}' is not a text table (not UTF-8)") from None
            if len(line) > MAX_LINE:
                raise CLIError(f"'{name}': line {lineno + 1} is longer than {MAX_LINE} "
                               "characters")
            if not line:
                break
            lineno += 1
            text = line.split("#", 1)[0].strip()
            if not text:
                continue
            cells = _cells(text)
            if width is None:
                if not any(_is_number(c) for c in cells):
                    if header is not None:
                        raise CLIError(f"'{name}': line {lineno}: a second header line")
                    header = cells
                    if pick is not None:
                        idx = [int(i) for i in pick(header)]
                    continue
                width = len(header) if header is not None else len(cells)
                if header is None and width not in width_ok:
                    raise CLIError(f"'{name}': line {lineno}: {width} values a row, expected "
                                   + " or ".join(map(str, width_ok)))
            if len(cells) != width:
                raise CLIError(f"'{name}': line {lineno}: {len(cells)} values, expected "
                               f"{width}")
            if idx is not None:
                cells = [cells[i] for i in idx]
            rows.append(cells)
            lines.append(lineno)
            if len(rows) == CHUNK_ROWS:
                yield header, _values(rows, name, lines, header, idx, cells_to_array)
                rows, lines = [], []
        if rows:
            yield header, _values(rows, name, lines, header, idx, cells_to_array)
        elif width is None:
            raise CLIError(f"'{name}' holds no rows")


def _values(rows: list[list[str]], name: str, lines: list[int], header: list[str] | None,
            idx: list[int] | None, parse: Any) -> np.ndarray:
    from .._text import printable

    flat = [c for r in rows for c in r]
    width = len(rows[0])
    try:
        return np.asarray(parse(flat, rows, width, f"'{name}'", lines), dtype=float)
    except ValueError as exc:
        if header is None or idx is None:
            raise CLIError(str(exc)) from None
        for cells, line in zip(rows, lines, strict=True):  # name the picked column
            for cell, i in zip(cells, idx, strict=True):
                if cell.strip() and not _is_number(cell):
                    raise CLIError(f"'{name}': line {line}: column {printable(header[i])} is "
                                   f"'{printable(cell)}', not a number") from None
        raise CLIError(str(exc)) from None


class _CSV:
    """Chunks of columns (numbers, booleans, text) as CSV rows onto a binary file."""

    def __init__(self, fh: Any) -> None:
        self.fh = fh
        self.started = False

    def write(self, cols: dict[str, np.ndarray]) -> None:
        import csv
        import io

        buf = io.StringIO()
        wr = csv.writer(buf, lineterminator="\n")
        if not self.started:
            wr.writerow(list(cols))
            self.started = True
        cells = []
        for a in cols.values():
            a = np.asarray(a)
            if a.dtype.kind == "f":
                cells.append([repr(float(x)) for x in a.tolist()])
            elif a.dtype == np.bool_:
                cells.append(["true" if x else "false" for x in a.tolist()])
            else:
                cells.append([str(x) for x in a.tolist()])
        wr.writerows(zip(*cells, strict=True))
        self.fh.write(buf.getvalue().encode("utf-8"))


def _columns(header: list[str] | None, names: list[str], path: str, what: str) -> np.ndarray:
    """Indices of ``names`` in a header (other columns, e.g. ``index``, are ignored)."""
    from .._text import printable

    if header is None:
        return np.arange(len(names))
    twice = [n for n in names if header.count(n) > 1]
    if twice:
        raise CLIError(f"'{printable(path)}': the header names column "
                       f"{printable(twice[0])} {header.count(twice[0])} times")
    missing = [n for n in names if n not in header]
    if missing:
        raise CLIError(f"'{printable(path)}': the header has no column "
                       f"{', '.join(map(printable, missing[:5]))} ({what}: "
                       f"{', '.join(map(printable, names))})")
    return np.array([header.index(n) for n in names])


def _is_number(cell: str) -> bool:
    try:
        float(cell)
    except ValueError:
        return False
    return True


def _describe(chain: Any) -> str:
    from .._text import printable

    lines = [f"robot {printable(chain.name or '?')}: {printable(chain.base)} -> "
             f"{printable(chain.tip)}, {chain.dof} joint variable"
             + ("s" if chain.dof != 1 else "")
             + (f" ({len(chain.moving_names)} moving joints, mimic included)"
                if len(chain.moving_names) != chain.dof else "")]
    S = chain.screws
    var = dict(zip(chain.joint_names, range(chain.dof), strict=True))
    names = {n: printable(n) for n in (*chain.moving_names, *chain.joint_names)}
    width = min(max([24, *map(len, names.values())]), 64)  # whole names, up to 64 characters

    def cut(n: str) -> str:
        s = names[n]
        return s if len(s) <= width else s[:width - 1] + "…"

    head = (f"  {'joint':<{width}} {'kind':<11} {'lower':>9} {'upper':>9}   "
            f"{'screw at home: ω':<26} {'v':<26}")
    lines.append(head.rstrip())
    for j, name in enumerate(chain.moving_names):
        k = var.get(name)
        rule = ""
        if k is not None:
            kind, (lo, hi) = chain.kinds[k], chain.limits[k]
            lim = f"{lo:>9.4g} {hi:>9.4g}"
        else:  # θ = m q_source + o
            src = chain.joint_names[int(chain._src[j])]
            m, o = float(chain._mult[j]), float(chain._off[j])
            kind, lim = "mimic", " " * 19
            rule = f"   = {m:g} × {cut(src)}" + (f" {'+' if o >= 0 else '-'} {abs(o):g}"
                                                    if o else "")
        w = " ".join(f"{x:7.4f}" for x in S.real[j])
        v = " ".join(f"{x:7.4f}" for x in S.dual[j])
        lines.append(f"  {cut(name):<{width}} {kind:<11} {lim}   [{w}] [{v}]{rule}")
    for k, name in enumerate(chain.joint_names):  # off the path: moves its mimic joints only
        if name not in chain.moving_names:
            lo, hi = chain.limits[k]
            lines.append(f"  {cut(name):<{width}} {chain.kinds[k]:<11} {lo:>9.4g} "
                         f"{hi:>9.4g}   (off the path: moves the joints that mimic it)")
    M = chain.home
    lines.append("tip at home: position (" + ", ".join(f"{x:.6g}" for x in M.translation)
                 + "), rotation rows " + "; ".join(
                     " ".join(f"{x:.4f}" for x in row) for row in M.rotation))
    return "\n".join(lines)


def _cmd_robot(ns: argparse.Namespace) -> int:
    args = typed(RobotArgs, ns)
    from .._text import printable
    from ..errors import URDFError
    from ..kinematics import Chain

    if args.output is not None and args.fk is None and args.ik is None:
        raise CLIError("-o needs --fk or --ik")
    if (args.fk or args.ik) and args.output is None:
        raise CLIError("--fk and --ik need -o OUTPUT.csv")
    if args.fk and args.pose_format == "tum":
        raise CLIError("--fk writes no time stamps: --pose-format quat or matrix")
    inputs = [args.urdf] + [p for p in (args.fk, args.ik) if p]
    with output_set(args, inputs) as outputs:  # checked before any work
        out = outputs.add(args.output, suffixes=(".csv",)) if args.output else None
        try:
            chain = Chain.from_urdf(args.urdf, base=args.base, tip=args.tip)
        except URDFError as exc:  # the library's hint names its keywords, here the options
            from .._hints import spelled

            raise CLIError(spelled(exc.args[0] if exc.args else str(exc),
                                   lambda h: f"--{h.param}")) from None
        if out is None:
            print(_describe(chain))
            return 0
        n_rows = n_ok = 0
        with outputs.open(out) as fh:
            w = _CSV(fh)
            if args.fk:
                n_rows = _stream_fk(chain, args.fk, w, args.pose_format)
            else:
                assert args.ik is not None
                n_rows, n_ok = _stream_ik(chain, args.ik, w, args)
    what = (f"{n_rows} poses" if args.fk else
            f"{n_rows} configurations ({n_ok} converged, {n_rows - n_ok} not)")
    print(f"wrote {what} to {printable(str(out))}")
    return 0


_QUAT = ["x", "y", "z", "qx", "qy", "qz", "qw"]
#: header names of pose columns, lower-cased, and what they are
_POSE_ALIASES = {**{c: c for c in _QUAT}, "tx": "x", "ty": "y", "tz": "z",
                 "t": "t", "time": "t", "timestamp": "t", "stamp": "t"}


def _stream_fk(chain: Any, path: str, w: Any, pose_format: str = "auto") -> int:

    n = 0

    def pick(header: list[str]) -> np.ndarray:
        return _columns(header, list(chain.joint_names), path, "the joints")

    lo, hi = chain.limits[:, 0], chain.limits[:, 1]
    outside = 0
    first: tuple[int, int, float] | None = None  # (row, joint, value) of the first one
    from ..io.poses import read_npy_rows

    def npy() -> np.ndarray:
        return read_npy_rows(path, chain.dof, "configurations")

    for _, q in _rows(path, (chain.dof,), pick, npy):
        off = (q < lo) | (q > hi)
        bad = np.flatnonzero(off.any(axis=1))
        if bad.size:
            outside += int(bad.size)
            if first is None:
                j = int(np.flatnonzero(off[bad[0]])[0])
                first = (n + int(bad[0]), j, float(q[bad[0], j]))
        cols: dict[str, np.ndarray] = {}  # a pose file (dualkin screw and --ik read it)
        if pose_format == "quat":
            quat, xyz = chain.fk(q).as_quaternion_translation(scalar_first=False)
            for k, c in enumerate(_QUAT):
                cols[c] = xyz[:, k] if k < 3 else quat[:, k - 3]
        else:
            T = chain.fk(q).as_matrix().reshape(-1, 16)
            for k in range(16):
                cols[f"t{k // 4}{k % 4}"] = T[:, k]
        w.write(cols)
        n += len(q)
    if first is not None:
        r, j, v = first
        warnings.warn(
            f"{outside} of {n} configurations are outside the joint limits (the first: "
            f"configuration {r}, {chain.joint_names[j]} = {v:g} not in [{lo[j]:g}, {hi[j]:g}]); "
            "their poses are written as computed", DataWarning, stacklevel=2)
    return n


def _stream_ik(chain: Any, path: str, w: Any, args: RobotArgs) -> tuple[int, int]:
    from .._text import printable

    n = ok = 0
    rng = np.random.default_rng(args.seed)
    names = [f"t{k // 4}{k % 4}" for k in range(16)]
    # the table's own columns never take a joint's name (a joint named "success" lost its
    # column to the flags; one named "index" replaced the row numbers): "ik_success", …
    own = {}
    for key in ("index", "t", "success", "position_error", "rotation_error", "iterations",
                "reason"):
        col = key
        while col in chain.joint_names:
            col = "ik_" + col
        own[key] = col

    fmt = args.pose_format
    widths = {"auto": (16, 12, 8, 7), "matrix": (16, 12), "tum": (8,), "quat": (7,)}[fmt]

    def pick(header: list[str]) -> np.ndarray:
        nonlocal fmt
        canon = [_POSE_ALIASES.get(h.strip().lower(), h) for h in header]
        if fmt == "auto":
            fmt = ("matrix" if "t00" in header else "tum" if "t" in canon and "qw" in canon
                   else "quat" if "qw" in canon else "matrix")
        if fmt == "matrix":
            return _columns(header, names if "t30" in header else names[:12], path,
                            "the matrix entries")
        return _columns(canon, (["t"] if fmt == "tum" else []) + _QUAT, path,
                        "the pose columns (any case; tx ty tz for x y z; time or timestamp "
                        "for t)")

    from ..io.poses import read_poses

    def npy() -> np.ndarray:
        nonlocal fmt
        if fmt in ("tum", "quat"):
            raise CLIError(f"'{printable(path)}': a .npy file holds 4x4 matrices, not "
                           f"{fmt} rows")
        fmt = "matrix"
        return read_poses(path).reshape(-1, 16)

    for _, rows in _rows(path, widths, pick, npy):
        if fmt == "auto":  # no header: the row width says
            fmt = {16: "matrix", 12: "matrix", 8: "tum", 7: "quat"}[rows.shape[1]]
        stamps = rows[:, 0] if fmt == "tum" else None
        if fmt in ("tum", "quat"):
            target = _quat_targets(rows[:, -7:], path, n)
        else:
            if rows.shape[1] == 12:
                rows = np.concatenate([rows, np.tile([0.0, 0.0, 0.0, 1.0], (len(rows), 1))],
                                      1)
            target = _matrix_targets(rows.reshape(-1, 4, 4), path, n)
        sol = chain.ik(target, position_tol=args.position_tol, rotation_tol=args.rotation_tol,
                       seed=rng)
        cols: dict[str, np.ndarray] = {own["index"]: np.arange(n, n + len(rows))}
        if stamps is not None:
            cols[own["t"]] = stamps
        for k, name in enumerate(chain.joint_names):
            cols[name] = sol.q[:, k]
        for key, val in (("success", sol.success), ("position_error", sol.position_error),
                         ("rotation_error", sol.rotation_error),
                         ("iterations", sol.iterations), ("reason", sol.reason)):
            cols[own[key]] = val
        w.write(cols)
        n += len(rows)
        ok += int(np.count_nonzero(sol.success))
    if ok < n:
        warnings.warn(f"{n - ok} of {n} targets did not converge within the tolerances: their "
                      "rows have success false and a reason", DataWarning, stacklevel=2)
    return n, ok


def _quat_targets(rows: np.ndarray, path: str, n: int) -> Any:
    """Displacements from rows x y z qx qy qz qw (unit quaternions within 0.5, normalised);
    a row that is not one is an error naming its target number.  A row with a non-finite
    entry (a tracker's lost frame) is a NaN target, as a non-finite matrix is: its IK row
    says "target has non-finite entries"."""
    from .._text import printable
    from ..kinematics import Displacement

    finite = np.all(np.isfinite(rows), axis=1)
    rows = np.where(finite[:, None], rows, np.nan)
    xyz, quat = rows[:, :3], rows[:, 3:]
    norm = np.linalg.norm(quat, axis=1)
    bad = finite & ~((norm > 0.5) & (norm < 1.5))
    if np.any(bad):
        i = int(np.flatnonzero(bad)[0])
        raise CLIError(f"'{printable(path)}': target {n + i} (data row {n + i + 1}): not a "
                       f"position and a unit quaternion (norm {norm[i]:.3g})")
    return Displacement.from_quaternion_translation(quat / norm[:, None], xyz,
                                                    scalar_first=False)


def _matrix_targets(T: np.ndarray, path: str, n: int) -> Any:
    """Displacements from 4x4 matrices; a bad one is an error naming its target number."""
    from .._text import printable
    from ..kinematics import Displacement

    finite = np.all(np.isfinite(T.reshape(-1, 16)), axis=1)
    T = np.where(finite[:, None, None], T, np.nan)
    try:
        return Displacement.from_matrix(T)
    except ValueError:
        for i in range(len(T)):  # name the first bad target (the error path only)
            try:
                Displacement.from_matrix(T[i])
            except ValueError as exc:
                msg = str(exc).replace("from_matrix: ", "").replace(
                    " at batch index ()", "").replace("; worst at index ()", ";")
                raise CLIError(f"'{printable(path)}': target {n + i} (data row {n + i + 1}"
                               f"): {msg}") from None
        raise
