"""Open-loop regression of controller logic: recorded commands against replayed ones.

The player republishes a recorded bag's plant topics into the controller under test and records
its commands; compare_commands matches both /rail/brake/command streams by answers_step and
reports the first step (lowest answers_step) where they differ.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..bag.reader import BagData, TopicSeries, read_bag
from .metrics import COMMAND


@dataclass(frozen=True)
class Divergence:
    """The first difference. field: 'pressure', 'mode', 'axle_count', 'missing' or 'extra'."""

    step: int
    time: float  # answers_stamp of the step (s)
    axle: int | None
    field: str
    expected: float | int | None
    got: float | int | None

    def __str__(self) -> str:
        where = f"step {self.step} (t={self.time:.3f} s)"
        if self.axle is not None:
            where += f", axle {self.axle}"
        return f"{self.field} diverges at {where}: expected {self.expected}, got {self.got}"


def compare_commands(
    recorded_bag: Path | str | BagData,
    replayed_bag: Path | str | BagData,
    *,
    atol: float = 1.0,
    compare_mode: bool = True,
    allow_extra: bool = True,
) -> Divergence | None:
    """First divergence of the replayed commands from the recorded ones, or None.

    atol: pressure tolerance (Pa). compare_mode: also compare the valve modes. A recorded step
    with no replayed answer is 'missing'; a replayed step the recording lacks is 'extra' unless
    allow_extra (the default, since a replay may start or end on a different step).
    """
    expected = _by_step(_commands(recorded_bag))
    got = _by_step(_commands(replayed_bag))
    candidates = sorted(set(expected) | (set() if allow_extra else set(got)))
    for step in candidates:
        divergence = _compare_step(step, expected.get(step), got.get(step), atol, compare_mode)
        if divergence is not None:
            return divergence
    return None


@dataclass(frozen=True)
class _Answer:
    time: float
    pressure: np.ndarray
    mode: np.ndarray


def _commands(bag: Path | str | BagData) -> TopicSeries:
    data = bag if isinstance(bag, BagData) else read_bag(bag, topics=[COMMAND])
    return data[COMMAND]


def _by_step(commands: TopicSeries) -> dict[int, _Answer]:
    """The first command answering each step (a later duplicate answer is ignored)."""
    answers: dict[int, _Answer] = {}
    steps = np.asarray(commands["answers_step"]).tolist()
    times = np.asarray(commands["answers_stamp"], dtype=float)
    for index, step in enumerate(steps):
        if step not in answers:
            answers[step] = _Answer(
                float(times[index]),
                np.asarray(commands["pressure"][index], dtype=float),
                np.asarray(commands["mode"][index]),
            )
    return answers


def _compare_step(
    step: int,
    expected: _Answer | None,
    got: _Answer | None,
    atol: float,
    compare_mode: bool,
) -> Divergence | None:
    if expected is None:
        assert got is not None
        return Divergence(step, got.time, None, "extra", None, len(got.pressure))
    if got is None:
        return Divergence(step, expected.time, None, "missing", len(expected.pressure), None)
    if len(expected.pressure) != len(got.pressure):
        count = "axle_count"
        return Divergence(
            step, expected.time, None, count, len(expected.pressure), len(got.pressure)
        )
    for axle in range(len(expected.pressure)):
        if compare_mode and expected.mode[axle] != got.mode[axle]:
            return Divergence(
                step, expected.time, axle, "mode", int(expected.mode[axle]), int(got.mode[axle])
            )
        want, have = float(expected.pressure[axle]), float(got.pressure[axle])
        if not abs(want - have) <= atol:  # also catches NaN
            return Divergence(step, expected.time, axle, "pressure", want, have)
    return None
