"""Tier 1: model pieces against closed forms."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rail_abs_sim.model import brake, contact, lateral
from rail_abs_sim.model.adhesion import CONDITIONS, AdhesionMap, Patch
from rail_abs_sim.model.params import VehicleParams, preset
from rail_abs_sim.model.plant import Plant
from rail_abs_sim.model.track import Segment, Track, cant_from_mm
from rail_abs_sim.model.wheelset import wheelset_forces

from .conftest import make_scenario

P = preset("paper")
KAPPA = -1.0 / 300.0


def pure_rolling_offset(kappa: float) -> float:
    """y = -a r0 kappa / lambda: no longitudinal creepage without yaw (docs/model.md section 3)."""
    return -P.a * P.r0 * kappa / P.conicity


def forces(V, kappa=0.0, cant=0.0, y=0.0, yd=0.0, psi=0.0, psid=0.0, wl=None, wr=None, p=P):
    """The kernel's wheelset forces on wet rail; the wheels rolling at V / r0 unless given."""
    roll = V / p.r0
    return wheelset_forces(
        p, CONDITIONS["wet"], V, kappa, cant, y, yd, psi, psid,
        roll if wl is None else wl, roll if wr is None else wr,
    )  # fmt: skip


def test_pure_rolling_offset_is_20_1_mm_toward_the_outer_rail():
    y = pure_rolling_offset(KAPPA)
    assert y == pytest.approx(0.7175 * 0.42 / (0.05 * 300.0))
    assert y == pytest.approx(0.0201, abs=5e-5)
    assert y > 0.0  # right-hand curve: the outer rail is the left one, y points left


@pytest.mark.parametrize("kappa", [-1 / 300, 1 / 300, -1 / 1000, 1 / 150])
def test_pure_rolling_line_has_no_longitudinal_creepage(kappa):
    f = forces(20.0, kappa, y=pure_rolling_offset(kappa))
    assert f.gx_l == pytest.approx(0.0, abs=1e-12)
    assert f.gx_r == pytest.approx(0.0, abs=1e-12)
    assert f.gsp_l == pytest.approx(-math.sin(P.delta0) / P.r0 + math.cos(P.delta0) * kappa)


@pytest.mark.parametrize("V", [1.0, 10.0, 30.0])
def test_locked_wheel_has_creepage_one_on_straight_track(V):
    f = forces(V, wl=0.0, wr=0.0)
    assert f.gx_l == pytest.approx(1.0) and f.gx_r == pytest.approx(1.0)


@pytest.mark.parametrize(
    ("slip", "yd", "psid"),
    [(0.01, 0.0, 0.0), (0.0, 0.04, 0.0), (0.0, 0.0, 0.2), (-0.003, 0.02, -0.1)],
)
def test_kalker_forces_oppose_the_creepage(slip, yd, psid):
    V = 20.0
    spin = V / P.r0 * (1.0 - slip)
    f = forces(V, yd=yd, psid=psid, wl=spin, wr=spin, p=P.replace(saturation="linear"))
    for side in ("l", "r"):
        gx, gsp = getattr(f, f"gx_{side}"), getattr(f, f"gsp_{side}")
        fx, fy, mz = (getattr(f, f"{name}_{side}") for name in ("fx", "fy", "mz"))
        assert fx == pytest.approx(-P.f11 * gx)
        assert fy == pytest.approx(-P.f22 * f.gy - P.f23 * gsp)
        assert mz == pytest.approx(P.f23 * f.gy - P.f33 * gsp)
        # dissipation is non-negative: the coefficient matrix is positive definite
        assert -(fx * gx + fy * f.gy + mz * gsp) >= 0.0


@pytest.mark.parametrize("u", [0.0, 0.5, 1.0, 2.0, 2.999, 3.0, 3.001, 10.0, 1e4])
def test_she_saturation_never_exceeds_mu_n_and_is_continuous(u):
    mu_n = 1000.0
    f_sat = contact.she_factor(u * mu_n, mu_n) * u * mu_n
    expected = mu_n * (u - u * u / 3 + u**3 / 27) if u <= 3 else mu_n
    assert f_sat == pytest.approx(expected, abs=1e-9)
    assert f_sat <= mu_n + 1e-9


