"""Toothed (phonic) wheel axle speed sensors (docs/model.md section 9).

Each axle carries a wheel of Z teeth; tooth k passes the pick-up at the axle angle
k P + e_k (P = 2 pi / Z the pitch, e_k a seeded, fixed pitch error per tooth). The plant reports
each axle's angle at the ends of its sub-steps (rotate); an edge's time is interpolated in its
sub-step, given a seeded jitter and stamped on the unit's timer, a tick tau. At a sample time
t_k the unit takes the edges of its window (t_k - W, t_k]: m of them, the last at t_m, and the
last edge before the window, t_0:

    omega_m = m P / (t_m - t_0)                     (m >= 1; else 0, flagged invalid)

the mean speed over [t_0, t_m]. So the reading is late by t_k - (t_0 + t_m) / 2, about W / 2
at speed and up to W / 2 + P / omega near the no-pulse speed P / W (80 teeth, 10 ms:
7.85 rad/s). Below it a window holds one edge in a fraction omega W / P of the samples and none
in the others, which read 0, flagged invalid. Its resolution is the timer's: t_m - t_0 is known to
one tick, so |omega_m - omega| <= omega tau / (t_m - t_0 - tau) at constant speed, with
t_m - t_0 >= W - P / omega: coarser as speed falls.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence
from typing import Any

import numpy as np

from rail_abs_sim.model.errors import ParameterError


class ToothedWheels:
    """The toothed wheels of every axle and their edges; params: a SensorParams."""

    def __init__(self, params: Any, window: float, omega0: Sequence[float]) -> None:
        if window <= 0.0:
            raise ParameterError("sensors.window", window, "> 0 (or a control period > 0)")
        self.teeth = int(params.teeth)
        self.pitch = 2.0 * math.pi / self.teeth
        self.window = window
        self.tick = float(params.timer_resolution)
        self.jitter = float(params.edge_jitter)
        n = len(omega0)
        # a stream of its own, so that the other sensors' draws stay those of before
        self._rng = np.random.default_rng([int(params.seed), 1])
        errors = params.tooth_pitch_error
        shape = (n, self.teeth)
        drawn = self._rng.normal(0.0, errors, shape) if errors > 0 else np.zeros(shape)
        self._errors: list[list[float]] = drawn.tolist()  # floats: read at every edge
        self._next = [1] * n  # the next tooth to pass each pick-up (tooth 0 at angle 0)
        self.edges: list[deque[float]] = [deque() for _ in range(n)]
        for i, omega in enumerate(omega0):  # turning at omega0 before the start
            self._history(i, float(omega))

    def _history(self, axle: int, omega: float) -> None:
        """The edges of teeth 0, -1, ... at the start's spin, back over two windows."""
        if omega <= 0.0:
            return
        back = math.ceil(2.0 * self.window * omega / self.pitch) + 1
        for j in range(back, -1, -1):
            angle = -j * self.pitch + self._error(axle, -j)
            self.edges[axle].append(self._stamp(angle / omega))

    def _error(self, axle: int, tooth: int) -> float:
        return self._errors[axle][tooth % self.teeth]

    def _stamp(self, t: float) -> float:
        """An edge's time as the unit's timer gives it (s)."""
        if self.jitter > 0.0:
            t += float(self._rng.normal(0.0, self.jitter))
        return round(t / self.tick) * self.tick if self.tick > 0.0 else t

    def rotate(
        self, t0: float, t1: float, angles0: Sequence[float], angles1: Sequence[float]
    ) -> None:
        """The axles turned from angles0 at t0 to angles1 at t1 (rad, s): record their edges."""
        for i, (a0, a1) in enumerate(zip(angles0, angles1, strict=True)):
            if a1 <= a0:
                continue
            tooth = self._next[i]
            while (edge := tooth * self.pitch + self._error(i, tooth)) <= a1:
                self.edges[i].append(self._stamp(t0 + (edge - a0) / (a1 - a0) * (t1 - t0)))
                tooth += 1
            self._next[i] = tooth

    def turn(self, turns: list[list[float]], angles0: list[float]) -> None:
        """The edges of a control period's sub-steps: each row of turns is (t0, t1, the axles'
        angles after it), t0 NaN where the axles did not turn; angles0 those before the first."""
        n = len(angles0)
        before = angles0
        for row in turns:
            if math.isnan(row[0]):
                continue
            after = row[2 : 2 + n]
            self.rotate(row[0], row[1], before, after)
            before = after

    def measure(self, t: float) -> tuple[list[float], list[bool]]:
        """Each axle's speed (rad/s) and validity at the sample time t (s)."""
        start = t - self.window
        speeds, valid = [], []
        for edges in self.edges:
            while len(edges) > 1 and edges[1] <= start:  # keep the last edge before the window
                edges.popleft()
            inside = len(edges) - 1  # the edges after edges[0], all in the window (sorted)
            if inside <= 0 or edges[0] > start:
                speeds.append(0.0)  # no edge in the window, or none before it yet (or at all)
                valid.append(False)
                continue
            speeds.append(inside * self.pitch / (edges[-1] - edges[0]))
            valid.append(True)
        return speeds, valid
