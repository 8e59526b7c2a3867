"""The vehicle's metrics: stopping, adhesion, slip, wheel lock and sliding, lateral."""

from __future__ import annotations

from functools import partial

import numpy as np

from ...bag.reader import BagData, TopicSeries
from ..errors import MissingInputError
from ..ripple import slip_ripple
from .context import Context, in_window, make_metric, runs, sample_durations, speed_mask, stamps
from .records import ABS, GRAVITY, TRUTH, Metric

# --- stopping ---------------------------------------------------------------------------------


def stopping_metrics(c: Context) -> list[Metric]:
    def v_at(time: float) -> float:
        return float(np.interp(time, c.truth_time(), c.topic(TRUTH)["v"]))

    def s_at(time: float) -> float:
        return float(np.interp(time, c.truth_time(), c.topic(TRUTH)["s"]))

    def distance() -> float | None:
        stop = c.stop()
        return None if stop is None else s_at(stop) - s_at(c.onset())

    def duration() -> float | None:
        stop = c.stop()
        return None if stop is None else stop - c.onset()

    def mean_decel() -> float:
        window = c.window()
        if window.end <= window.start:
            raise MissingInputError("the braking window is empty")
        return (v_at(window.start) - v_at(window.end)) / (window.end - window.start)

    def peak_decel() -> float:
        mask = in_window(c, c.truth_time())
        if not mask.any():
            raise MissingInputError("no TruthState sample in the braking window")
        return float(np.max(-np.asarray(c.topic(TRUTH)["acceleration"])[mask]))

    return [
        make_metric("brake_onset_time", "s", "time of the first BrakeDemand.demand > 0", c.onset),
        make_metric("initial_speed", "m/s", "V at brake onset", lambda: v_at(c.onset())),
        make_metric("stopping_distance", "m", "s(stop) - s(onset); stop: V <= v_stop", distance),
        make_metric("stopping_time", "s", "t(stop) - t(onset)", duration),
        make_metric(
            "mean_deceleration", "m/s^2", "(V(start) - V(end)) / duration of window", mean_decel
        ),
        make_metric(
            "peak_deceleration", "m/s^2", "max of -TruthState.acceleration in window", peak_decel
        ),
    ]


# --- adhesion ---------------------------------------------------------------------------------


def adhesion_metrics(c: Context) -> list[Metric]:
    def sums() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        truth = c.topic(TRUTH)
        mask = speed_mask(c)
        if not mask.any():
            raise MissingInputError(f"no sample in the window with V > {c.params.v_min} m/s")
        # the wheels' whole loads: in flange contact the tread carries only part of them
        load = "wheel_load" if "wheel_load_left" in truth.fields else "normal_force"
        normal = _wheel_sum(truth, load)[mask]
        available = _wheel_sum_product(truth, "mu_available", "normal_force")[mask]
        creep = np.abs(_wheel_sum(truth, "force_x"))[mask]
        weights = sample_durations(c.truth_time())[mask]
        return normal, available, creep, weights

    def utilisation() -> float:
        normal, available, _, weights = sums()
        decel = -np.asarray(c.topic(TRUTH)["acceleration"], dtype=float)[speed_mask(c)]
        mass = c.params.mass if c.params.mass else normal / GRAVITY
        allowed = available / mass
        return float(np.sum(decel * weights) / np.sum(allowed * weights))

    def force_utilisation() -> float:
        _, available, creep, weights = sums()
        return float(np.sum(creep * weights) / np.sum(available * weights))

    def axle_available(axle: int) -> float:
        truth, mask = c.topic(TRUTH), speed_mask(c)
        if not mask.any():
            raise MissingInputError(f"no sample in the window with V > {c.params.v_min} m/s")
        wheels = axle_available_adhesion(truth)[mask, axle]
        weights = sample_durations(c.truth_time())[mask]
        return float(np.sum(wheels * weights) / np.sum(weights))

    per_axle = [
        make_metric(
            f"available_adhesion_axle_{axle}",
            "-",
            f"time mean of axle {axle}'s mu_available (both wheels' mean), window, V > v_min",
            partial(axle_available, axle),
        )
        for axle in range(_axle_count(c))
    ]
    return [
        make_metric(
            "adhesion_utilisation",
            "-",
            "integral of deceleration / integral of sum(mu_available*N)/m, window, V > v_min",
            utilisation,
        ),
        make_metric(
            "creep_force_utilisation",
            "-",
            "integral of |sum F_x| / integral of sum(mu_available*N), window, V > v_min",
            force_utilisation,
        ),
        *per_axle,
    ]