@pytest.mark.parametrize("name", ["dry", "wet", "low"])
def test_polach_small_creep_slope_and_bound(name):
    cond = CONDITIONS[name]
    mu_n = 2000.0

    def polach_force(f_lin: float) -> float:
        return contact.polach_factor(f_lin, mu_n, cond.kA, cond.kS) * f_lin

    assert contact.polach_factor(1e-6, mu_n, cond.kA, cond.kS) == pytest.approx(
        0.5 * (cond.kA + cond.kS), rel=1e-6
    )
    for f_lin in np.geomspace(1.0, 1e9, 40):
        assert polach_force(float(f_lin)) <= mu_n * (1 + 1e-12)
    # at very large creep Polach tends to mu N (2/pi) atan(kS eps) -> mu N
    assert polach_force(1e12) == pytest.approx(mu_n, rel=1e-3)


@pytest.mark.parametrize("name", ["dry", "wet", "low", "paper"])
def test_falling_friction_limits(name):
    cond = CONDITIONS[name]
    assert cond.mu(0.0) == pytest.approx(cond.mu0)
    assert cond.mu(1e3) == pytest.approx(cond.A * cond.mu0, rel=1e-6)
    assert cond.mu(5.0) < cond.mu(1.0) or cond.B == 0.0


@pytest.mark.parametrize(
    ("kappa", "cant"), [(0.0, 0.0), (1 / 300, 0.0), (-1 / 300, 0.1), (1 / 500, 0.05)]
)
def test_normal_forces_sum_to_the_axle_load_and_load_the_outer_wheel(kappa, cant):
    V = 20.0
    f = forces(V, kappa, cant, wl=0.0, wr=0.0)  # no spin: no gyroscopic roll moment
    assert f.load_l + f.load_r == pytest.approx(P.axle_load)
    u = P.g * cant * np.sign(kappa) - V * V * kappa  # the unbalanced lateral acceleration
    assert f.load_l - f.load_r == pytest.approx(P.axle_mass * u * P.cg_height / P.a)
    if kappa > 0 and u < 0:  # left curve, cant deficiency: right (outer) wheel loaded
        assert f.load_r > f.load_l


def test_cant_balance_gives_equal_loads():
    V = 17.0
    cant = V * V / 300.0 / P.g
    f = forces(V, -1 / 300, cant, wl=0.0, wr=0.0)
    assert f.load_l == pytest.approx(f.load_r)


def test_brake_torque_eq_24():
    assert brake.brake_torque(4.0e5, P) == pytest.approx(4.0e5 * 0.03 * 0.35 * 2 * 0.25)


@pytest.mark.parametrize("command,tau", [(4e5, "tau_fill"), (0.0, "tau_vent")])
def test_actuator_first_order_lag_is_exact_without_rate_limit(command, tau):
    p = P.replace(rate_fill=math.inf, rate_vent=math.inf)
    p0 = 0.0 if command > 0 else 4e5
    pressure, h = p0, 1e-3
    for _ in range(200):
        pressure = brake.actuator_step(pressure, command, h, p)
    expected = command + (p0 - command) * math.exp(-0.2 / getattr(p, tau))
    assert pressure == pytest.approx(expected, rel=1e-9)


def test_actuator_rate_limit_bounds_and_fill_slower_than_vent():
    p = P.replace(rate_fill=1e5, tau_fill=1e-3, tau_vent=1e-3)
    pressure = 0.0
    for _ in range(100):
        pressure = brake.actuator_step(pressure, 1e7, 1e-3, p)
    assert pressure == pytest.approx(1e4)  # 0.1 s at 1e5 Pa/s
    assert brake.actuator_step(p.p_max, 1e9, 1.0, p) == p.p_max
    assert brake.actuator_step(0.0, -5.0, 1.0, p) == 0.0
    assert P.tau_fill > P.tau_vent


def test_dead_time_delays_by_whole_periods():
    line = brake.DeadTime(0.02, 0.001, (0.0,))
    assert line.steps == 20
    out = [line.push((float(k),))[0] for k in range(25)]
    assert out[:20] == [0.0] * 20 and out[20:] == [0.0, 1.0, 2.0, 3.0, 4.0]


