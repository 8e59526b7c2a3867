"""Rolling radii and creepages of the two wheels of one wheelset (eqs 1-6, docs/model.md section 3).

Small-angle forms with sec(delta) ~ 1 and no roll degree of freedom (beta_dot = 0). Constant contact
angles delta_l = delta_r = delta0 (a simplification, docs/model.md section 3). omega is the total
spin speed, the paper's Omega + theta_dot. Creepages are positive in braking; a locked wheel has
creepage_x = 1.

The slip velocities (m/s, and rad/s for spin) are returned separately so that a caller can divide
by a regularised speed max(V, v_min) at standstill; they are exact otherwise.
"""

from __future__ import annotations

import math
from typing import NamedTuple


class SlipVelocities(NamedTuple):
    """Rigid slip velocities of the contacts; creepage = slip velocity / V."""

    x_left: float  # V(1 - a kappa) - a psi_dot - r_l omega_l (m/s)
    x_right: float  # V(1 + a kappa) + a psi_dot - r_r omega_r (m/s)
    y: float  # y_dot - V psi, both wheels (m/s)
    spin_left: float  # -omega_l sin(delta) + (psi_dot + V kappa) cos(delta) (rad/s)
    spin_right: float  # +omega_r sin(delta) + (psi_dot + V kappa) cos(delta) (rad/s)


def rolling_radii(r0: float, conicity: float, y: float) -> tuple[float, float]:
    """r_l = r0 + lambda y, r_r = r0 - lambda y (docs/model.md section 3)."""
    return r0 + conicity * y, r0 - conicity * y


def slip_velocities(
    V: float,
    kappa: float,
    y: float,
    y_dot: float,
    psi: float,
    psi_dot: float,
    omega_left: float,
    omega_right: float,
    r0: float,
    a: float,
    conicity: float,
    delta0: float,
) -> SlipVelocities:
    """Numerators of eqs (1)-(6), signed curvature (the paper's -V/R is +V kappa)."""
    r_l, r_r = rolling_radii(r0, conicity, y)
    yaw_abs = (psi_dot + V * kappa) * math.cos(delta0)  # eqs (3), (6): common yaw term
    spin_geo = math.sin(delta0)
    return SlipVelocities(
        x_left=V * (1.0 - a * kappa) - a * psi_dot - r_l * omega_left,  # eq (4)
        x_right=V * (1.0 + a * kappa) + a * psi_dot - r_r * omega_right,  # eq (1)
        y=y_dot - V * psi,  # eqs (2), (5) with sec(delta) ~ 1, beta_dot = 0
        spin_left=-omega_left * spin_geo + yaw_abs,  # eq (6)
        spin_right=omega_right * spin_geo + yaw_abs,  # eq (3)
    )


class Creepages(NamedTuple):
    """Creepages of one wheelset."""

    x_left: float  # (-)
    x_right: float  # (-)
    y: float  # (-)
    spin_left: float  # (1/m)
    spin_right: float  # (1/m)


def creepages(slip: SlipVelocities, speed_ref: float) -> Creepages:
    """Divide the slip velocities by the reference speed V (or max(V, v_min) near standstill)."""
    inv = 1.0 / speed_ref
    return Creepages(
        slip.x_left * inv,
        slip.x_right * inv,
        slip.y * inv,
        slip.spin_left * inv,
        slip.spin_right * inv,
    )


def pure_rolling_offset(r0: float, a: float, conicity: float, kappa: float) -> float:
    """Pure-rolling lateral shift without yaw, y = -a r0 kappa / lambda (20.1 mm, paper)."""
    return -a * r0 * kappa / conicity
