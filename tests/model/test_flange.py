"""The wheel load split's suspension roll moment, flange contact, Y/Q and Nadal's
limit, each against a hand calculation (docs/model.md sections 5 and 5.3)."""

from __future__ import annotations

import math

import pytest

from rail_abs_sim.model.adhesion import CONDITIONS
from rail_abs_sim.model.frames import axle_bends, suspension_references
from rail_abs_sim.model.params import preset
from rail_abs_sim.model.plant import Plant
from rail_abs_sim.model.scenario import load_scenario
from rail_abs_sim.model.wheelset import FLANGE_SLIDE, lateral_force, nadal_limit, wheelset_forces

from .conftest import SCENARIOS

COACH = preset("coach")
WET = CONDITIONS["wet"]


def _forces(p, y, y_dot=0.0, psi=0.0, V=10.0, radius=None):
    """One wheelset on straight level track, displaced by y, its wheels rolling at V on
    `radius` (m, default r0)."""
    omega = V / (p.r0 if radius is None else radius)
    return wheelset_forces(p, WET, V, 0.0, 0.0, y, y_dot, psi, 0.0, omega, omega)


@pytest.mark.parametrize("name", ["paper", "coach"])
def test_the_suspension_force_rolls_the_wheelset_at_axle_height(name):
    """The split holds the roll moment of k_y y at axle height, up to 15 % of the axle
    load. Straight track, no yaw rate: a (N_l - N_r) = r0 (-k_y y) alone."""
    p = preset(name)
    y = 0.004  # inside the flange clearance
    f = _forces(p, y)
    expected = p.r0 * (-p.k_y * y) / p.a
    assert f.load_l - f.load_r == pytest.approx(expected, rel=1e-9)
    assert f.load_l + f.load_r == pytest.approx(p.axle_load, rel=1e-12)


@pytest.mark.parametrize("side", [1.0, -1.0])
def test_no_flange_force_inside_the_clearance(side):
    inside = _forces(COACH, side * 0.999 * COACH.flange_clearance, y_dot=side * 0.1)
    assert (inside.flange_l, inside.flange_r, inside.flange_y_l, inside.flange_y_r) == (0, 0, 0, 0)
    assert (inside.n_l, inside.n_r) == (inside.load_l, inside.load_r)  # the tread takes Q


@pytest.mark.parametrize("side", [1.0, -1.0])
def test_flange_force_beyond_the_clearance_is_the_spring_and_damper_at_the_flange_angle(side):
    """2 mm beyond the clearance, moving outward at 0.05 m/s, no lateral slide (psi = y_dot/V):
    N_f = k_f d + c_f d_dot, pushing the wheelset back with N_f sin(gamma), and the flange's
    vertical part N_f cos(gamma) taken off the tread."""
    p, d, rate, V = COACH, 0.002, 0.05, 10.0
    f = _forces(p, side * (p.flange_clearance + d), y_dot=side * rate, psi=side * rate / V, V=V)
    normal = p.flange_stiffness * d + p.flange_damping * rate
    touching, free = (f.flange_l, f.flange_r) if side > 0 else (f.flange_r, f.flange_l)
    assert touching == pytest.approx(normal, rel=1e-12)
    assert free == 0.0
    lateral = f.flange_y_l + f.flange_y_r
    assert lateral == pytest.approx(-side * normal * math.sin(p.flange_angle), rel=1e-9)
    load, tread = (f.load_l, f.n_l) if side > 0 else (f.load_r, f.n_r)
    assert load - tread == pytest.approx(normal * math.cos(p.flange_angle), rel=1e-9)


def test_the_flange_alone_sits_at_nadals_limit_when_it_slides_down():
    """A positive angle of attack on the left flange (psi > 0, at rest laterally), the wheel
    turning so that the flange contact, at r_l + dr_f, does not slide along the rail: the
    contact slides down the flange, the friction on the wheel acts up it, and the flange's own
    lateral over vertical force is Nadal's (tan(gamma) - mu) / (1 + mu tan(gamma)), 1.342 at
    70 deg and mu 0.3."""
    p = COACH
    y = p.flange_clearance + 0.001
    flange_radius = p.r0 + p.conicity * y + p.flange_radius_offset
    f = _forces(p, y, psi=0.005, V=20.0, radius=flange_radius)
    assert f.flange_x_l == pytest.approx(0.0, abs=1e-6)
    vertical = f.load_l - f.n_l
    gamma, mu = p.flange_angle, p.flange_mu
    expected = (math.tan(gamma) - mu) / (1.0 + mu * math.tan(gamma))
    assert nadal_limit(gamma, mu) == pytest.approx(expected)
    assert expected == pytest.approx(1.3416, abs=1e-4)
    # the slide (-V psi cos(gamma) = 0.034 m/s) is beyond FLANGE_SLIDE: friction near mu N_f
    assert -f.flange_y_l / vertical == pytest.approx(expected, rel=0.03)