def test_track_clothoid_curve_and_gradient():
    track = Track(
        [
            Segment("straight", 100.0, gradient=0.01),
            Segment("clothoid", 50.0, curvature=-1 / 300, cant=0.1),
            Segment("curve", 200.0, curvature=-1 / 300, cant=0.1, gradient=-0.02),
        ]
    )
    assert track.at(50.0)[:3] == (0.0, 0.0, 0.01)
    kappa, cant, _, dk, dc = track.at(125.0)
    assert kappa == pytest.approx(-0.5 / 300) and cant == pytest.approx(0.05)
    assert dk == pytest.approx(-1 / 300 / 50) and dc == pytest.approx(0.1 / 50)
    assert track.at(200.0)[:3] == pytest.approx((-1 / 300, 0.1, -0.02))
    assert track.at(10.0)[0] == 0.0  # backwards look-up works
    assert track.at(1e6)[0] == pytest.approx(-1 / 300)  # beyond the end: last segment continues
    assert cant_from_mm(150.0, 1.435) == pytest.approx(math.asin(0.15 / 1.435))
    assert cant_from_mm(150.0, 1.5) == pytest.approx(math.asin(0.1))  # standard gauge's 2a


def test_cant_in_mm_is_over_the_vehicles_contact_point_spacing():
    """cant_mm: 100 mm lifts the outer rail over the vehicle's 2a: 1.5 m on the coach (asin
    (0.1 / 1.5) = 66.7 mrad), the paper's 1.435 m on its wheelset (69.7 mrad)."""
    curve = {"segments": [{"kind": "curve", "length": 500.0, "radius": 300.0,
                           "direction": "left", "cant_mm": 100.0}]}  # fmt: skip
    coach = make_scenario(vehicle={"preset": "coach", "overrides": {}}, track=curve)
    paper = make_scenario(track=curve)
    assert coach.segments[0].cant == pytest.approx(math.asin(0.1 / 1.5), rel=1e-12)
    assert paper.segments[0].cant == pytest.approx(math.asin(0.1 / 1.435), rel=1e-12)


def test_adhesion_map_precedence():
    amap = AdhesionMap("dry", [Patch(10.0, 20.0, "wet")], [Patch(1.0, 2.0, "low")])
    assert amap.at(0.0, 0.0).name == "dry"
    assert amap.at(15.0, 0.0).name == "wet"
    assert amap.at(15.0, 1.5).name == "low"
    assert amap.at(50.0, 1.5).name == "low"


def test_lateral_linear_reproduces_the_papers_matrix_entries():
    V = 17.0
    M, C, K = lateral.matrices(P, V)
    c = math.cos(P.delta0)
    assert M[0, 0] == 1250.0 and M[1, 1] == 688.0
    assert C[0, 0] == pytest.approx(2 * P.f22 * c / V)
    assert C[1, 1] == pytest.approx(2 * P.f11 * P.a**2 / V, rel=1e-3)  # + 2 f33/V, tiny
    assert K[0, 1] == pytest.approx(-2 * P.f22 * c)
    assert K[1, 0] == pytest.approx(2 * P.f11 * P.conicity * P.a / P.r0)
    assert K[1, 1] == pytest.approx(P.k_psi, rel=0.02)  # + 2 f23, about 1 %


@pytest.mark.parametrize("V", [5.0, 17.0, 30.0])
def test_free_wheelset_oscillates_near_klingels_frequency(V):
    free = P.replace(k_y=0.0, k_psi=0.0)
    f_lin = lateral.hunting_frequency(free, V)
    assert f_lin == pytest.approx(lateral.kinematic_frequency(free, V), rel=0.05)


def test_params_defaults_are_table_1():
    p = VehicleParams()
    assert (p.f11, p.f22, p.f23, p.f33) == (7.44e6, 6.79e6, 13.7e3, 3120.0)
    assert p.f_table_unassigned == 2.563e6
    assert p.axle_load == pytest.approx(12262.5)


def test_the_wheel_loads_take_the_bodys_share_at_its_height():
    """The coach in a curve off its flanges: the roll balance of eqs (13)-(14) with the body's
    share F_b at h_body (eq (V10)) written out; 1 kN of it moves h_b F_b / (2a) = 1167 N."""
    p = preset("coach")
    V, kappa, cant, y, psid, omega = 20.0, 1 / 500, 0.05, 0.003, 0.001, 20.0 / 0.46
    state = (V, kappa, cant, y, 0.0, 0.001, psid, omega, omega)
    loads = []
    for body in (0.0, 1000.0):
        f = wheelset_forces(p, CONDITIONS["wet"], *state, 0.0, 0.001, None, body)
        moment = (
            p.roll_height * p.axle_mass * (p.g * cant - V * V * kappa)
            - p.I_y * omega * (psid + V * kappa)
            - p.r0 * p.k_y * (y - 0.001)
            + p.h_body * body
        )
        half, diff = 0.5 * p.axle_load, 0.5 * moment / p.a
        assert (f.load_l, f.load_r) == pytest.approx((half + diff, half - diff), rel=1e-12)
        loads.append(f.load_l)
    assert loads[1] - loads[0] == pytest.approx(1.75 * 1000.0 / (2 * 0.75), rel=1e-9)


