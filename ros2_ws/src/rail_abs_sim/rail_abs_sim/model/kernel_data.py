"""The kernel's arrays (model/kernel/) from the model's objects: the vehicle's parameters, the
track, the adhesion map and the contaminated rail."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import NamedTuple, TypeVar

import numpy as np

from rail_abs_sim.model import kernel
from rail_abs_sim.model.adhesion import AdhesionCondition, AdhesionMap
from rail_abs_sim.model.contamination import Contamination
from rail_abs_sim.model.params import VehicleParams
from rail_abs_sim.model.track import Track
from rail_abs_sim.model.vehicle import (
    axle_positions,
    load_transfer_matrix,
    pivot_positions,
    spread,
)


def parameters(p: VehicleParams, contamination: Contamination | None = None) -> np.ndarray:
    """P: the parameters and constants of kernel.P_NAMES (P_BASE is set by conditions)."""
    cos_d = math.cos(p.delta0)
    k = p.axles_per_bogie
    offsets = spread(k, p.bogie_wheelbase)
    cleaning = contamination.params if contamination is not None else None
    values = {
        "r0": p.r0, "a": p.a, "conicity": p.conicity, "cos_d": cos_d,
        "sin_d": math.sin(p.delta0), "f11": p.f11, "f22": p.f22, "f23": p.f23, "f33": p.f33,
        "law": kernel.LAWS.index(p.saturation), "axle_load": p.axle_load,
        "axle_mass": p.axle_mass, "roll_height": p.roll_height, "g": p.g, "I_y": p.I_y,
        "k_y": p.k_y, "c_y": p.c_y, "flange": float(p.flange_contact),
        "clearance": p.flange_clearance, "sin_g": math.sin(p.flange_angle),
        "cos_g": math.cos(p.flange_angle), "k_f": p.flange_stiffness, "c_f": p.flange_damping,
        "mu_f": p.flange_mu, "dr_f": p.flange_radius_offset, "h_body": p.h_body,
        "spin_arm": p.contact.spin_arm, "wheel_load": 0.5 * p.axle_load,
        "m_wheelset": p.m_wheelset, "I_z": p.I_z, "k_psi": p.k_psi, "c_psi": p.c_psi,
        "vehicle_mass": p.vehicle_mass, "davis_a": p.davis_a, "davis_b": p.davis_b,
        "davis_c": p.davis_c, "brake_gain": p.brake_gain, "solid_axle": float(p.solid_axle),
        "tau_fill": p.tau_fill, "tau_vent": p.tau_vent, "rate_fill": p.rate_fill,
        "rate_vent": p.rate_vent, "p_max": p.p_max, "hold_leak": p.hold_leak,
        "n_axles": p.n_axles, "n_bogies": p.n_bogies, "axles_per_bogie": k,
        "lateral_k": k * p.k_y + p.secondary_k_y,
        "yaw_k": k * p.k_psi + p.k_y * sum(x * x for x in offsets) + p.secondary_k_psi,
        # Kalker slopes of the lateral force per lateral velocity and of the yaw moment per
        # yaw rate, times V: f22 cos(delta) and f11 a^2 + f33 cos^2(delta) (per wheel)
        "lat_slope": p.f22 * cos_d, "yaw_slope": p.f11 * p.a**2 + p.f33 * cos_d * cos_d,
        "cell": cleaning.cell if cleaning else 1.0,
        "energy_scale": cleaning.energy_scale if cleaning else 1.0,
        "contact_width": cleaning.contact_width if cleaning else 1.0, "base": 0.0,
    }  # fmt: skip
    assert tuple(values) == kernel.P_NAMES
    P = np.array([float(v) for v in values.values()])
    return P


K = TypeVar("K")
V = TypeVar("V")
_PARAMETERS: dict[int, tuple[VehicleParams, np.ndarray]] = {}
_GEOMETRY: dict[int, tuple[VehicleParams, np.ndarray]] = {}


def kernel_parameters(p: VehicleParams) -> np.ndarray:
    """The kernel's P of a parameter set (parameters), computed once per set."""
    return once(_PARAMETERS, p, parameters)


def kernel_geometry(p: VehicleParams) -> np.ndarray:
    """The kernel's GEO of a parameter set (geometry), computed once per set."""
    return once(_GEOMETRY, p, geometry)


