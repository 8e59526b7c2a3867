"""The oracle's brake (model/oracle.py, eqs O1-O4): each law by hand, then on the
coach of the shipped WSP programme: the conditioning axles hold their slip, a short patch is
crossed at the demand."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from rail_abs_sim.analysis.in_process import record_run
from rail_abs_sim.analysis.metrics import BRAKE, TRUTH, axle_slip, stamps
from rail_abs_sim.model.errors import ParameterError
from rail_abs_sim.model.oracle import (
    OracleParams,
    conditioning_torque,
    held_torque,
    peak_torque,
    slides_through,
)
from rail_abs_sim.model.scenario import scenario_from_mapping
from rail_abs_sim.wsp_test import ControllerUnderTest, battery_spec, default_programme
from rail_abs_sim.wsp_test import load_programme as _load


def test_the_peak_and_the_hold_by_hand():
    assert peak_torque(0.02, 5000.0) == pytest.approx(4900.0)  # eq (O1)
    assert held_torque(0.02, 4900.0, 3000.0, beyond_peak=False) == 4900.0  # eq (O2)
    assert held_torque(0.02, 4900.0, 3000.0, beyond_peak=True) == pytest.approx(2940.0)
    assert held_torque(0.02, 2000.0, 3000.0, beyond_peak=True) == 2000.0


def test_sliding_through_pays_up_to_the_impulse_balance():
    """T_fill 10, T_kin 2, T_peak 4 N m, J 1 kg m^2, omega 8 rad/s: the wheel locks after
    t_lock = 8 / (10 - 2) = 1 s; sliding gives 10 + 2 (t - 1) N m s against holding's 4 t,
    equal at t = 4 s, eq (O3)."""
    assert slides_through(10.0, 4.0, 2.0, 8.0, 1.0, 0.5)  # crosses before it would lock
    assert slides_through(10.0, 4.0, 2.0, 8.0, 1.0, 4.0)  # 16 against 16
    assert not slides_through(10.0, 4.0, 2.0, 8.0, 1.0, 4.01)
    assert not slides_through(10.0, 4.0, 2.0, 8.0, 1.0, 1.0e4)  # a long zone: hold
    assert not slides_through(3.0, 4.0, 2.0, 8.0, 1.0, 0.5)  # the cap does not bind


def test_the_conditioning_hold_is_a_first_order_lag_on_the_spin():
    """J d(omega)/dt = T_creep - T_b, so T_b of eq (O4) gives d(omega)/dt = -(omega - w_c) / tau."""
    inertia, tau, t_creep = 120.0, 0.05, 3000.0
    for omega, target in ((40.0, 30.0), (30.0, 30.0), (31.0, 30.0)):
        t_brake = conditioning_torque(t_creep, omega, target, inertia, tau)
        rate = (t_creep - t_brake) / inertia
        assert rate == pytest.approx(-(omega - target) / tau)
    assert conditioning_torque(t_creep, 10.0, 30.0, inertia, tau) == 0.0  # never a drive


@pytest.mark.parametrize(
    ("field", "value"),
    [("margin", -0.1), ("margin", 0.6), ("condition_axles", -1), ("condition_slip", 0.0),
     ("condition_slip", 1.0), ("condition_tau", 0.0), ("margin", float("nan"))],
)  # fmt: skip
def test_bad_oracle_parameters_are_named(field, value):
    with pytest.raises(ParameterError, match=f"oracle.{field}"):
        OracleParams(**{field: value})


def _oracle_run(case: str, **params: float):
    """The shipped programme's case with the oracle, these parameters."""
    programme = _load(default_programme())
    spec = battery_spec(programme, ControllerUnderTest("none", {}))
    document = next(
        c.document for c in spec.cases
        if c.factors["programme_case"] == case and c.factors["role"] == "oracle:peak"
    )  # fmt: skip
    document = copy.deepcopy(dict(document))
    document["controller"] = {"name": "oracle", "params": params, "truth_inputs": True}
    return record_run(scenario_from_mapping(document))[1]


@pytest.mark.slow
def test_the_conditioning_axles_hold_their_slip_and_the_others_their_peak():
    """low_emergency_80 with the leading bogie conditioning at 30 %: in the zone, above
    5 m/s, axles 0-1 slide at 0.30 (the lag settles within 0.01), axles 2-3 stay at their
    peak's creepage, under 3 % (low rail's peak lies at 2.2 % at 44 m/s to 6.4 % at 5 m/s
    uncleaned, contact.peak_point, and lower on the cleaned rail they run on)."""
    bag = _oracle_run("low_emergency_80", condition_axles=2, condition_slip=0.3)
    truth = bag[TRUTH]
    slip = axle_slip(truth)
    settled = (np.asarray(truth["v"]) > 5.0) & (stamps(truth) > 3.0)
    assert settled.sum() > 100
    for axle in (0, 1):
        assert np.median(slip[settled, axle]) == pytest.approx(0.30, abs=0.01)
    for axle in (2, 3):
        assert np.max(slip[settled, axle]) < 0.03


@pytest.mark.slow
def test_a_short_patch_is_crossed_at_the_demand_and_shortens_the_stop():
    """intermittent_160: with slide_through every cylinder stays at the demand's fill on the
    first patches (each 30 m, crossed in 0.7 s without a lock); without it the cap takes
    pressure off on each, and the stop is longer."""
    through, held = (_oracle_run("intermittent_160", slide_through=v) for v in (1.0, 0.0))
    drops = [np.diff(_early_pressure(bag), axis=0) for bag in (through, held)]
    assert np.all(drops[0] >= -1.0)  # never taken off: only the demand's fill (Pa)
    assert np.min(drops[1]) < -1.0e3
    stops = [float(np.asarray(bag[TRUTH]["s"])[-1]) for bag in (through, held)]
    assert stops[0] < 0.8 * stops[1]


def _early_pressure(bag) -> np.ndarray:
    """The cylinders' pressures over the first 8 s (Pa), one column per axle."""
    early = stamps(bag[BRAKE]) < 8.0
    return np.asarray(bag[BRAKE]["pressure"], dtype=float)[early]
