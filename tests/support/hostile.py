"""Hostile controller plugins: each answers the demand until t = 2 s, then misbehaves."""

from __future__ import annotations

import math
import os
import time

from rail_abs_controller.api import (
    MODE_APPLY,
    Controller,
    ControllerInput,
    ControllerOutput,
    ParamSpec,
)

FROM_T = 2.0  # simulated time from which each misbehaves (s)
SLOW_STEP = 0.5  # wall time of each of Slow's steps from FROM_T on (s): above step_timeout


class _Hostile(Controller):
    PARAMETERS: dict = {}  # noqa: RUF012

    def step(self, inp: ControllerInput) -> ControllerOutput:
        if inp.t >= FROM_T:
            return self.misbehave(inp)
        return answer(inp, inp.demand_pressure)

    def misbehave(self, inp: ControllerInput) -> ControllerOutput:
        raise NotImplementedError


def answer(inp: ControllerInput, pressure: float, mode: int = MODE_APPLY) -> ControllerOutput:
    n = len(inp.slip_resultant)
    return ControllerOutput((pressure,) * n, (mode,) * n, inp.slip_resultant, True)


class Raises(_Hostile):
    NAME = "raises"

    def misbehave(self, inp):
        return 1 / 0


class OutOfMemory(_Hostile):
    NAME = "out_of_memory"

    def misbehave(self, inp):
        raise MemoryError("hostile: no memory left")


class Hangs(_Hostile):
    NAME = "hangs"

    def misbehave(self, inp):
        time.sleep(3600.0)


class Slow(_Hostile):
    NAME = "slow"

    def misbehave(self, inp):
        time.sleep(SLOW_STEP)
        return answer(inp, inp.demand_pressure)


class AnswersNaN(_Hostile):
    NAME = "nan"

    def misbehave(self, inp):
        return answer(inp, math.nan)


class Negative(_Hostile):
    NAME = "negative"

    def misbehave(self, inp):
        return answer(inp, -5.0e5)


class WrongLength(_Hostile):
    NAME = "wrong_length"

    def misbehave(self, inp):
        n = len(inp.slip_resultant) + 1
        return ControllerOutput((inp.demand_pressure,) * n, (MODE_APPLY,) * n, (0.0,) * n, True)


class UnknownMode(_Hostile):
    NAME = "unknown_mode"

    def misbehave(self, inp):
        return answer(inp, inp.demand_pressure, mode=99)


class NotAnOutput(_Hostile):
    NAME = "not_an_output"

    def misbehave(self, inp):
        return "vent, please"


class Exits(_Hostile):
    NAME = "exits"

    def misbehave(self, inp):
        os._exit(7)


class BadConstructor(Controller):
    NAME = "bad_constructor"
    PARAMETERS: dict = {}  # noqa: RUF012

    def __init__(self, n_axles, params=None):
        raise RuntimeError("hostile constructor")

    def step(self, inp):  # pragma: no cover - never constructed
        raise AssertionError


class ClashingParameter(Controller):
    """A plugin parameter named like one of the host's own."""

    NAME = "clashing"
    PARAMETERS: dict = {"wheel_radius": ParamSpec(0.42, 0.1, 1.5, "a name the host has too (m)")}  # noqa: RUF012

    def step(self, inp):
        return answer(inp, inp.demand_pressure)
