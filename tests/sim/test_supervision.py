"""The emulated safety monitor: bad commands, stale commands and the vent timer."""

from __future__ import annotations

import math

import pytest

from rail_abs_sim.supervision import (
    COMMAND_CLAMPED,
    COMMAND_REJECTED,
    RELEASED,
    STALE_COMMAND,
    SUPERVISION_NONE,
    SUPERVISION_REFUSED,
    SUPERVISION_STALE,
    SUPERVISION_VENT_TIMEOUT,
    VENT_TIMEOUT,
    SupervisionParameterError,
    SupervisionParams,
    Supervisor,
)

DEMAND = 3.0e5  # Pa
DT = 0.01  # s


def kinds(state):
    return [event.kind for event in state.events]


def test_fresh_command_reaches_the_valve():
    sup = Supervisor(2)
    assert sup.accept([DEMAND, 0.0], 0.0, DEMAND)
    state = sup.valve(0.0, DEMAND)
    assert state.pressure == (DEMAND, 0.0)
    assert state.supervision == (SUPERVISION_NONE, SUPERVISION_NONE)
    assert state.events == ()


def test_stale_command_hands_back_to_demand_and_releases_on_a_fresh_one():
    sup = Supervisor(1, SupervisionParams(command_timeout=0.05))
    sup.accept([0.0], 0.0, DEMAND)
    states = [sup.valve(k * DT, DEMAND) for k in range(10)]
    stale_at = next(k for k, s in enumerate(states) if s.supervision == (SUPERVISION_STALE,))
    assert stale_at == 6  # age 0.06 s > 0.05 s
    assert kinds(states[stale_at]) == [STALE_COMMAND]
    assert states[stale_at].pressure == (DEMAND,)
    assert all(kinds(s) == [] for s in states[stale_at + 1 :])
    sup.accept([0.0], 10 * DT, DEMAND)
    fresh = sup.valve(10 * DT, DEMAND)
    assert kinds(fresh) == [RELEASED]
    assert fresh.pressure == (0.0,)


def test_no_command_at_all_is_stale():
    state = Supervisor(1).valve(0.0, DEMAND)
    assert state.pressure == (DEMAND,)
    assert state.supervision == (SUPERVISION_STALE,)


def test_vent_timer_hands_back_after_max_vent_time():
    sup = Supervisor(1, SupervisionParams(max_vent_time=0.5))
    events_at = {}
    for k in range(80):
        sup.accept([0.0], k * DT, DEMAND)
        state = sup.valve(k * DT, DEMAND)
        if state.events:
            events_at[k] = (kinds(state), state.pressure, state.supervision)
    assert list(events_at) == [51]  # vented since t = 0: 0.51 s > 0.5 s
    assert events_at[51] == ([VENT_TIMEOUT], (DEMAND,), (SUPERVISION_VENT_TIMEOUT,))
    sup.accept([DEMAND], 80 * DT, DEMAND)
    released = sup.valve(80 * DT, DEMAND)
    assert kinds(released) == [RELEASED]
    assert released.vent_time == (0.0,)


@pytest.mark.parametrize(
    ("pressure", "mode", "reason"),
    [
        ([math.nan], None, "not finite"),
        ([math.inf], None, "not finite"),
        ([-math.inf], None, "not finite"),
        ([1.0, 2.0], None, "2 pressures for 1 axle"),
        ([], None, "0 pressures for 1 axle"),
        ([-5.0e5], None, "negative"),
        ([-1e-9], None, "negative"),
        ([1.0e5], [99], "mode[0] = 99 is unknown"),
        ([1.0e5], [0, 0], "2 valve modes for 1 axle"),
    ],
)
def test_an_impossible_command_is_refused_and_the_valves_follow_the_demand(pressure, mode, reason):
    sup = Supervisor(1)
    sup.accept([1.0e5], 0.0, DEMAND)
    assert not sup.accept(pressure, 0.01, DEMAND, mode)
    assert not sup.accept(pressure, 0.02, DEMAND, mode)
    state = sup.valve(0.02, DEMAND)
    assert state.pressure == (DEMAND,)  # the fallback, not the previous command
    assert state.supervision == (SUPERVISION_REFUSED,)
    assert kinds(state) == [COMMAND_REJECTED]  # once per burst
    assert reason in state.events[0].detail
    assert sup.counters.rejected == 2
    assert sup.accept([1.0e5], 0.03, DEMAND, [0])  # a good command takes the valve back
    assert sup.valve(0.03, DEMAND).pressure == (1.0e5,)


def test_a_refused_command_is_not_stale():
    """The controller answered, if wrongly: the fallback is the refusal's, with no stale event."""
    sup = Supervisor(1, SupervisionParams(command_timeout=0.05))
    for k in range(20):
        sup.accept([math.nan], k * DT, DEMAND)
        state = sup.valve(k * DT, DEMAND)
        assert state.supervision == (SUPERVISION_REFUSED,)
        assert STALE_COMMAND not in kinds(state)


def test_a_command_above_the_demand_is_clamped_to_it():
    sup = Supervisor(1)
    assert sup.accept([2 * DEMAND], 0.0, DEMAND)
    state = sup.valve(0.0, DEMAND)
    assert state.pressure == (DEMAND,)
    assert kinds(state) == [COMMAND_CLAMPED]
    assert state.events[0].value == 2 * DEMAND
    assert sup.counters.clamped == 1


def test_command_never_exceeds_a_falling_demand():
    sup = Supervisor(1)
    sup.accept([DEMAND], 0.0, DEMAND)
    assert sup.valve(0.0, DEMAND / 2).pressure == (DEMAND / 2,)


@pytest.mark.parametrize(
    ("field", "value"),
    [("command_timeout", 0.0), ("max_vent_time", math.nan), ("vent_fraction", 2.0)],
)
def test_bad_parameters_are_named(field, value):
    with pytest.raises(SupervisionParameterError, match=f"supervision.{field} = "):
        SupervisionParams(**{field: value})


def test_stale_period_restarts_the_vent_timer():
    sup = Supervisor(1, SupervisionParams(max_vent_time=1.0, command_timeout=0.05))
    for k in range(50):  # vent for 0.49 s
        sup.accept([0.0], k * DT, DEMAND)
        sup.valve(k * DT, DEMAND)
    for k in range(50, 150):  # no command for 1 s: stale, valves at the demand
        assert sup.valve(k * DT, DEMAND).supervision in ((SUPERVISION_NONE,), (SUPERVISION_STALE,))
    events = []
    for k in range(150, 200):  # venting again, 0.49 s: well inside the 1 s limit
        sup.accept([0.0], k * DT, DEMAND)
        state = sup.valve(k * DT, DEMAND)
        events += kinds(state)
    assert VENT_TIMEOUT not in events
    assert state.vent_time[0] == pytest.approx(0.49)