def test_the_flange_slides_along_the_rail_at_its_larger_radius():
    """Rolling on its tread, the wheel turns its flange contact, dr_f deeper, faster than the
    vehicle moves: it slides back along the rail at dr_f omega (0.24 m/s at 20 m/s on the coach),
    against the slide down the flange, (y_dot - V psi) cos(gamma) = -0.034 m/s. Coulomb friction
    opposes the slide: mu_f N_f in the slide's direction, mostly along the rail, eq (F2)."""
    p = COACH
    y = p.flange_clearance + 0.001
    f = _forces(p, y, psi=0.005, V=20.0, radius=p.r0 + p.conicity * y)
    omega = 20.0 / (p.r0 + p.conicity * y)
    along_rail = -p.flange_radius_offset * omega
    down = -20.0 * 0.005 * math.cos(p.flange_angle)
    speed = math.sqrt(along_rail**2 + down**2 + FLANGE_SLIDE**2)
    friction = p.flange_mu * f.flange_l
    assert f.flange_x_l == pytest.approx(-friction * along_rail / speed, rel=1e-9)
    assert f.flange_x_l > 0.0  # forward on the wheel: it brakes the spin, pulls the vehicle
    up = -friction * down / speed
    lateral = -f.flange_l * math.sin(p.flange_angle) + up * math.cos(p.flange_angle)
    assert f.flange_y_l == pytest.approx(lateral, rel=1e-9)


def test_y_over_q_in_quasi_static_curving_matches_the_hand_calculation():
    """coach_curve.yaml's coach coasting in its 250 m curve until steady, in flange contact on
    the leading axle's outer wheel. By hand, for that axle: the rails' net lateral force
    balances the suspension and the unbalanced lateral force, Y_l Q_l - Y_r Q_r =
    m_axle u - k_y (y - y_ref) (Y positive outward for each rail); and the wheel loads follow
    the roll balance Q_l - Q_r = (h m_axle u - I_y omega V kappa + r0 F_s + h_b F_b) / a, with
    F_b = k_y sum (y_i - y_ref_i) / 4 the body's share of the secondary springs' push (V10)."""
    scenario = load_scenario(SCENARIOS / "coach_curve.yaml")
    plant = Plant.from_scenario(scenario)
    for _ in range(5500):  # 5.5 s: 120 m, into the curve; the brake comes at 6 s
        plant.advance((0.0,) * 4)
    truth, p = plant.truth(), plant.params
    kappa, cant = truth.curvature, truth.cant
    assert kappa == pytest.approx(1 / 250.0)
    assert truth.flange_force_right[0] > 1000.0 and truth.flange_force_left[0] == 0.0
    assert abs(truth.y_dot[0]) < 1e-4 and abs(truth.psi_dot[0]) < 1e-3  # quasi-static
    u = p.g * cant - truth.v**2 * kappa
    assert truth.axle_curvature == pytest.approx([kappa] * 4)
    bends = axle_bends(p, truth.axle_curvature, [kappa, kappa])
    refs = suspension_references(p, bends, truth.y, truth.psi)
    suspension = -p.k_y * (truth.y[0] - refs[0][0])
    body = sum(p.k_y * (y - y_ref) for y, (y_ref, _) in zip(truth.y, refs, strict=True)) / 4
    q_l, q_r = truth.wheel_load_left[0], truth.wheel_load_right[0]
    net_y = truth.y_q_left[0] * q_l - truth.y_q_right[0] * q_r
    assert net_y == pytest.approx(p.axle_mass * u + suspension + body, rel=0.01)
    omega = 0.5 * (truth.omega_left[0] + truth.omega_right[0])
    roll = (
        p.roll_height * p.axle_mass * u
        - p.I_y * omega * truth.v * kappa
        + p.r0 * suspension
        + p.h_body * body
    )
    assert q_l - q_r == pytest.approx(roll / p.a, rel=1e-3, abs=50.0)
    assert lateral_force(plant.forces[0], math.sin(p.delta0)) == pytest.approx(-net_y, rel=1e-9)
    assert truth.nadal_limit == pytest.approx(nadal_limit(p.flange_angle, p.flange_mu))
