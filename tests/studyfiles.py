"""Test-side writers of simulated recordings (TRC; C3D through ``c3dgen``) for the batch tests.

A tiny TRC writer (tab separated, five header lines, NaN as empty cells, every number with
``repr`` so that it reads back exactly) and a study generator: ``make_study(folder)`` writes
simulated elbows with known axes (:func:`dualkin.demo.simulate_joint`), one axis per subject,
in ``S01/…``, ``S02/…`` sub-folders.  Also used by ``benchmarks/bench_batch.py``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from dualkin.demo import simulate_joint


def trc_text(labels, points, rate: float, units: str = "mm", name: str = "trial.trc") -> str:
    """The text of a TRC file with ``points`` of shape (T, n, 3) (NaN: empty cells)."""
    points = np.asarray(points, dtype=np.float64)
    T, n = points.shape[:2]
    head = [
        f"PathFileType\t4\t(X/Y/Z)\t{name}",
        "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\t"
        "OrigDataStartFrame\tOrigNumFrames",
        f"{rate:g}\t{rate:g}\t{T}\t{n}\t{units}\t{rate:g}\t1\t{T}",
        "Frame#\tTime\t" + "\t".join(f"{lab}\t\t" for lab in labels),
        "\t\t" + "\t".join(f"X{i + 1}\tY{i + 1}\tZ{i + 1}" for i in range(n)),
        "",
    ]
    flat = points.reshape(T, 3 * n)
    cells = np.where(np.isnan(flat), "", np.vectorize(repr)(flat.tolist()).astype(str))
    body = [f"{k + 1}\t{k / rate!r}\t" + "\t".join(row) for k, row in enumerate(cells)]
    return "\n".join(head + body) + "\n"


def write_trc(path: Path, markers) -> None:
    """Write a :class:`~dualkin.io.MarkerData` as a TRC file."""
    path.write_text(trc_text(markers.labels, markers.points, markers.rate, markers.units,
                             path.name))


def c3d_bytes(markers) -> bytes:
    """The bytes of a C3D file (float storage, Intel) of a :class:`~dualkin.io.MarkerData`,
    built by the test-side writer ``c3dgen`` (gaps as invalid samples)."""
    from c3dgen import Spec

    pts = np.asarray(markers.points, dtype=np.float64)
    gap = np.isnan(pts).any(axis=-1)
    return Spec(points=np.where(gap[..., None], 0.0, pts), labels=list(markers.labels),
                rate=float(markers.rate), units=markers.units, invalid=gap).build()


def write_c3d(path: Path, markers) -> None:
    """Write a :class:`~dualkin.io.MarkerData` as a C3D file."""
    path.write_bytes(c3d_bytes(markers))


#: One hinge axis per subject, in the arm frame (directions about +z, tilted differently).
SUBJECT_AXES = {
    "S01": (0.06, -0.10, 1.0),
    "S02": (-0.05, 0.08, 1.0),
    "S03": (0.15, 0.02, 1.0),
    "S04": (0.0, -0.2, 1.0),
}


@dataclass(frozen=True)
class Good:
    """A simulated trial written to ``path``, with its true axis in the table's coordinates."""

    path: Path
    subject: str
    direction: np.ndarray


def make_study(folder: Path, *, per_subject: int = 6, n_frames: int = 120,
               noise_mm: float = 0.3, c3d: bool = True) -> list[Good]:
    """Write ``per_subject`` simulated trials for each of the subjects in ``SUBJECT_AXES``
    (the first of each as a C3D file when ``c3d``, the others as TRC).

    Returns the trials and their true axis directions in lab coordinates at frame 0 (the
    coordinates of the batch table: the arm frame with the lab's coordinates at frame 0).
    """
    out = []
    for s, (subject, axis) in enumerate(SUBJECT_AXES.items()):
        sub = folder / subject
        sub.mkdir(parents=True, exist_ok=True)
        for k in range(per_subject):
            demo = simulate_joint(n_frames=n_frames, axis_direction=axis, noise_mm=noise_mm,
                                  seed=100 * s + k, cycles=1.0)
            ext = ".c3d" if c3d and k == 0 else ".trc"
            path = sub / f"elbow_{k + 1}{ext}"
            (write_c3d if ext == ".c3d" else write_trc)(path, demo.markers)
            out.append(Good(path, subject, demo.axis_in_lab(0)[0]))
    return out


def write_bad_files(folder: Path) -> dict[str, Path]:
    """Files that no analysis can use: truncated (TRC and C3D), empty, label-less, one frame,
    wrong labels, binary."""
    folder.mkdir(parents=True, exist_ok=True)
    demo = simulate_joint(n_frames=40, seed=7)
    text = trc_text(demo.markers.labels, demo.markers.points, 100.0)
    lines = text.splitlines(keepends=True)
    bad = {
        "truncated": folder / "truncated.trc",
        "empty": folder / "empty.trc",
        "labelless": folder / "labelless.trc",
        "one_frame": folder / "one_frame.trc",
        "wrong_labels": folder / "wrong_labels.trc",
        "garbage": folder / "garbage.trc",
        "truncated_c3d": folder / "truncated.c3d",
    }
    raw = c3d_bytes(demo.markers)
    bad["truncated_c3d"].write_bytes(raw[: len(raw) // 2])
    bad["truncated"].write_text("".join(lines[:3]))  # the header cut short
    bad["empty"].write_text("")
    label_less = lines[:3] + ["Frame#\tTime\t\n"] + lines[4:]
    bad["labelless"].write_text("".join(label_less).replace("\t8\tmm", "\t0\tmm", 1))
    bad["one_frame"].write_text("".join(lines[:7]).replace("\t40\t8\tmm", "\t1\t8\tmm", 1))
    bad["wrong_labels"].write_text(text.replace("ForearmR", "HandR"))
    bad["garbage"].write_bytes(b"\x00\x01\x02 not a marker file")
    return bad
