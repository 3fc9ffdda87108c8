"""A whole study at once: the helical-axis analysis of many recordings, one row per trial.

:func:`batch_axes` runs :func:`dualkin.biomech.trial.analyse_axes` — the very function behind
``dualkin axes`` — on every recording of a study, in local processes or on a Dask cluster, and
returns a :class:`BatchTable`: one record per trial with the trial's mean axis, its spread and
(with a bootstrap) its uncertainty, plus the columns of a manifest (subject, side, condition …).
``dualkin batch`` is its command line.  Guarantees:

* A bad or unreadable file never stops the batch: its row has ``status`` ``"error"`` and the one
  line ``dualkin axes`` would print after ``dualkin: error:``.
* Every ok row equals what ``dualkin axes FILE --seed SEED`` reports for that file (same options;
  ``SEED`` is the row's ``seed`` column): both call the same function on the same data.
* Results do not depend on the number of workers, their order or the scheduler: rows are in input
  order, and each trial's bootstrap seed is derived from its name (:func:`trial_seed`).
* With an ``output`` the table is rewritten atomically after every ``chunk`` completed trials and
  when interrupted, so a killed batch loses at most one chunk and Ctrl-C leaves a valid table;
  ``resume=True`` recomputes only the trials that are new or failed.

Units: every length is in ``units`` (default mm, whatever the files use), angles in degrees.
Coordinates: each trial's axis is expressed in its reference segment's frame, with the
laboratory's coordinates at the trial's ``reference_frame`` (the laboratory frame when there is
no reference segment).  Frames: ``start``, ``stop`` (included), ``reference_frame`` and the
``first_frame``, ``last_frame`` and ``reference_frame`` columns are each file's frame numbers
(what Nexus and QTM show), as on the command line.  See ``docs/batch.md``.

Modules: :mod:`~dualkin.study.inputs` (files, directories, patterns, the manifest, seeds),
:mod:`~dualkin.study.trials` (one trial, as ``dualkin axes`` runs it),
:mod:`~dualkin.study.executors` (in-process, worker processes, Dask),
:mod:`~dualkin.study.run` (:func:`batch_axes`: resume, chunks, Ctrl-C),
:mod:`~dualkin.study.columns` and :mod:`~dualkin.study.table` (the table; its files are
written and read by :mod:`dualkin.io.tables`), :mod:`~dualkin.study.groups` (the per-group
summary; its statistics are :mod:`dualkin.biomech.groups`).
"""

from __future__ import annotations

from ..biomech.groups import GroupSummary
from .columns import COLUMNS
from .inputs import KNOWN_EXTENSIONS, trial_seed
from .run import OUTPUT_FORMATS, BatchInterrupted, batch_axes
from .table import BatchTable

__all__ = [
    "COLUMNS",
    "KNOWN_EXTENSIONS",
    "OUTPUT_FORMATS",
    "BatchInterrupted",
    "BatchTable",
    "GroupSummary",
    "batch_axes",
    "trial_seed",
]
