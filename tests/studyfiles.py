"""A simulated study for the batch tests, written with dualkin's own TRC and C3D writers.

``make_study(folder)`` writes simulated elbows with known axes
(:func:`dualkin.demo.simulate_joint`), one axis per subject, in ``S01/…``, ``S02/…``
sub-folders; ``write_bad_files(folder)`` writes files no analysis can use.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from dualkin.demo import simulate_joint
from dualkin.io import write_c3d, write_trc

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
    good_trc, good_c3d = folder / "_good.trc", folder / "_good.c3d"
    write_trc(good_trc, demo.markers)
    write_c3d(good_c3d, demo.markers)
    text, raw = good_trc.read_text(), good_c3d.read_bytes()
    good_trc.unlink()
    good_c3d.unlink()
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
    bad["truncated_c3d"].write_bytes(raw[:600])  # cut in its parameters: nothing to read
    bad["truncated"].write_text("".join(lines[:3]))  # the header cut short
    bad["empty"].write_text("")
    label_less = lines[:3] + ["Frame#\tTime\t\n"] + lines[4:]
    bad["labelless"].write_text("".join(label_less).replace("\t8\tmm", "\t0\tmm", 1))
    bad["one_frame"].write_text("".join(lines[:7]).replace("\t40\t8\tmm", "\t1\t8\tmm", 1))
    bad["wrong_labels"].write_text(text.replace("ForearmR", "HandR"))
    bad["garbage"].write_bytes(b"\x00\x01\x02 not a marker file")
    return bad
