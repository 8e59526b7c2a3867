"""Tier 2: property-based tests over random valid parameters and inputs (hypothesis)."""

from __future__ import annotations

import math

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rail_abs_sim.model.adhesion import AdhesionCondition
from rail_abs_sim.model.contact import polach_factor, she_factor
from rail_abs_sim.model.plant import Plant

from .conftest import make_scenario

SETTINGS = settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@st.composite
def braking_case(draw):
    overrides = {
        "m_wheelset": draw(st.floats(500.0, 3000.0)),
        "m_carried": draw(st.sampled_from([0.0, 2000.0, 8000.0])),
        "I_y": draw(st.floats(30.0, 300.0)),
        "r0": draw(st.floats(0.3, 0.6)),
        "conicity": draw(st.floats(0.0, 0.4)),
        "delta0": draw(st.floats(0.0, 0.1)),
        "f11": draw(st.floats(1e6, 3e7)),
        "f22": draw(st.floats(1e6, 3e7)),
        "saturation": draw(st.sampled_from(["polach", "she"])),
        "pad_area": draw(st.floats(0.0, 0.06)),
        "dead_time": draw(st.sampled_from([0.0, 0.01, 0.05])),
        "n_axles": draw(st.sampled_from([1, 2])),
        "solid_axle": draw(st.booleans()),
    }
    mu0 = draw(st.floats(0.03, 0.6))
    k_a = draw(st.floats(0.05, 1.0))
    condition = {
        "mu0": mu0,
        "kA": k_a,
        "kS": draw(st.floats(0.0, 1.0)) * k_a,
        "A": draw(st.floats(0.1, 1.0)),
        "B": draw(st.floats(0.0, 1.0)),
    }
    pressure = draw(st.floats(0.0, 5.0e5))
    speed = draw(st.floats(0.5, 40.0))
    return overrides, condition, pressure, speed


@SETTINGS
@given(braking_case())
def test_braking_on_level_straight_track_is_well_behaved(case):
    overrides, condition, pressure, speed = case
    scenario = make_scenario(
        overrides=overrides,
        adhesion={"condition": "rand", "conditions": {"rand": condition}},
        initial={"speed": speed},
    )
    plant = Plant.from_scenario(scenario)
    command = (pressure,) * plant.n_axles
    last_v = plant.V
    for _ in range(300):
        plant.advance(command)
        state = plant.state_vector()
        assert all(math.isfinite(v) for v in state)
        assert min(plant.omega_l + plant.omega_r) >= 0.0
        speed = plant.V
        assert speed <= last_v + 1e-12  # never speeds up while braking on level track
        last_v = speed
        if not plant.stopped:
            for f in plant.forces:
                for slip in (f.gx_l, f.gx_r):
                    assert -1e-9 <= slip <= 1.0 + 1e-9
        if plant.stopped:
            break


@SETTINGS
@given(st.floats(0.0, 1e9), st.floats(1.0, 1e5), st.floats(0.01, 1.0), st.floats(0.0, 1.0))
def test_saturated_force_never_exceeds_mu_n(f_lin, mu_n, k_a, ks_ratio):
    k_s = ks_ratio * k_a
    assert polach_factor(f_lin, mu_n, k_a, k_s) * f_lin <= mu_n * (1 + 1e-12)
    assert she_factor(f_lin, mu_n) * f_lin <= mu_n * (1 + 1e-12)


@SETTINGS
@given(st.floats(0.01, 1.0), st.floats(0.01, 1.0), st.floats(0.0, 10.0), st.floats(0.0, 100.0))
def test_falling_friction_stays_between_a_mu0_and_mu0(mu0, a, b, w):
    cond = AdhesionCondition("x", mu0=mu0, kA=1.0, kS=0.5, A=a, B=b)
    assert a * mu0 * (1 - 1e-12) <= cond.mu(w) <= mu0 * (1 + 1e-12)
