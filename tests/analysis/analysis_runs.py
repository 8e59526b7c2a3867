"""Synthetic runs shared by the analysis tests (a uniquely named module, unlike conftest)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from rail_abs_sim.analysis.synthetic import SyntheticRun

# A short full stop: 10 m/s at 1 m/s^2 from t = 1 s, at rest at t = 11 s, bag ends at 12 s.
SHORT = SyntheticRun(duration=12.0, v0=10.0, decel=1.0, onset=1.0)

BagFactory = Callable[[SyntheticRun], Path]