def test_load_transfer_follows_the_creep_force_not_the_gradient():
    downhill = {"segments": [{"kind": "straight", "length": 5000.0, "gradient": -0.03}]}
    coasting = Plant.from_scenario(
        make_scenario(track=downhill, vehicle={"preset": "lrv", "overrides": {}})
    )
    for _ in range(200):
        coasting.advance((0.0, 0.0))
    front, rear = coasting.forces
    # only the small creep force that spins the wheels up shifts load (a V_dot-based transfer
    # would shift M g sin(theta) h x / sum x^2, about 4 %)
    assert front.n_l + front.n_r == pytest.approx(rear.n_l + rear.n_r, rel=0.01)
    braking = Plant.from_scenario(make_scenario(vehicle={"preset": "lrv", "overrides": {}}))
    for _ in range(2000):
        braking.advance((4.0e5, 4.0e5))
    front, rear = braking.forces
    lrv = braking.params
    decel = -sum(f.FX_l + f.FX_r for f in braking.forces) / lrv.vehicle_mass
    # one bogie under its body share: the body's force through the pivot at h_pivot, the frame
    # at h_bogie, the wheelsets at r0, over the wheelbase (docs/model.md eqs (V2)-(V6))
    moment = decel * (lrv.m_body * lrv.h_pivot + lrv.m_bogie * lrv.h_bogie + 2 * 1200.0 * lrv.r0)
    expected = moment / lrv.bogie_wheelbase
    assert (front.n_l + front.n_r) - lrv.axle_load == pytest.approx(expected, rel=0.01)
    assert front.n_l + front.n_r > rear.n_l + rear.n_r


@pytest.mark.parametrize(
    "name", ["paper", "abs_off", "gradient_curve", "low_adhesion_patch", "coach_emergency_160"]
)
def test_the_reported_acceleration_never_points_forward_while_the_vehicle_slows(name):
    """In the last steps before rest (below V_MIN), while V still falls, the truth state and the
    accelerometer read no forward acceleration: below V_MIN it is the integrated one."""
    from rail_abs_sim.model.scenario import load_scenario  # noqa: PLC0415
    from rail_abs_sim.model.simulate import run  # noqa: PLC0415

    from .conftest import SCENARIOS  # noqa: PLC0415

    result = run(load_scenario(SCENARIOS / f"{name}.yaml"))
    speed = result.v[1:]
    falling = (np.diff(result.v) < 0.0) & (speed > 0.0) & (speed < 1.0)  # at rest it reads 0
    assert falling.sum() > 5
    assert np.all(result.acceleration[1:][falling] < 0.0)


def test_a_steady_start_is_the_force_based_equilibrium_and_stays_there():
    """`initial.lateral: steady` is the force-based equilibrium, the contact saturated at the
    start (paper.yaml: about 6.86 mm and 0.435 mrad), not the linear one of the small-creep
    slope (13.247 mm and 0.696 mrad, from which psi falls to 0.03 mrad within 50 ms): the plant
    starts there and stays."""
    from rail_abs_sim.model.scenario import load_scenario  # noqa: PLC0415

    from .conftest import SCENARIOS  # noqa: PLC0415

    plant = Plant.from_scenario(load_scenario(SCENARIOS / "paper.yaml"))
    y0, psi0 = plant.y[0], plant.psi[0]
    assert y0 == pytest.approx(6.86e-3, abs=0.01e-3)
    assert psi0 == pytest.approx(0.435e-3, abs=0.005e-3)
    for _ in range(50):  # 50 ms coasting, no brake
        plant.advance((0.0,))
    assert plant.y[0] == pytest.approx(y0, rel=1e-3)
    assert plant.psi[0] == pytest.approx(psi0, rel=1e-3)
