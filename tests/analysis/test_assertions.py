"""The pytest helpers pass on good runs and fail with the time and value where they failed."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import pytest
from analysis_runs import SHORT, BagFactory

from rail_abs_sim.analysis.assertions import (
    assert_no_messages_lost,
    assert_no_supervision_events,
    assert_no_wheel_lock,
    assert_slip_below,
    assert_stop_time_between,
    assert_stopping_distance_below,
    load,
)
from rail_abs_sim.analysis.metrics import SIM, TRUTH


def test_helpers_pass_on_a_good_run(short_bag: Path) -> None:
    data = load(short_bag)
    assert_no_wheel_lock(data)
    assert_slip_below(data, 0.25)
    assert_stopping_distance_below(data, 51.0)
    assert_stop_time_between(data, 10.5, 11.5)
    assert_no_supervision_events(data)
    assert_no_messages_lost(data)


def test_wheel_lock_message(synthetic_bag: BagFactory) -> None:
    bag = synthetic_bag(replace(SHORT, locks=((1, 3.0, 4.5),), topics=(TRUTH,)))
    with pytest.raises(
        AssertionError,
        match=r"axle 1 at t=3\.000 s for 1\.500 s \(omega=0\.000 rad/s, V=8\.000 m/s\)",
    ):
        assert_no_wheel_lock(bag)


def test_slip_message_gives_first_and_worst(short_bag: Path) -> None:
    # slip = 0.1 + 0.1 sin(2 pi (t - 1)) first exceeds 0.15 at t = 1 + 1/12 s -> sample 1.09 s.
    with pytest.raises(
        AssertionError, match=r"slip 0\.15\d+ > 0\.15 on axle 0 at t=1\.090 s.*worst 0\.2000"
    ):
        assert_slip_below(short_bag, 0.15)


def test_stopping_distance_message(short_bag: Path) -> None:
    with pytest.raises(
        AssertionError,
        match=r"stopping distance 50\.000 m >= 40 m.*onset at t=1\.000 s, stopped at t=10\.990 s",
    ):
        assert_stopping_distance_below(short_bag, 40.0)


def test_stop_time_message(short_bag: Path) -> None:
    with pytest.raises(AssertionError, match=r"at rest at t=10\.990 s, outside \[13, 14\] s"):
        assert_stop_time_between(short_bag, 13.0, 14.0)


def test_no_stop_message(synthetic_bag: BagFactory) -> None:
    bag = synthetic_bag(replace(SHORT, duration=6.0, topics=(TRUTH, "/rail/brake/demand")))
    with pytest.raises(AssertionError, match=r"did not stop: V=5\.010 m/s at the end, t=5\.990 s"):
        assert_stopping_distance_below(bag, 100.0)


def test_supervision_message(synthetic_bag: BagFactory) -> None:
    bag = synthetic_bag(replace(SHORT, events=((2.5, 2, 1, 3.2),), topics=("/rail/brake/status",)))
    with pytest.raises(
        AssertionError, match=r"vent_timeout on axle 1 at t=2\.500 s \(value 3\.2\)"
    ):
        assert_no_supervision_events(bag)
    assert_no_supervision_events(bag, kinds=(1,))


def test_messages_lost_message(synthetic_bag: BagFactory) -> None:
    bag = synthetic_bag(replace(SHORT, dropped_truth_steps=(3,), topics=(TRUTH, SIM)))
    with pytest.raises(AssertionError, match=r"/rail/truth/state: 1"):
        assert_no_messages_lost(bag)


def test_missing_topic_fails_with_reason(synthetic_bag: BagFactory) -> None:
    bag = synthetic_bag(replace(SHORT, topics=(TRUTH,)))
    with pytest.raises(AssertionError, match=r"cannot check: needs /rail/brake/status"):
        assert_no_supervision_events(bag)
