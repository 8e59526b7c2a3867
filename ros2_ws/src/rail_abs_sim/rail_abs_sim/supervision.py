"""The brake unit's safety supervision, as the plant emulates it. Plain Python, no rclpy.

Between the controller and the valves sit three rules (docs/model.md §7; docs/failures.md,
the manual's "What happens when things go wrong"):

- **Bad commands.** A command that no valve can carry out is *refused*: NaN or inf, a negative
  pressure, the wrong number of axles, or a valve mode other than apply, hold and vent. Every
  valve then follows the driver's demand for the period, as when the command is stale. A
  command above the demand is *clamped* to it (the WSP may only take pressure away). Both are
  counted, and raise one event per burst (the first of a run of bad commands).
- **Stale command.** When the newest command, accepted or refused, answers a state older than
  `command_timeout`, every valve returns to the driver's demand until a fresh command arrives.
- **Vent timer.** An axle that vents for longer than `max_vent_time` returns to the driver's
  demand until it stops venting. A pressure-following valve vents while its command is below
  `vent_fraction` x demand, a dump/hold valve while its mode is vent.

Each transition raises an `Event`, which the plant publishes in BrakeStatus and the bag keeps.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from rail_abs_sim.model.brake import MODE_APPLY, MODE_HOLD, MODE_VENT

STALE_COMMAND = 1
VENT_TIMEOUT = 2
COMMAND_REJECTED = 3
COMMAND_CLAMPED = 4
RELEASED = 5

SUPERVISION_NONE = 0
SUPERVISION_STALE = 1
SUPERVISION_VENT_TIMEOUT = 2
SUPERVISION_REFUSED = 3
VALVE_MODES = {MODE_APPLY: "apply", MODE_HOLD: "hold", MODE_VENT: "vent"}  # BrakeCommand.MODE_*


class SupervisionParameterError(ValueError):
    """A supervision parameter is outside its allowed range."""


@dataclass(frozen=True)
class SupervisionParams:
    """Limits of the emulated safety monitor."""

    command_timeout: float = 0.1  # age beyond which a command is stale (s); Open Rails-like units
    max_vent_time: float = 7.0  # longest continuous venting before hand-back (s); Open Rails: 7 s
    vent_fraction: float = 0.5  # an axle vents while its command < this x demand (-)

    def __post_init__(self) -> None:
        for name, lo, hi in (
            ("command_timeout", 1e-6, 60.0),
            ("max_vent_time", 1e-3, 600.0),
            ("vent_fraction", 0.0, 1.0),
        ):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and lo <= value <= hi):
                msg = f"supervision.{name} = {value!r} is outside [{lo}, {hi}]"
                raise SupervisionParameterError(msg)


@dataclass(frozen=True)
class Event:
    """One supervision event (mirrors rail_abs_msgs/SupervisionEvent)."""

    kind: int  # one of the module constants STALE_COMMAND .. RELEASED
    axle: int  # axle index (-)
    value: float  # command age (s), vent time (s) or offending pressure (Pa)
    detail: str  # human-readable explanation


@dataclass(frozen=True)
class ValveState:
    """What the valves do for the coming period, and why."""

    pressure: tuple[float, ...]  # pressure command at each valve (Pa)
    mode: tuple[int, ...]  # valve mode at each valve, BrakeCommand.MODE_* (-)
    supervision: tuple[int, ...]  # SUPERVISION_* per axle
    vent_time: tuple[float, ...]  # time each axle has vented continuously, up to t (s)
    events: tuple[Event, ...]  # events raised at this step


@dataclass
class _Counters:
    rejected: int = 0  # commands refused (-)
    clamped: int = 0  # commands clamped (-)
    stale_steps: int = 0  # steps run on a stale command (-)
    in_bad_burst: set[int] = field(default_factory=set)  # event kinds currently bursting


class Supervisor:
    """Turns the controller's latest command into valve commands, applying the three rules."""

    def __init__(
        self, n_axles: int, params: SupervisionParams | None = None, valve_type: str = "pressure"
    ) -> None:
        self.n_axles = n_axles
        self.params = params or SupervisionParams()
        self.valve_type = valve_type  # VehicleParams.valve_type: what counts as venting
        self._mode: tuple[int, ...] = (MODE_APPLY,) * n_axles
        self.counters = _Counters()
        self._command: tuple[float, ...] | None = None
        self._command_t = -math.inf
        self._stale = False
        self._vent_time = [0.0] * n_axles
        self._vent_start: list[float | None] = [None] * n_axles
        self._vent_locked = [False] * n_axles
        self._refused = False
        self._pending: list[Event] = []

    def accept(
        self,
        pressure: Sequence[float],
        answers_t: float,
        demand: float,
        mode: Sequence[int] | None = None,
    ) -> bool:
        """Take a command answering the state at answers_t; False when it was refused, and the
        valves then follow the demand until the next command."""
        values = [float(p) for p in pressure]
        self._command_t = answers_t  # refused or not, the controller answered
        problem = command_problem(values, mode, self.n_axles)
        self._refused = problem is not None
        if problem is not None:
            self.counters.rejected += 1
            detail = f"refused command {values!r}: {problem}; valves at the driver's demand"
            self._burst(COMMAND_REJECTED, True, detail, _first_bad(values))
            return False
        self._burst(COMMAND_REJECTED, False, "", 0.0)
        ceiling = max(demand, 0.0)
        clamped = tuple([min(p, ceiling) for p in values])
        was_clamped = clamped != tuple(values)
        if was_clamped:
            self.counters.clamped += 1
            offending = next(p for p, c in zip(values, clamped, strict=True) if p != c)
            self._burst(COMMAND_CLAMPED, True, f"clamped to the demand {demand:.0f} Pa", offending)
        else:
            self._burst(COMMAND_CLAMPED, False, "", 0.0)
        self._command = clamped
        self._mode = (
            tuple([int(m) for m in mode]) if mode is not None else (MODE_APPLY,) * self.n_axles
        )
        return True

    def valve(self, t: float, demand: float) -> ValveState:
        """Valve commands for the period starting at t, under the driver's demand (Pa)."""
        events, self._pending = self._pending, []
        stale = t - self._command_t > self.params.command_timeout + 1e-12
        if stale != self._stale:
            kind = STALE_COMMAND if stale else RELEASED
            age = t - self._command_t
            events.append(Event(kind, 0, age, f"command age {age:.3f} s, all axles"))
            self._stale = stale
        if stale:
            self.counters.stale_steps += 1
            return self._at_demand(demand, SUPERVISION_STALE, events)
        if self._refused:
            return self._at_demand(demand, SUPERVISION_REFUSED, events)
        assert self._command is not None  # not stale: a command was accepted within the timeout
        pressure, mode, supervision = [], [], []
        for axle, accepted in enumerate(self._command):
            command = min(accepted, demand)  # the demand may have fallen since
            events += self._vent_rule(axle, t, self._venting(axle, command, demand))
            locked = self._vent_locked[axle]
            pressure.append(demand if locked else command)
            mode.append(MODE_APPLY if locked else self._mode[axle])
            supervision.append(SUPERVISION_VENT_TIMEOUT if locked else SUPERVISION_NONE)
        return ValveState(
            tuple(pressure), tuple(mode), tuple(supervision), tuple(self._vent_time), tuple(events)
        )

    def _venting(self, axle: int, command: float, demand: float) -> bool:
        """Whether an axle's valve vents: a dump/hold valve by its mode, a pressure-following
        one where its command is under vent_fraction x demand."""
        if self.valve_type == "dump_hold":
            return demand > 0.0 and self._mode[axle] == MODE_VENT
        return demand > 0.0 and command < self.params.vent_fraction * demand

    def _at_demand(self, demand: float, reason: int, events: list[Event]) -> ValveState:
        """Every valve at the demand: no axle vents, so every vent timer starts afresh."""
        self._vent_start = [None] * self.n_axles
        self._vent_time = [0.0] * self.n_axles
        self._vent_locked = [False] * self.n_axles
        return ValveState(
            (demand,) * self.n_axles,
            (MODE_APPLY,) * self.n_axles,
            (reason,) * self.n_axles,
            tuple(self._vent_time),
            tuple(events),
        )

    def _vent_rule(self, axle: int, t: float, venting: bool) -> list[Event]:
        if not venting:
            self._vent_start[axle] = None
            self._vent_time[axle] = 0.0
            if self._vent_locked[axle]:
                self._vent_locked[axle] = False
                return [Event(RELEASED, axle, 0.0, f"axle {axle} command re-applied")]
            return []
        start = self._vent_start[axle]
        self._vent_start[axle] = start = t if start is None else start
        vent = self._vent_time[axle] = t - start
        if not self._vent_locked[axle] and vent > self.params.max_vent_time + 1e-9:
            self._vent_locked[axle] = True
            return [Event(VENT_TIMEOUT, axle, vent, f"axle {axle} vented {vent:.2f} s")]
        return []

    def _burst(self, kind: int, bad: bool, detail: str, value: float) -> None:
        if bad and kind not in self.counters.in_bad_burst:
            self._pending.append(Event(kind, 0, value, detail))
        if bad:
            self.counters.in_bad_burst.add(kind)
        else:
            self.counters.in_bad_burst.discard(kind)