def axle_available_adhesion(truth: TopicSeries) -> np.ndarray:
    """Each axle's available adhesion, the mean of its wheels' mu_available (-), shape
    (samples, axles): as the contaminated rail's cleaning left it under that axle."""
    left = np.asarray(truth["mu_available_left"], dtype=float)
    return 0.5 * (left + np.asarray(truth["mu_available_right"], dtype=float))


def _axle_count(c: Context) -> int:
    """Axles in the truth state; 1 where the bag has none (its metric then says why)."""
    if c.axles is not None:
        return c.axles
    try:
        truth = c.topic(TRUTH)
    except MissingInputError:
        return 1
    if not len(truth) or "mu_available_left" not in truth.fields:
        return 1
    return max(int(np.asarray(truth["mu_available_left"]).shape[-1]), 1)


def _wheel_sum(truth: TopicSeries, stem: str) -> np.ndarray:
    left = np.asarray(truth[f"{stem}_left"], dtype=float)
    right = np.asarray(truth[f"{stem}_right"], dtype=float)
    return left.sum(axis=1) + right.sum(axis=1)


def _wheel_sum_product(truth: TopicSeries, stem_a: str, stem_b: str) -> np.ndarray:
    total = np.zeros(len(truth))
    for side in ("left", "right"):
        a = np.asarray(truth[f"{stem_a}_{side}"], dtype=float)
        b = np.asarray(truth[f"{stem_b}_{side}"], dtype=float)
        total += (a * b).sum(axis=1)
    return total


# --- slip -------------------------------------------------------------------------------------


def slip_metrics(c: Context) -> list[Metric]:
    def slip_in_window() -> np.ndarray:
        mask = speed_mask(c)
        if not mask.any():
            raise MissingInputError(f"no sample in the window with V > {c.params.v_min} m/s")
        return c.slip()[mask]

    def time_above() -> float:
        mask = speed_mask(c)
        above = np.max(c.slip(), axis=1) > c.params.slip_threshold
        return float(np.sum(sample_durations(c.truth_time())[mask & above]))

    def ripple() -> float:
        return slip_ripple(c.truth_time(), c.slip(), speed_mask(c), c.params.ripple_window)

    threshold = c.params.slip_threshold
    return [
        make_metric(
            "max_slip", "-", "max axle slip in window, V > v_min", lambda: slip_in_window().max()
        ),
        make_metric(
            "mean_slip",
            "-",
            "mean axle slip over axles and samples",
            lambda: slip_in_window().mean(),
        ),
        make_metric(
            "time_above_slip_threshold",
            "s",
            f"time any axle's slip > {threshold:g}, window, V > v_min",
            time_above,
        ),
        make_metric("slip_ripple", "-", "max over axles of RMS(slip - moving average)", ripple),
    ]


# --- wheel lock -------------------------------------------------------------------------------


def lock_metrics(c: Context) -> list[Metric]:
    def durations() -> list[float]:
        return [e.duration for e in c.lock_events()]

    return [
        make_metric(
            "wheel_lock_events",
            "count",
            "locked runs (|omega| <= omega_lock, V > v_min)",
            lambda: len(c.lock_events()),
        ),
        make_metric(
            "wheel_lock_time_total",
            "s",
            "sum of lock event durations",
            lambda: sum(durations(), 0.0),
        ),
        make_metric(
            "wheel_lock_time_max", "s", "longest lock event", lambda: max(durations(), default=0.0)
        ),
        make_metric(
            "lock_slide_distance_max",
            "m",
            "longest distance the vehicle ran on one lock event (a wheel-flat risk), any axle",
            lambda: max(lock_slide_distances(c), default=0.0),
        ),
        *axle_slide_metrics(c),
    ]


def lock_slide_distances(c: Context, axle: int | None = None) -> list[float]:
    """Per lock event (of one axle, or of all): the distance the vehicle ran while it lasted,
    the integral of V over its samples (m)."""
    t = c.truth_time()
    v, held = np.asarray(c.topic(TRUTH)["v"], dtype=float), sample_durations(t)
    out = []
    for event in c.lock_events():
        if axle is None or event.axle == axle:
            inside = (t >= event.start) & (t < event.end)
            out.append(float(np.sum(v[inside] * held[inside])))
    return out


