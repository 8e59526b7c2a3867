"""Fixtures of the analysis tests: synthetic bags written once per session with BagWriter."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest

from rail_abs_sim.analysis.synthetic import SyntheticRun, write_synthetic_bag

# A short full stop: 10 m/s at 1 m/s^2 from t = 1 s, at rest at t = 11 s, bag ends at 12 s.
SHORT = SyntheticRun(duration=12.0, v0=10.0, decel=1.0, onset=1.0)

BagFactory = Callable[[SyntheticRun], Path]


@pytest.fixture(scope="session")
def synthetic_bag(tmp_path_factory: pytest.TempPathFactory) -> BagFactory:
    """Path of the bag of a SyntheticRun, written on first use and then reused."""
    written: dict[SyntheticRun, Path] = {}

    def make(run: SyntheticRun) -> Path:
        if run not in written:
            path = tmp_path_factory.mktemp("synthetic") / "bag"
            write_synthetic_bag(path, run)
            written[run] = path
        return written[run]

    return make


@pytest.fixture(scope="session")
def short_bag(synthetic_bag: BagFactory) -> Path:
    return synthetic_bag(SHORT)
