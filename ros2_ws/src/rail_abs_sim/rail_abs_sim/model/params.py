"""Vehicle parameters: one frozen dataclass, validated on construction, with the presets.

Presets:
- ``paper``: Table 1 of Turabimana et al. (2020) read as in model.md section 4 (f11 7.44e6 N
  longitudinal, f22 6.79e6 N lateral, f23 13.7e3 N m, f33 3120 N m^2). The table's 2.563e6 N has no
  consistent role; it is kept in ``f_table_unassigned`` for traceability and not used. Brake and
  actuator data are not in the paper: they are assumptions, see docs/model.md section 7.
- ``lrv``: a light-rail axle of about 10 t. Kalker coefficients scaled from the paper's by Hertz
  (contact area ab ~ N^(2/3): f11, f22 ~ N^(2/3), f23 ~ N, f33 ~ N^(4/3)); the rest are stated
  assumptions (docs/model.md section 10).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import yaml

from rail_abs_sim.model.errors import ParameterError

SATURATION_LAWS = ("polach", "she", "linear")
INF = math.inf


@dataclass(frozen=True)
class VehicleParams:
    """Wheelset, suspension, contact, brake and vehicle data. SI units throughout."""

    name: str = "paper"  # preset name (-)
    n_axles: int = 1  # simulated wheelsets (-)
    solid_axle: bool = True  # True: one spin per axle; False: independently rotating wheels
    axle_spacing: float = 1.8  # distance between neighbouring axles, load transfer (m)
    # masses and inertias
    m_wheelset: float = 1250.0  # wheelset mass m (kg), Table 1
    m_carried: float = 0.0  # vehicle mass carried by each wheelset besides its own (kg)
    I_x: float = 688.0  # roll inertia of the wheelset (kg m^2), Table 1
    I_z: float = 688.0  # yaw inertia of the wheelset (kg m^2), Table 1
    I_y: float = 100.0  # spin inertia of the wheelset, brake disc included (kg m^2), Table 1
    cg_height: float = 0.42  # height of the carried mass's centre of gravity over the rail (m)
    # geometry
    r0: float = 0.42  # nominal rolling radius (m), Table 1
    a: float = 0.7175  # half the distance between the contact points (m), Table 1
    conicity: float = 0.05  # equivalent conicity lambda (-), Table 1
    delta0: float = 0.0493  # contact angle, both wheels (rad), Table 1
    # suspension to a frame that follows the track centreline
    k_y: float = 2.3e5  # lateral stiffness (N/m), Table 1
    c_y: float = 0.0  # lateral damping (N s/m), Table 1
    k_psi: float = 2.5e6  # yaw stiffness (N m/rad), Table 1
    c_psi: float = 0.0  # yaw damping (N m s/rad), Table 1
    # Kalker coefficients, Garg & Dukkipati notation, per wheel
    f11: float = 7.44e6  # longitudinal (N)
    f22: float = 6.79e6  # lateral (N)
    f23: float = 13.7e3  # lateral/spin (N m)
    f33: float = 3120.0  # spin (N m^2)
    f_table_unassigned: float = 2.563e6  # Table 1's 2.563e6 N: no consistent role, unused (N)
    saturation: str = "polach"  # creep force law: polach | she | linear
    # brake, eq (24): T_b = p * A * mu_pad * n_pad * R_d per axle
    pad_area: float = 0.03  # brake piston area A (m^2), assumption
    pad_mu: float = 0.35  # pad-disc friction coefficient (-), assumption
    n_pad: int = 2  # acting pad faces per axle (-), the paper's "two pads"
    friction_radius: float = 0.25  # effective friction radius R_d of the disc (m), assumption
    # pneumatic actuator
    p_max: float = 5.0e5  # largest cylinder pressure (Pa)
    tau_fill: float = 0.30  # first-order lag while filling (s), assumption
    tau_vent: float = 0.10  # first-order lag while venting (s), assumption; <= tau_fill
    rate_fill: float = 1.0e6  # largest pressure rise rate (Pa/s), assumption
    rate_vent: float = 3.0e6  # largest pressure fall rate (Pa/s), assumption
    dead_time: float = 0.02  # valve dead time (s), assumption
    # running resistance F_res = A + B V + C V^2 of the whole simulated vehicle
    davis_a: float = 0.0  # (N)
    davis_b: float = 0.0  # (N s/m)
    davis_c: float = 0.0  # (N s^2/m^2)
    g: float = 9.81  # gravitational acceleration (m/s^2), Table 1

    def __post_init__(self) -> None:
        for spec in fields(self):
            value = getattr(self, spec.name)
            if spec.name in _INTEGERS and (isinstance(value, bool) or not isinstance(value, int)):
                low, high, _ = _RANGES[spec.name]
                raise ParameterError(spec.name, value, f"an integer in [{low}, {high}]")
            if spec.name in _RANGES:
                _check_range(spec.name, value, *_RANGES[spec.name])
        if self.saturation not in SATURATION_LAWS:
            raise ParameterError("saturation", self.saturation, f"one of {SATURATION_LAWS}")
        if self.tau_fill < self.tau_vent:
            raise ParameterError(
                "tau_fill", self.tau_fill, f">= tau_vent = {self.tau_vent} (filling slower)"
            )

    # derived quantities
    @property
    def axle_mass(self) -> float:
        """Mass per axle, wheelset plus carried share (kg)."""
        return self.m_wheelset + self.m_carried

    @property
    def vehicle_mass(self) -> float:
        """Mass carried by all simulated wheelsets, M_v (kg)."""
        return self.n_axles * self.axle_mass

    @property
    def axle_load(self) -> float:
        """Static axle load W on level track (N); the paper's 12262.5 N."""
        return self.axle_mass * self.g

    @property
    def brake_gain(self) -> float:
        """Brake torque per cylinder pressure, A mu_pad n R_d of eq (24) (N m/Pa)."""
        return self.pad_area * self.pad_mu * self.n_pad * self.friction_radius

    def replace(self, **changes: Any) -> VehicleParams:
        """A copy with some fields changed, validated again."""
        return dataclasses.replace(self, **changes)


