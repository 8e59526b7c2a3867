"""The recorder's end-of-run check: which commands missing from the bag a dying controller took
along (rail_abs_sim.nodes.recorder.died_with_sender)."""

from __future__ import annotations

import pytest

from rail_abs_sim.nodes.recorder import died_with_sender


@pytest.mark.parametrize(
    ("gaps", "missed", "explained"),
    [
        pytest.param(set(), {5, 6}, set(), id="nothing missing"),
        pytest.param({4}, {5, 6, 7}, {4}, id="the last command before the death"),
        pytest.param(
            {1146, 1147, 1148, 1149, 1150},
            set(range(1151, 1371)),
            {1146, 1147, 1148, 1149, 1150},
            id="five in flight to a recorder behind (CI, 100 Hz at FIFO)",
        ),
        pytest.param({4}, set(), set(), id="a gap followed by an answered step"),
        pytest.param({4, 5}, {7}, set(), id="a run followed by an answered step"),
        pytest.param({2, 4, 5}, {6}, {4, 5}, id="an earlier gap stays a loss"),
    ],
)
def test_only_a_run_of_gaps_that_ends_in_a_missed_step_is_explained(gaps, missed, explained):
    assert died_with_sender(gaps, missed) == explained
