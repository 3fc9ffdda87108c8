"""Shared pytest configuration: Hypothesis profiles and common fixtures.

Profiles (select with the environment variable ``HYPOTHESIS_PROFILE``):

- ``ci`` (default): 40 examples per test, no deadline, failure blobs printed.  Under CI
  (environment variable ``CI`` set) the examples are derandomized, so a CI run is
  reproducible; local runs draw fresh examples every time and keep exploring.
- ``dev``: 200 examples per test, for a more thorough local run.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, settings

from strategies import BATCH_SHAPES

IN_CI = bool(os.environ.get("CI"))
settings.register_profile(
    "ci",
    max_examples=40,
    deadline=None,
    print_blob=True,
    suppress_health_check=[HealthCheck.too_slow],
    derandomize=IN_CI,
    database=None if IN_CI else settings.default.database,
)
settings.register_profile("dev", parent=settings.get_profile("ci"), max_examples=200,
                          derandomize=False)
PROFILE = os.environ.get("HYPOTHESIS_PROFILE", "ci")
settings.load_profile(PROFILE)

#: Seed of the ``rng`` fixture (override with ``DUALKIN_TEST_SEED``).
SEED = int(os.environ.get("DUALKIN_TEST_SEED", "20240531"))


def pytest_report_header(config: pytest.Config) -> str:
    return (f"hypothesis profile: {PROFILE}{' (derandomized)' if IN_CI else ''}, "
            f"rng seed: {SEED}")


@pytest.fixture
def rng() -> np.random.Generator:
    """A numpy generator with a fixed seed (fresh for every test)."""
    return np.random.default_rng(SEED)


@pytest.fixture(params=BATCH_SHAPES, ids=str)
def batch_shape(request: pytest.FixtureRequest) -> tuple[int, ...]:
    """Each of the batch shapes (), (1,), (3, 1, 2) in turn."""
    return request.param


# ------------------------------------------------------- the CLI's synthetic recording
@pytest.fixture(scope="session")
def synthetic_csv(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The demo's arm and forearm (``Sim:ArmR1..4``, ``Sim:ForearmR1..4``) plus three
    markers without any data (``Sim:Ghost1..3``), 120 frames at 100 Hz, as a Vicon CSV."""
    from cli_helpers import _write_vicon_csv
    from dualkin.demo import simulate_joint

    demo = simulate_joint(n_frames=120, seed=1)
    md = demo.markers
    ghosts = np.full((md.n_frames, 3, 3), np.nan)
    points = np.concatenate([np.asarray(md.points), ghosts], axis=1)
    labels = [f"Sim:{lab}" for lab in md.labels] + ["Sim:Ghost1", "Sim:Ghost2", "Sim:Ghost3"]
    path = tmp_path_factory.mktemp("synthetic") / "sim.csv"
    _write_vicon_csv(path, labels, points, md.rate)
    return path


@pytest.fixture
def sim(synthetic_csv: Path, tmp_path: Path) -> Path:
    """A private copy of the synthetic recording in this test's tmp_path."""
    dst = tmp_path / "sim.csv"
    shutil.copyfile(synthetic_csv, dst)
    return dst
