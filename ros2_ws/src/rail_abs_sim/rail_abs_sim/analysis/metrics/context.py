"""What the metric families share: the lazily derived quantities of one bag (Context), a
metric evaluated with its reason when it cannot be computed (make_metric), the analysis window,
slip and the lock and supervision events."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ...bag.reader import BagData, TopicSeries
from ..errors import MissingInputError
from .records import (
    BRAKE,
    DEMAND,
    EVENT_KINDS,
    TRUTH,
    LockEvent,
    Metric,
    MetricParams,
    SupervisionRecord,
    Window,
)


class Context:
    """Lazily derived quantities shared by the metric groups."""

    def __init__(self, bag: BagData, params: MetricParams, axles: int | None = None) -> None:
        self.bag = bag
        self.params = params
        self.axles = axles  # None: as many as the truth state has
        self._cache: dict[str, Any] = {}

    def topic(self, name: str) -> TopicSeries:
        if name not in self.bag:
            several = [t for t in self.bag.topics if t.endswith(name)]
            if len(several) > 1:
                listed = ", ".join(several)
                raise MissingInputError(
                    f"needs {name}, which is under several namespaces ({listed}); "
                    "read one vehicle's topics with read_bag(path, topics=[...])"
                )
            raise MissingInputError(f"needs {name}, which the bag lacks or is empty")
        if len(self.bag[name]) == 0:
            raise MissingInputError(f"needs {name}, which the bag lacks or is empty")
        return self.bag[name]

    def cached(self, key: str, make: Callable[[], Any]) -> Any:
        if key not in self._cache:
            try:
                self._cache[key] = make()
            except MissingInputError as err:
                self._cache[key] = err
        value = self._cache[key]
        if isinstance(value, MissingInputError):
            raise value
        return value

    def truth_time(self) -> np.ndarray:
        return self.cached("t", lambda: stamps(self.topic(TRUTH)))

    def onset(self) -> float:
        return self.cached("onset", lambda: brake_onset(self.topic(DEMAND)))

    def stop(self) -> float | None:
        return self.cached("stop", lambda: stop_time(self, self.onset()))

    def window(self) -> Window:
        return self.cached("window", lambda: analysis_window(self))

    def window_or_none(self) -> Window | None:
        try:
            return self.window()
        except MissingInputError:
            return None

    def slip(self) -> np.ndarray:
        return self.cached("slip", lambda: axle_slip(self.topic(TRUTH)))

    def lock_events(self) -> tuple[LockEvent, ...]:
        return self.cached("locks", lambda: lock_events(self))

    def lock_events_or_empty(self) -> tuple[LockEvent, ...]:
        try:
            return self.lock_events()
        except MissingInputError:
            return ()

    def supervision(self) -> tuple[SupervisionRecord, ...]:
        return self.cached("supervision", lambda: supervision_events(self.topic(BRAKE)))

    def supervision_or_empty(self) -> tuple[SupervisionRecord, ...]:
        try:
            return self.supervision()
        except MissingInputError:
            return ()


def make_metric(
    name: str, unit: str, definition: str, compute: Callable[[], float | int | None]
) -> Metric:
    """Evaluate compute; a MissingInputError becomes value None with its reason."""
    try:
        value = compute()
    except MissingInputError as err:
        return Metric(name, None, unit, definition, str(err))
    except (KeyError, IndexError, TypeError, ValueError) as err:  # unexpected bag contents
        detail = err.args[0] if isinstance(err, KeyError) and err.args else err
        return Metric(name, None, unit, definition, f"cannot compute: {detail}")
    if value is None:
        return Metric(name, None, unit, definition, "not reached in the run")
    if isinstance(value, float | np.floating):
        return Metric(name, float(value), unit, definition)
    return Metric(name, int(value), unit, definition)


# --- shared helpers ---------------------------------------------------------------------------


def stamps(series: TopicSeries) -> np.ndarray:
    """Header stamps in s if the type has a header, else the bag timestamps."""
    if "header.stamp" in series.fields:
        return np.asarray(series["header.stamp"], dtype=float)
    return np.asarray(series.t, dtype=float)


def demand_in_force(demand: TopicSeries, t: ArrayLike) -> np.ndarray:
    """For each time t (s), the index into demand of the BrakeDemand in force: the newest one
    stamped at or before t, since the driver publishes changes only (BrakeDemand.msg); -1 before
    the first."""
    return np.searchsorted(stamps(demand), np.asarray(t, dtype=float), side="right") - 1


def sample_durations(t: np.ndarray) -> np.ndarray:
    """How long each sample holds: t[k+1] - t[k], the median step for the last one."""
    if len(t) < 2:
        return np.zeros(len(t))
    steps = np.diff(t)
    return np.append(steps, np.median(steps))


def brake_onset(demand: TopicSeries) -> float:
    """Time of the first BrakeDemand with demand > 0 (s)."""
    braking = np.flatnonzero(np.asarray(demand["demand"]) > 0)
    if braking.size == 0:
        raise MissingInputError(f"no brake demand > 0 in {DEMAND}")
    return float(stamps(demand)[braking[0]])


def stop_time(context: Context, onset: float) -> float | None:
    """First time at or after onset at which V falls to v_stop, linearly interpolated."""
    t = context.truth_time()
    v = np.asarray(context.topic(TRUTH)["v"], dtype=float)
    v_stop = context.params.v_stop
    after = np.flatnonzero((t >= onset) & (v <= v_stop))
    if after.size == 0:
        return None
    k = int(after[0])
    if k == 0 or t[k - 1] < onset or v[k - 1] == v[k]:
        return float(t[k])
    fraction = (v[k - 1] - v_stop) / (v[k - 1] - v[k])
    return float(t[k - 1] + fraction * (t[k] - t[k - 1]))


def analysis_window(context: Context) -> Window:
    t = context.truth_time()
    try:
        onset = context.onset()
    except MissingInputError:
        return Window(float(t[0]), float(t[-1]), "whole run (no brake onset known)")
    stop = context.stop()
    if stop is None:
        return Window(onset, float(t[-1]), "brake onset to end of run (no stop)")
    return Window(onset, stop, "brake onset to stop")


def in_window(context: Context, t: np.ndarray) -> np.ndarray:
    window = context.window()
    return (t >= window.start) & (t <= window.end)


def axle_slip(truth: TopicSeries) -> np.ndarray:
    """Slip per sample and axle: max of left and right resultant creepage, shape [n, axles]."""
    left = np.asarray(truth["creepage_resultant_left"], dtype=float)
    right = np.asarray(truth["creepage_resultant_right"], dtype=float)
    return np.maximum(left, right)


def speed_mask(context: Context) -> np.ndarray:
    """Samples inside the window with V > v_min."""
    t = context.truth_time()
    v = np.asarray(context.topic(TRUTH)["v"], dtype=float)
    return in_window(context, t) & (v > context.params.v_min)


def runs(mask: np.ndarray) -> Iterator[tuple[int, int]]:
    """Maximal runs of True in a 1-D mask as (first, last + 1) index pairs."""
    padded = np.concatenate(([False], mask, [False])).astype(np.int8)
    edges = np.flatnonzero(np.diff(padded))
    yield from zip(edges[::2].tolist(), edges[1::2].tolist(), strict=True)


# --- events -----------------------------------------------------------------------------------


def lock_events(c: Context) -> tuple[LockEvent, ...]:
    """Per axle, the maximal runs of samples with min(|omega_l|, |omega_r|) <= omega_lock and
    V > v_min, over the whole run. Duration: the sum of the samples' durations."""
    truth = c.topic(TRUTH)
    t = c.truth_time()
    held = sample_durations(t)
    omega = np.minimum(np.abs(truth["omega_left"]), np.abs(truth["omega_right"]))
    moving = np.asarray(truth["v"], dtype=float) > c.params.v_min
    events = []
    for axle in range(omega.shape[1]):
        locked = (omega[:, axle] <= c.params.omega_lock) & moving
        for first, stop in runs(locked):
            duration = float(np.sum(held[first:stop]))
            events.append(LockEvent(axle, float(t[first]), float(t[first]) + duration, duration))
    return tuple(sorted(events, key=lambda e: (e.start, e.axle)))


def supervision_events(brake: TopicSeries) -> tuple[SupervisionRecord, ...]:
    records = []
    for time, events in zip(stamps(brake), brake["events"], strict=True):
        for event in events:
            kind = int(event["kind"])
            records.append(
                SupervisionRecord(
                    float(time),
                    kind,
                    EVENT_KINDS.get(kind, f"kind_{kind}"),
                    int(event["axle"]),
                    float(event["value"]),
                    str(event["detail"]),
                )
            )
    return tuple(records)
