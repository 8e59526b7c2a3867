"""compare_commands catches a changed controller threshold and reports the first divergence."""

from __future__ import annotations

from dataclasses import replace

import pytest
from analysis_runs import SHORT, BagFactory

from rail_abs_sim.analysis.metrics import COMMAND
from rail_abs_sim.analysis.regression import Divergence, compare_commands

RECORDED = replace(SHORT, topics=(COMMAND,))


def test_identical_commands_do_not_diverge(synthetic_bag: BagFactory) -> None:
    assert compare_commands(synthetic_bag(RECORDED), synthetic_bag(RECORDED)) is None


@pytest.mark.parametrize(
    ("threshold", "step", "expected", "got"),
    [
        (0.15, 109, 0, 2),  # slip first exceeds 0.15 at t = 1 + 1/12 s: vents earlier
        (0.19, 115, 2, 0),  # 0.18 is exceeded from t = 1.148 s, 0.19 only from 1.178 s
    ],
)
def test_changed_threshold_is_caught_at_the_first_divergence(
    synthetic_bag: BagFactory, threshold: float, step: int, expected: int, got: int
) -> None:
    replayed = synthetic_bag(replace(RECORDED, threshold=threshold))
    divergence = compare_commands(synthetic_bag(RECORDED), replayed)
    assert divergence is not None
    assert divergence.time == pytest.approx(step / 100)
    assert divergence == Divergence(step, divergence.time, 0, "mode", expected, got)
    assert f"mode diverges at step {step}" in str(divergence)


def test_pressure_divergence_without_modes(synthetic_bag: BagFactory) -> None:
    replayed = synthetic_bag(replace(RECORDED, threshold=0.15))
    divergence = compare_commands(synthetic_bag(RECORDED), replayed, compare_mode=False)
    assert divergence is not None and divergence.field == "pressure"
    assert (divergence.step, divergence.expected, divergence.got) == (109, 380_000.0, 0.0)
    assert compare_commands(synthetic_bag(RECORDED), replayed, compare_mode=False, atol=4e5) is None


def test_missing_and_extra_steps(synthetic_bag: BagFactory) -> None:
    shorter = synthetic_bag(replace(RECORDED, duration=5.0))
    missing = compare_commands(synthetic_bag(RECORDED), shorter)
    assert missing is not None and (missing.field, missing.step) == ("missing", 500)
    assert compare_commands(shorter, synthetic_bag(RECORDED)) is None
    extra = compare_commands(shorter, synthetic_bag(RECORDED), allow_extra=False)
    assert extra is not None and (extra.field, extra.step) == ("extra", 500)


def test_axle_count_divergence(synthetic_bag: BagFactory) -> None:
    divergence = compare_commands(
        synthetic_bag(RECORDED), synthetic_bag(replace(RECORDED, n_axles=3))
    )
    assert divergence is not None and (divergence.field, divergence.step) == ("axle_count", 0)
    assert (divergence.expected, divergence.got) == (2, 3)
