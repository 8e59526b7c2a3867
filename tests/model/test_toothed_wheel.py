"""The toothed (phonic) wheel axle speed sensor (docs/model.md section 9, toothed.py).

80 teeth and a 10 ms window (the graph's 100 Hz period): the reading is the mean speed between
edges, stamped on a 1 us timer; its error at constant speed is bounded by the timer's
resolution omega tau / (W - P / omega - tau), which grows as speed falls, and below the no-pulse
speed P / W = 7.85 rad/s some windows hold no edge: they read 0, flagged invalid."""

from __future__ import annotations

import math

import pytest

from rail_abs_sim.model.errors import ParameterError, ScenarioError
from rail_abs_sim.model.plant import Plant
from rail_abs_sim.model.sensors import SensorParams

from .conftest import make_scenario

TEETH, WINDOW, TICK = 80, 0.01, 1e-6
PITCH = 2 * math.pi / TEETH


def coasting(speed: float, steps: int = 200, **sensors: float) -> list[tuple[float, float, bool]]:
    """(true axle speed, reading, valid) per 10 ms step of the paper's wheelset coasting on
    straight level track at `speed` (m/s)."""
    scenario = make_scenario(
        initial={"speed": speed, "lateral": "centred"},
        driver={
            "p_full_service": 3.0e5,
            "p_emergency": 4.0e5,
            "steps": [{"time": 0.0, "demand": 0.0, "emergency": False}],
        },
        control={"dt": WINDOW, "max_substep": 0.001},
        sensors={"teeth": TEETH, **sensors},
    )
    plant = Plant.from_scenario(scenario)
    out = []
    for _ in range(steps):
        plant.advance((0.0,))
        sample = plant.sensor_sample
        out.append((plant.axle_omega()[0], sample.axle_speed[0], sample.valid[0]))
    return out


@pytest.mark.parametrize("speed", [30.0, 10.0, 4.0])
def test_the_reading_follows_the_timer_resolution_at_three_speeds(speed):
    samples = coasting(speed)
    omega = samples[0][0]
    timer = omega * TICK / (WINDOW - PITCH / omega - TICK)
    # the coasting wheelset slows a little (rolling resistance): the reading's delay, at most
    # W + P / omega between the span's middle and the sample, costs that much more
    slowing = abs(samples[-1][0] - samples[0][0]) / ((len(samples) - 1) * WINDOW)
    bound = timer + slowing * (WINDOW + PITCH / omega)
    errors = [abs(reading - true) for true, reading, valid in samples if valid]
    assert len(errors) == len(samples), "a window above the no-pulse speed holds an edge"
    print(f"{speed} m/s: omega {omega:.3f} rad/s, worst error {max(errors):.2e}, bound {bound:.2e}")
    assert max(errors) <= bound
    assert max(errors) > 0.1 * timer  # the timer's tick shows: the bound is not slack


def test_below_the_no_pulse_speed_windows_without_an_edge_read_zero_and_are_flagged():
    samples = coasting(3.0)  # 7.14 rad/s, under P / W = 7.85 rad/s
    assert samples[0][0] < PITCH / WINDOW
    empty = [(reading, valid) for _, reading, valid in samples if not valid]
    assert empty and all(reading == 0.0 for reading, _ in empty)
    held = [abs(reading - true) / true for true, reading, valid in samples if valid]
    assert held and max(held) < 1e-3  # the windows with an edge still measure


def test_pitch_error_and_jitter_are_seeded_and_repeatable():
    noisy = {"tooth_pitch_error": 1e-3, "edge_jitter": 5e-6, "seed": 7}
    first, again = coasting(20.0, 50, **noisy), coasting(20.0, 50, **noisy)
    assert first == again
    exact = coasting(20.0, 50)
    worst = max(abs(a[1] - b[1]) for a, b in zip(first, exact, strict=True))
    assert worst > 0.01  # 1 mrad of pitch error is a 1.3 % error on one tooth interval
    other = coasting(20.0, 50, **{**noisy, "seed": 8})
    assert other != first


def test_the_accelerometer_has_its_bias_and_drift():
    scenario = make_scenario(
        initial={"speed": 20.0, "lateral": "centred"},
        sensors={"accelerometer": True, "accelerometer_bias": -0.05, "accelerometer_drift": 0.01},
    )
    plant = Plant.from_scenario(scenario)
    for _ in range(2000):
        plant.advance((0.0,))
    sample, truth = plant.sensor_sample, plant.truth()
    assert sample.acceleration == pytest.approx(truth.acceleration - 0.05 + 0.01 * plant.t)


@pytest.mark.parametrize(
    ("field", "value"),
    [("teeth", -1), ("teeth", 1.5), ("tooth_pitch_error", 0.03), ("window", -1.0)],
)
def test_bad_toothed_wheel_settings_are_refused_with_the_field_named(field, value):
    with pytest.raises(ScenarioError, match=f"sensors.{field}"):
        make_scenario(sensors={"teeth": 80, field: value})
    if not isinstance(value, float) or field != "teeth":  # the compiled class takes ints only
        with pytest.raises(ParameterError, match=f"sensors.{field}"):
            SensorParams(**{"teeth": 80, field: value})
