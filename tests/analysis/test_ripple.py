"""slip_ripple in O(n): the cumulative-sum moving average equals the np.convolve definition it
replaces, and a width of 10^5 or 10^9 samples costs no more than a width of 1."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from rail_abs_sim.analysis.metrics import MetricParams, MissingInputError, compute_metrics
from rail_abs_sim.analysis.ripple import centred_moving_average, slip_ripple
from rail_abs_sim.bag import read_bag


def convolved_average(series: np.ndarray, width: int) -> np.ndarray:
    """The former definition: np.convolve of the edge-padded series, O(n width)."""
    padded = np.pad(series, (width // 2, width - 1 - width // 2), mode="edge")
    return np.convolve(padded, np.ones(width) / width, mode="valid")


def convolved_ripple(t: np.ndarray, slip: np.ndarray, mask: np.ndarray, window: float) -> float:
    """The former slip_ripple, verbatim but for the MissingInputError check."""
    step = float(np.median(np.diff(t)))
    width = max(1, round(window / step))
    selected = slip[mask]
    worst = 0.0
    for axle in range(selected.shape[1]):
        series = selected[:, axle]
        trend = convolved_average(series, width)
        worst = max(worst, float(np.sqrt(np.mean((series - trend) ** 2))))
    return worst


N = 1000
WIDTHS = [1, 2, 3, 4, 5, 10, 11, 64, 99, 500, N - 1, N, N + 1, 2 * N + 1, 5 * N]


@pytest.mark.parametrize("width", WIDTHS)
@pytest.mark.parametrize("seed", [0, 1])
def test_the_moving_average_equals_the_convolution(width: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    series = rng.uniform(0.0, 0.4, N) + 10.0 * seed  # an offset: sums about the mean help
    got = centred_moving_average(series, width)
    np.testing.assert_allclose(got, convolved_average(series, width), rtol=0, atol=1e-12)
    if width == 1:
        np.testing.assert_allclose(got, series, rtol=0, atol=1e-15)


def test_axes_are_averaged_separately_and_short_series_work() -> None:
    rng = np.random.default_rng(2)
    two = rng.normal(0.1, 0.05, (N, 2))
    got = centred_moving_average(two, 7)
    for axle in range(2):
        np.testing.assert_allclose(got[:, axle], convolved_average(two[:, axle], 7), atol=1e-12)
    for n in (1, 2, 3):
        short = rng.uniform(size=n)
        for width in (1, 2, 5):
            expected = convolved_average(short, width)
            np.testing.assert_allclose(centred_moving_average(short, width), expected, atol=1e-15)
    assert centred_moving_average(np.zeros(0), 3).shape == (0,)
    with pytest.raises(ValueError, match="width 0"):
        centred_moving_average(two, 0)


@pytest.mark.parametrize("window", [0.001, 0.05, 0.3, 1.0, 2.5, 100.0])
def test_slip_ripple_equals_the_former_definition(window: float) -> None:
    rng = np.random.default_rng(3)
    t = np.cumsum(rng.uniform(0.009, 0.011, 2000))
    slip = 0.1 + 0.1 * np.sin(2 * np.pi * t)[:, None] + rng.normal(0, 0.02, (2000, 2))
    mask = (t > 2.0) & (t < 15.0)
    expected = convolved_ripple(t, slip, mask, window)
    assert slip_ripple(t, slip, mask, window) == pytest.approx(expected, rel=0, abs=1e-12)


def test_a_million_samples_with_a_width_of_100000_completes() -> None:
    """np.convolve would take 10^11 multiply-adds here; the cumulative sums take 10^6."""
    n, width = 10**6, 10**5
    series = np.random.default_rng(4).uniform(0.0, 0.3, n)
    trend = centred_moving_average(series, width)
    assert trend.shape == (n,) and np.all(np.isfinite(trend))
    t = np.arange(n) * 1e-5  # a window of 1 s: 10^5 samples
    ripple = slip_ripple(t, series[:, None], np.ones(n, dtype=bool), 1.0)
    assert 0.0 < ripple < 0.3


def test_a_window_of_a_billion_samples_completes(short_bag: Path) -> None:
    """As a bag at dt = 1 ns gives: ripple_window / step = 10^9 (the padded series alone would
    be 8 GB). The wide average tends to the mean of the two end values."""
    report = compute_metrics(read_bag(short_bag), MetricParams(ripple_window=1e7))
    assert report["slip_ripple"].reason is None and report.value("slip_ripple") > 0.0
    series = np.linspace(0.0, 1.0, 11)
    np.testing.assert_allclose(centred_moving_average(series, 10**9 + 1), 0.5, atol=1e-8)


def test_stamps_that_do_not_advance_give_a_reason() -> None:
    t = np.zeros(10)
    with pytest.raises(MissingInputError, match=r"median step 0\.0 s"):
        slip_ripple(t, np.zeros((10, 1)), np.ones(10, dtype=bool), 1.0)
