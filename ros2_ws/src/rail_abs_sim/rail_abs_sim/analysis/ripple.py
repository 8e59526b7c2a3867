"""Slip ripple: the RMS deviation of the slip from its centred moving average, in O(n).

The moving average is that of np.convolve(padded, ones(width) / width, "valid") over the series
padded with width // 2 copies of its first value before and width - 1 - width // 2 copies of
its last value after; here from cumulative sums, so time and memory are O(n) whatever the width.
(np.convolve needs O(n width) time and O(n + width) memory; at a median step of 1 ns, a window
of 1 s is 10^9 samples.)
"""

from __future__ import annotations

import math

import numpy as np

from .errors import MissingInputError


def centred_moving_average(series: np.ndarray, width: int) -> np.ndarray:
    """Mean over width samples centred on each sample (width // 2 before, width - 1 - width // 2
    after), the series extended by its end values; along axis 0 of a 1-D or 2-D series."""
    if width < 1:
        raise ValueError(f"moving-average width {width} < 1")
    x = np.asarray(series, dtype=float)
    n = len(x)
    if n == 0:
        return x.copy()
    columns = x[:, None] if x.ndim == 1 else x
    reference = columns.mean(axis=0)  # summed about the mean: the cumulative sums stay small
    y = columns - reference
    before, after = width // 2, width - 1 - width // 2
    k = np.arange(n)
    first = np.maximum(k - min(before, n), 0)  # the window's samples inside the series: first..
    stop = np.minimum(k + min(after, n), n - 1) + 1  # ..stop - 1
    below = np.maximum(float(before) - k, 0.0)  # window positions before the series (copies)
    above = np.maximum(k + float(after) - (n - 1), 0.0)  # and after it
    sums = np.concatenate((np.zeros((1, y.shape[1])), np.cumsum(y, axis=0)))
    total = sums[stop] - sums[first] + below[:, None] * y[0] + above[:, None] * y[-1]
    return (reference + total / float(width)).reshape(x.shape)


def slip_ripple(t: np.ndarray, slip: np.ndarray, mask: np.ndarray, window: float) -> float:
    """Max over axles of the RMS deviation of slip [n, axles] from its centred moving average
    over window (s), taken over the samples in mask; the width is window / median step."""
    if mask.sum() < 3:
        raise MissingInputError("fewer than 3 slip samples in the window")
    step = float(np.median(np.diff(t)))
    samples = window / step if step > 0.0 else math.inf
    if not math.isfinite(samples):
        raise MissingInputError(
            f"no moving-average width from ripple_window {window} s and median step {step} s"
        )
    width = max(1, round(samples))
    selected = np.asarray(slip, dtype=float)[mask]
    trend = centred_moving_average(selected, width)
    return float(np.max(np.sqrt(np.mean((selected - trend) ** 2, axis=0)), initial=0.0))
