"""A coasting run's mechanical energy never rises (docs/model.md section 6, "Energy").

Before the fix, the paper's wheelset coasting in its 300 m curve gained 462 J in 20 s (V from
22.2222 to 22.2336 m/s), in every step: the creep yaw moment's power at the track frame's turn
rate V kappa and the spin moment's power at sin(delta0) omega were dissipated in the contact
but taken from no equation of motion."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rail_abs_sim.model.frames import axle_bends, bogie_frames, suspension_references
from rail_abs_sim.model.plant import Plant
from rail_abs_sim.model.scenario import load_scenario
from rail_abs_sim.model.vehicle import pivot_positions

from .conftest import SCENARIOS


def mechanical_energy(plant: Plant) -> float:
    """Kinetic energy of the vehicle and the wheelsets, and the springs' potential energy (J):
    primary, secondary (the bogie frames' springs to the body) and flange."""
    p = plant.params
    pivots = [plant.track.at(plant.s + x)[0] for x in pivot_positions(p)]
    bends = axle_bends(p, plant.truth().axle_curvature, pivots)
    energy = 0.5 * p.vehicle_mass * plant.V**2
    for y_b, psi_b in bogie_frames(p, bends, plant.y, plant.psi):
        energy += 0.5 * (p.secondary_k_y * y_b**2 + p.secondary_k_psi * psi_b**2)
    refs = suspension_references(p, bends, plant.y, plant.psi)
    for i, (y_ref, psi_ref) in enumerate(refs):
        energy += 0.5 * p.I_y * (0.5 * (plant.omega_l[i] + plant.omega_r[i])) ** 2
        energy += 0.5 * (p.m_wheelset * plant.yd[i] ** 2 + p.I_z * plant.psid[i] ** 2)
        energy += 0.5 * p.k_y * (plant.y[i] - y_ref) ** 2
        energy += 0.5 * p.k_psi * (plant.psi[i] - psi_ref) ** 2
        if p.flange_contact:
            for depth in (plant.y[i] - p.flange_clearance, -plant.y[i] - p.flange_clearance):
                energy += 0.5 * p.flange_stiffness * max(depth, 0.0) ** 2
    return energy


@pytest.mark.parametrize(
    ("name", "start"), [("paper", 0.0), ("coach_curve", 200.0), ("gradient_curve", 100.0)]
)
def test_the_energy_of_a_coasting_run_never_rises(name, start):
    """10 s unbraked (no driver demand) from the steady curving state in the scenario's curve,
    no running resistance. gradient_curve's lrv runs down its constant 2.5 % gradient: its
    potential energy M g sin(theta) (s - s0) counts."""
    scenario = load_scenario(SCENARIOS / f"{name}.yaml")
    scenario = scenario.replace(s0=start, initial_lateral="steady", driver_steps=())
    plant = Plant.from_scenario(scenario)
    p = plant.params

    def total() -> float:
        height = math.sin(plant.truth().gradient) * (plant.s - start)
        return mechanical_energy(plant) + p.vehicle_mass * p.g * height

    energy = [total()]
    for _ in range(round(10.0 / plant.dt)):
        plant.advance((0.0,) * plant.n_axles)
        energy.append(total())
    steps = np.diff(energy)
    print(
        f"{name}: {energy[0]:.0f} J, change {energy[-1] - energy[0]:+.1f} J, max step "
        f"{steps.max():+.3g} J"
    )
    assert steps.max() <= 0.0
    assert energy[-1] < energy[0]