def once(cache: dict[int, tuple[K, V]], key: K, build: Callable[[K], V]) -> V:
    """build(key), kept in cache by the identity of key (at most 64 keys)."""
    cached = cache.get(id(key))
    if cached is not None and cached[0] is key:
        return cached[1]
    value = build(key)
    if len(cache) > 64:
        cache.clear()
    cache[id(key)] = (key, value)
    return value


def geometry(p: VehicleParams) -> np.ndarray:
    """GEO: the axles' and pivots' positions, the offsets in a bogie and the transfer matrix."""
    n = p.n_axles
    width = max(n, p.n_bogies, p.axles_per_bogie, 1)
    GEO = np.zeros((kernel.G_TRANSFER + n, width))
    GEO[kernel.G_AXLES, :n] = axle_positions(p)
    GEO[kernel.G_PIVOTS, : p.n_bogies] = pivot_positions(p)
    GEO[kernel.G_OFFSETS, : p.axles_per_bogie] = spread(p.axles_per_bogie, p.bogie_wheelbase)
    for i, row in enumerate(load_transfer_matrix(p)):
        GEO[kernel.G_TRANSFER + i, :n] = row
    return GEO


def condition_row(c: AdhesionCondition) -> tuple[float, float, float, float, float]:
    """A COND row (kernel.C_*)."""
    return c.mu0, c.kA, c.kS, c.A, c.B


def conditions(
    adhesion: AdhesionMap, contamination: Contamination | None, P: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(COND, ALONG, IN_TIME, ZONES): the map's conditions, then the zones' levels; sets P's
    base condition."""
    table = [adhesion.base]
    index = {}

    def row(c: AdhesionCondition) -> int:
        if id(c) not in index:
            index[id(c)] = len(table)
            table.append(c)
        return index[id(c)]

    index[id(adhesion.base)] = 0
    patches = [
        np.array(
            [(p.start, p.end, row(adhesion.conditions[p.condition])) for p in patches]
        ).reshape(-1, 3)
        for patches in (adhesion.along_track, adhesion.in_time)
    ]
    zones = np.zeros((0, 8))
    if contamination is not None:
        zones = contamination.ZONES.copy()
        for z, level in enumerate(contamination.levels):
            zones[z, kernel.Z_LEVEL] = row(level)
    P[kernel.P_BASE] = 0.0
    COND = np.array([condition_row(c) for c in table], dtype=float)
    return COND, patches[0], patches[1], zones


class ModelArrays(NamedTuple):
    """Every array a kernel entry takes, in its order (kernel/layout.py): pass as *arrays."""

    P: np.ndarray
    TRACK: np.ndarray
    COND: np.ndarray
    ALONG: np.ndarray
    IN_TIME: np.ndarray
    ZONES: np.ndarray
    ENERGY: np.ndarray
    MU0: np.ndarray
    OWN: np.ndarray
    GEO: np.ndarray
    X: np.ndarray
    S: np.ndarray
    F: np.ndarray


def model_arrays(
    p: VehicleParams, track: Track, adhesion: AdhesionMap, contamination: Contamination | None
) -> ModelArrays:
    """The kernel's arrays of a vehicle on its track, adhesion map and contaminated rail (whose
    cells they share), the state zero."""
    n = p.n_axles
    P = parameters(p, contamination)
    COND, ALONG, IN_TIME, ZONES = conditions(adhesion, contamination, P)
    if contamination is not None:
        cells = (contamination.ENERGY, contamination.MU0, contamination.OWN)
    else:
        cells = (np.zeros(0), np.zeros(0), np.full((2 * n, 3), -1.0))
    X = np.zeros((n, len(kernel.X_NAMES)))
    X[:, kernel.A_CAP] = math.inf
    X[:, kernel.A_THROUGH] = -1.0  # no zone slid through (the oracle's eq (O3))
    arrays = ModelArrays(
        P, track.TRACK, COND, ALONG, IN_TIME, ZONES, *cells, geometry(p), X,
        np.zeros(len(kernel.S_NAMES)), np.zeros((n, kernel.N_FORCES)),
    )  # fmt: skip
    return arrays