_INTEGERS = ("n_axles", "n_pad")

# allowed ranges, (minimum, maximum, inclusive-minimum)
_RANGES: dict[str, tuple[float, float, bool]] = {
    "n_axles": (1, 16, True),
    "axle_spacing": (0.0, 100.0, False),
    "m_wheelset": (0.0, 1e5, False),
    "m_carried": (0.0, 1e6, True),
    "I_x": (0.0, 1e5, False),
    "I_z": (0.0, 1e5, False),
    "I_y": (0.0, 1e5, False),
    "cg_height": (0.0, 10.0, True),
    "r0": (0.0, 2.0, False),
    "a": (0.0, 2.0, False),
    "conicity": (0.0, 0.5, True),
    "delta0": (0.0, 0.7, True),
    "k_y": (0.0, 1e9, True),
    "c_y": (0.0, 1e9, True),
    "k_psi": (0.0, 1e10, True),
    "c_psi": (0.0, 1e10, True),
    "f11": (0.0, 1e10, False),
    "f22": (0.0, 1e10, False),
    "f23": (0.0, 1e8, True),
    "f33": (0.0, 1e8, True),
    "f_table_unassigned": (0.0, 1e10, True),
    "pad_area": (0.0, 1.0, True),
    "pad_mu": (0.0, 1.0, True),
    "n_pad": (0, 16, True),
    "friction_radius": (0.0, 2.0, True),
    "p_max": (0.0, 2e7, False),
    "tau_fill": (0.0, 10.0, False),
    "tau_vent": (0.0, 10.0, False),
    "rate_fill": (0.0, INF, False),
    "rate_vent": (0.0, INF, False),
    "dead_time": (0.0, 5.0, True),
    "davis_a": (0.0, 1e6, True),
    "davis_b": (0.0, 1e6, True),
    "davis_c": (0.0, 1e4, True),
    "g": (0.0, 100.0, False),
}


def _check_range(name: str, value: object, low: float, high: float, closed_low: bool) -> None:
    low_text = f"[{low}" if closed_low else f"({low}"
    allowed = f"a finite number in {low_text}, {high}]"
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ParameterError(name, value, allowed)
    number = float(value)
    if math.isnan(number) or (math.isinf(number) and high != INF):
        raise ParameterError(name, value, allowed)
    below = number < low if closed_low else number <= low
    if below or number > high:
        raise ParameterError(name, value, allowed)


_LRV: dict[str, Any] = {
    "name": "lrv",
    "n_axles": 2,  # one bogie
    "axle_spacing": 1.8,  # bogie wheelbase (m), assumption typical of LRV bogies
    "m_wheelset": 1200.0,  # (kg), assumption
    "m_carried": 8800.0,  # body and bogie share (kg): about 10 t per axle
    "I_x": 600.0,
    "I_z": 600.0,
    "I_y": 110.0,  # wheelset with two discs (kg m^2), assumption
    "cg_height": 1.2,  # (m), assumption
    "r0": 0.33,  # 660 mm wheels (m), assumption
    "a": 0.7175,
    "conicity": 0.15,  # worn-profile equivalent conicity (-), assumption
    "delta0": 0.05,
    "k_y": 5.0e6,  # primary lateral stiffness (N/m), assumption
    "k_psi": 2.0e6,
    # Hertz scaling from the paper's 6131 N to 49050 N per wheel (ratio 8)
    "f11": 7.44e6 * 4.0,
    "f22": 6.79e6 * 4.0,
    "f23": 13.7e3 * 8.0,
    "f33": 3120.0 * 16.0,
    "pad_area": 0.03,
    "pad_mu": 0.35,
    "n_pad": 4,  # two discs per axle, two pad faces each
    "friction_radius": 0.21,
    "p_max": 6.0e5,
}

PRESETS: Mapping[str, Mapping[str, Any]] = {"paper": {}, "lrv": _LRV}


def preset(name: str, overrides: Mapping[str, Any] | None = None) -> VehicleParams:
    """The named preset with `overrides` applied; unknown names and fields raise ParameterError."""
    if name not in PRESETS:
        raise ParameterError("preset", name, f"one of {sorted(PRESETS)}")
    values = dict(PRESETS[name])
    known = {spec.name for spec in fields(VehicleParams)}
    for key, value in (overrides or {}).items():
        if key not in known:
            raise ParameterError(key, value, f"a field of VehicleParams: {sorted(known)}")
        values[key] = value
    return VehicleParams(**values)


def load_params(path: str | Path) -> VehicleParams:
    """Parameters from a YAML file ``{preset: name, overrides: {...}}``."""
    with Path(path).open(encoding="utf-8") as stream:
        data = yaml.safe_load(stream) or {}
    if not isinstance(data, Mapping):
        raise ParameterError("file", str(path), "a YAML mapping with preset and overrides")
    return preset(str(data.get("preset", "paper")), data.get("overrides") or {})