def axle_slide_metrics(c: Context) -> list[Metric]:
    """Per axle: its longest slide (slip above slip_threshold in the window, V > v_min), its
    lock time and its longest sliding distance on one lock."""

    def longest_lock_slide(axle: int) -> float:
        return max(lock_slide_distances(c, axle), default=0.0)

    def longest_slide(axle: int) -> float:
        sliding = (c.slip()[:, axle] > c.params.slip_threshold) & speed_mask(c)
        held = sample_durations(c.truth_time())
        return max((float(np.sum(held[a:b])) for a, b in runs(sliding)), default=0.0)

    def lock_time(axle: int) -> float:
        return sum((e.duration for e in c.lock_events() if e.axle == axle), 0.0)

    metrics = []
    for axle in range(_axle_count(c)):
        metrics += [
            make_metric(
                f"slide_time_max_axle_{axle}",
                "s",
                f"axle {axle}'s longest run with slip > slip_threshold, window, V > v_min",
                partial(longest_slide, axle),
            ),
            make_metric(
                f"wheel_lock_time_axle_{axle}",
                "s",
                f"sum of axle {axle}'s lock event durations",
                partial(lock_time, axle),
            ),
            make_metric(
                f"lock_slide_distance_axle_{axle}",
                "m",
                f"axle {axle}'s longest distance run on one lock event",
                partial(longest_lock_slide, axle),
            ),
        ]
    return metrics


# --- lateral ----------------------------------------------------------------------------------


def lateral_metrics(c: Context) -> list[Metric]:
    def max_y() -> float:
        return float(np.max(np.abs(c.topic(TRUTH)["y"])))

    def max_creepage_y() -> float:
        truth = c.topic(TRUTH)
        moving = np.asarray(truth["v"], dtype=float) > c.params.v_min
        if not moving.any():
            raise MissingInputError(f"no sample with V > {c.params.v_min} m/s")
        return float(np.max(np.abs(truth["creepage_y"])[moving]))

    def moving_y_q() -> np.ndarray:
        """Y/Q per sample and wheel, where V > v_min (a stopped wheel's is no risk)."""
        truth = c.topic(TRUTH)
        if "y_q_left" not in truth.fields:
            raise MissingInputError("the bag's TruthState has no y_q_left (an older bag)")
        moving = np.asarray(truth["v"], dtype=float) > c.params.v_min
        both = np.hstack([np.asarray(truth["y_q_left"]), np.asarray(truth["y_q_right"])])
        return both[moving]

    def max_y_q() -> float:
        return float(np.max(moving_y_q(), initial=0.0))

    def nadal_margin() -> float:
        truth = c.topic(TRUTH)
        if "nadal_limit" not in truth.fields:
            raise MissingInputError("the bag's TruthState has no nadal_limit (an older bag)")
        limit = float(np.max(truth["nadal_limit"], initial=0.0))
        if limit <= 0.0:
            raise MissingInputError("the vehicle has no flange contact (nadal_limit 0)")
        return limit - max_y_q()

    def flange_contact_time() -> float:
        truth = c.topic(TRUTH)
        if "flange_force_left" not in truth.fields:
            raise MissingInputError("the bag's TruthState has no flange_force_left (an older bag)")
        forces = np.hstack(
            [np.asarray(truth["flange_force_left"]), np.asarray(truth["flange_force_right"])]
        )
        touching = np.any(forces > 0.0, axis=1) if forces.size else np.zeros(len(truth), bool)
        return float(np.sum(sample_durations(stamps(truth))[touching]))

    clearance = c.params.flange_clearance
    return [
        make_metric("max_lateral_displacement", "m", "max |y| over wheelsets, whole run", max_y),
        make_metric(
            "flange_clearance",
            "m",
            "parameter: lateral play before flange contact",
            lambda: clearance,
        ),
        make_metric(
            "flange_clearance_used", "-", "max |y| / flange clearance", lambda: max_y() / clearance
        ),
        make_metric(
            "max_lateral_creepage", "-", "max |creepage_y|, whole run, V > v_min", max_creepage_y
        ),
        make_metric("max_y_q", "-", "max Y/Q over wheels, V > v_min (TruthState.y_q_*)", max_y_q),
        make_metric(
            "nadal_margin", "-", "Nadal's Y/Q limit less max_y_q; below 0: climb risk", nadal_margin
        ),
        make_metric(
            "flange_contact_time",
            "s",
            "time with any wheel in flange contact (flange_force > 0)",
            flange_contact_time,
        ),
    ]


def reported_threshold(bag: BagData) -> float | None:
    """The slip threshold the controller reported in AbsStatus (its last finite one), or None
    where it reports none (a controller without a threshold, or no controller)."""
    if ABS not in bag:
        return None
    values = np.asarray(bag[ABS]["threshold"], dtype=float)
    finite = values[np.isfinite(values)]
    return float(finite[-1]) if finite.size else None