def command_problem(
    pressure: Sequence[float], mode: Sequence[int] | None, n_axles: int
) -> str | None:
    """Why no valve can carry out a command (the first reason), or None."""
    if len(pressure) != n_axles:
        return f"{len(pressure)} pressures for {n_axles} axle(s)"
    for axle, p in enumerate(pressure):
        if not math.isfinite(p):
            return f"pressure[{axle}] = {p!r} is not finite"
        if p < 0.0:
            return f"pressure[{axle}] = {p!r} Pa is negative"
    if mode is None:
        return None
    if len(mode) != n_axles:
        return f"{len(mode)} valve modes for {n_axles} axle(s)"
    for axle, m in enumerate(mode):
        if m not in VALVE_MODES:
            allowed = ", ".join(f"{k} ({name})" for k, name in VALVE_MODES.items())
            return f"mode[{axle}] = {m!r} is unknown; allowed: {allowed}"
    return None


def _first_bad(values: Sequence[float]) -> float:
    """The offending pressure an event carries: the first non-finite or negative one, else NaN."""
    return next((p for p in values if not (math.isfinite(p) and p >= 0.0)), math.nan)


def supervised_valve(
    n_axles: int, params: SupervisionParams | None = None, valve_type: str = "pressure"
) -> Any:
    """A valve hook for the in-process runner that applies the same supervision as the plant.

    The lock-step graph hands the supervisor the command answering state k at t_k; so does this
    hook, which makes in-process and graph runs of one scenario step through identical valves.
    valve_type: the vehicle's (VehicleParams.valve_type).
    """
    supervisor = Supervisor(n_axles, params, valve_type)

    def hook(
        t: float, command: Sequence[float], demand: float, mode: Sequence[int]
    ) -> tuple[tuple[float, ...], tuple[int, ...]]:
        supervisor.accept(command, t, demand, mode)
        state = supervisor.valve(t, demand)
        return state.pressure, state.mode

    return hook
