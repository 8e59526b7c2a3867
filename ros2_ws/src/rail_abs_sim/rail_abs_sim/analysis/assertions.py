"""Pytest helpers for users' own controller tests. Each takes a bag path or a read BagData and
raises AssertionError whose message gives the time and value where the check failed.

    from rail_abs_sim.analysis.assertions import assert_no_wheel_lock, assert_slip_below

    def test_my_controller(run_bag):
        assert_no_wheel_lock(run_bag, v_min=0.5)
        assert_slip_below(run_bag, 0.25)
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..bag.reader import BagData, read_bag
from .metrics import (
    TRUTH,
    MetricParams,
    MissingInputError,
    axle_slip,
    compute_metrics,
    messages_lost,
    stamps,
)

BagLike = Path | str | BagData


def load(bag: BagLike) -> BagData:
    """The bag, read once. Pass the result to several helpers to avoid reading it again."""
    return bag if isinstance(bag, BagData) else read_bag(bag)


def assert_no_wheel_lock(bag: BagLike, v_min: float = 0.5, omega_lock: float = 0.1) -> None:
    """No wheel with |omega| <= omega_lock (rad/s) while V > v_min (m/s)."""
    data = load(bag)
    report = compute_metrics(data, MetricParams(v_min=v_min, omega_lock=omega_lock))
    if not report.lock_events:
        _require(report["wheel_lock_events"].reason)
        return
    first = report.lock_events[0]
    truth = data[TRUTH]
    index = int(np.searchsorted(stamps(truth), first.start))
    omega = float(np.asarray(truth["omega_left"])[index, first.axle])
    speed = float(np.asarray(truth["v"])[index])
    raise AssertionError(
        f"wheel lock on axle {first.axle} at t={first.start:.3f} s for {first.duration:.3f} s "
        f"(omega={omega:.3f} rad/s, V={speed:.3f} m/s); "
        f"{len(report.lock_events)} lock event(s) in {data.path}"
    )


def assert_slip_below(bag: BagLike, limit: float, v_min: float = 0.5) -> None:
    """Every axle's slip (max of left/right resultant creepage) <= limit while V > v_min."""
    data = load(bag)
    truth = data[TRUTH]
    slip = axle_slip(truth)
    moving = np.asarray(truth["v"], dtype=float) > v_min
    over = (slip > limit) & moving[:, None]
    if not over.any():
        return
    t = stamps(truth)
    k, axle = (int(i) for i in np.argwhere(over)[0])
    worst_k, worst_axle = np.unravel_index(
        int(np.argmax(np.where(moving[:, None], slip, -np.inf))), slip.shape
    )
    raise AssertionError(
        f"slip {slip[k, axle]:.4f} > {limit:g} on axle {axle} at t={t[k]:.3f} s "
        f"(V={float(truth['v'][k]):.3f} m/s); worst {slip[worst_k, worst_axle]:.4f} "
        f"on axle {worst_axle} at t={t[worst_k]:.3f} s, in {data.path}"
    )


def assert_stopping_distance_below(bag: BagLike, metres: float) -> None:
    """The stopping distance from brake onset is below metres."""
    data = load(bag)
    report = compute_metrics(data)
    distance = report["stopping_distance"]
    if distance.value is not None and distance.value < metres:
        return
    if distance.value is None:
        raise AssertionError(_no_stop_message(data, distance.reason))
    onset = float(report.value("brake_onset_time") or 0.0)
    stop = onset + float(report.value("stopping_time") or 0.0)
    raise AssertionError(
        f"stopping distance {distance.value:.3f} m >= {metres:g} m: brake onset at "
        f"t={onset:.3f} s, stopped at t={stop:.3f} s, in {data.path}"
    )


def assert_stop_time_between(bag: BagLike, earliest: float, latest: float) -> None:
    """The vehicle comes to rest (V <= v_stop) at a simulated time in [earliest, latest] (s)."""
    data = load(bag)
    report = compute_metrics(data)
    onset, duration = report.value("brake_onset_time"), report.value("stopping_time")
    if onset is None or duration is None:
        raise AssertionError(_no_stop_message(data, report["stopping_time"].reason))
    stop = onset + duration
    if not earliest <= stop <= latest:
        raise AssertionError(
            f"vehicle at rest at t={stop:.3f} s, outside [{earliest:g}, {latest:g}] s, "
            f"in {data.path}"
        )


def assert_no_supervision_events(bag: BagLike, kinds: tuple[int, ...] | None = None) -> None:
    """No BrakeStatus supervision event (of the given SupervisionEvent kinds, default any)."""
    data = load(bag)
    report = compute_metrics(data)
    _require(report["supervision_events"].reason)
    events = [e for e in report.supervision_events if kinds is None or e.kind in kinds]
    if events:
        first = events[0]
        raise AssertionError(
            f"supervision event {first.kind_name} on axle {first.axle} at t={first.time:.3f} s "
            f"(value {first.value:g}): {first.detail}; {len(events)} event(s) in {data.path}"
        )


def assert_no_messages_lost(bag: BagLike) -> None:
    """Every topic SimStatus lists has as many messages in the bag as the plant published."""
    data = load(bag)
    try:
        counts = messages_lost(data)
    except MissingInputError as err:
        raise AssertionError(f"cannot check: {err}") from None
    lost = {topic: n for topic, n in counts.items() if n}
    if lost:
        listed = ", ".join(f"{topic}: {n}" for topic, n in sorted(lost.items()))
        raise AssertionError(f"messages lost (published - recorded) in {data.path}: {listed}")


def _require(reason: str | None) -> None:
    """Fail when a check could not run at all (a needed topic is missing)."""
    if reason:
        raise AssertionError(f"cannot check: {reason}")


def _no_stop_message(data: BagData, reason: str | None) -> str:
    if TRUTH not in data:
        return f"cannot check: {reason}"
    truth = data[TRUTH]
    t = stamps(truth)
    return (
        f"vehicle did not stop: V={float(truth['v'][-1]):.3f} m/s at the end, t={t[-1]:.3f} s "
        f"({reason}), in {data.path}"
    )
