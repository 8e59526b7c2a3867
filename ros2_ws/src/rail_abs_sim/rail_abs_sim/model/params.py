"""Vehicle parameters: one frozen dataclass, validated on construction, with the presets.

Presets:
- ``paper``: Table 1 of Turabimana et al. (2020) read as in docs/model.md section 4 (f11 7.44e6 N
  longitudinal, f22 6.79e6 N lateral, f23 13.7e3 N m, f33 3120 N m^2). The table's 2.563e6 N has no
  consistent role; it is kept in ``f_table_unassigned`` for traceability and not used. Brake and
  actuator data are not in the paper: they are assumptions, see docs/model.md section 7.
- ``lrv``: a light-rail bogie, two axles of about 10 t, under its share of the body. Kalker's
  coefficients for its contact ellipse (hertz.py); the rest are stated assumptions (docs/model.md
  section 11).
- ``coach``: a UIC-Z1-type passenger coach, four axles on two bogies, Kalker's coefficients for
  its contact ellipse; sources and assumptions in docs/model.md section 11.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from functools import cached_property
from pathlib import Path
from typing import Any

from rail_abs_sim.model.errors import ParameterError, ScenarioError
from rail_abs_sim.model.hertz import ContactEllipse, contact_ellipse, kalker_coefficients
from rail_abs_sim.model.scenario_yaml import parse, read_text

SATURATION_LAWS = ("polach", "she", "linear")
VALVE_TYPES = ("pressure", "dump_hold")
VALVE_GROUPS = ("axle", "bogie")
INF = math.inf


@dataclass(frozen=True)
class VehicleParams:
    """Wheelset, suspension, contact, brake and vehicle data. SI units throughout."""

    name: str = "paper"  # preset name (-)
    n_axles: int = 1  # simulated wheelsets (-)
    solid_axle: bool = True  # True: one spin per axle; False: independently rotating wheels
    # structure (model/vehicle.py). n_bogies 0: free wheelsets, each carrying m_carried, the
    # vehicle pitching as one body over axle_spacing; >= 1: a car body on bogies
    axle_spacing: float = 1.8  # free wheelsets: distance between neighbouring axles (m)
    n_bogies: int = 0  # bogies under the body (-)
    axles_per_bogie: int = 2  # wheelsets per bogie (-)
    pivot_spacing: float = 0.0  # distance between the outermost bogie pivots (m)
    bogie_wheelbase: float = 0.0  # distance between a bogie's outermost axles (m)
    m_body: float = 0.0  # car body mass, payload included (kg)
    h_body: float = 0.0  # body centre of gravity over the rail (m)
    m_bogie: float = 0.0  # bogie frame mass, wheelsets excluded (kg)
    h_bogie: float = 0.0  # bogie frame centre of gravity over the rail (m)
    h_pivot: float = 0.0  # height over the rail of the body-bogie longitudinal link (m)
    # secondary suspension of each bogie frame to the body, which follows the track (vehicle.py,
    # eq (V8)); inf holds the frame on the track's tangent at its pivot
    secondary_k_y: float = INF  # lateral stiffness per bogie (N/m)
    secondary_k_psi: float = INF  # yaw stiffness per bogie (N m/rad)
    # masses and inertias
    m_wheelset: float = 1250.0  # wheelset mass m (kg), Table 1
    m_carried: float = 0.0  # free wheelsets: vehicle mass each carries besides its own (kg)
    I_x: float = 688.0  # roll inertia of the wheelset (kg m^2), Table 1
    I_z: float = 688.0  # yaw inertia of the wheelset (kg m^2), Table 1
    I_y: float = 100.0  # spin inertia of the wheelset, brake disc included (kg m^2), Table 1
    cg_height: float = 0.42  # free wheelsets: the carried mass's centre of gravity (m)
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
    # the contact ellipse (hertz.py): the spin moment's full-slip bound, eq (H6)
    wheel_profile_radius: float = INF  # the tread's transverse radius; inf: conical (m)
    rail_crown_radius: float = 0.3  # the rail head's transverse radius, 60E1 (UIC 60) (m)
    youngs_modulus: float = 2.1e11  # wheel and rail steel (Pa)
    poisson_ratio: float = 0.25  # steel; Kalker's tabulated value nearest its 0.28 (-)
    # flange contact (wheelset.py): off for the paper's wheelset, which has none
    flange_contact: bool = False  # a stiff, damped flange beyond the clearance (-)
    flange_clearance: float = 0.0075  # lateral play each side before flange contact (m)
    flange_angle: float = math.radians(70.0)  # flange contact angle gamma (rad)
    flange_stiffness: float = 1.46e7  # flange normal force per lateral penetration (N/m)
    flange_damping: float = 2.0e4  # (N s/m)
    flange_mu: float = 0.3  # friction at the flange contact (-)
    flange_radius_offset: float = 0.012  # the flange contact's radius less the tread's (m)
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
    # valves (brake.py): "pressure", the cylinder follows the commanded pressure (the paper's
    # unit), or "dump_hold", a WSP unit's inlet/exhaust pair set by the command's mode
    valve_type: str = "pressure"  # pressure | dump_hold
    valve_group: str = "axle"  # one valve per axle, or per bogie (bogie vehicles only)
    hold_leak: float = 0.0  # pressure lost per second while a dump/hold valve holds (Pa/s)
    cylinder_volume: float = 0.004  # brake cylinder volume per axle, for the air used (m^3)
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
        if not isinstance(self.flange_contact, bool):
            raise ParameterError("flange_contact", self.flange_contact, "true or false")
        if not isinstance(self.solid_axle, bool):
            raise ParameterError("solid_axle", self.solid_axle, "true or false")
        if self.saturation not in SATURATION_LAWS:
            raise ParameterError("saturation", self.saturation, f"one of {SATURATION_LAWS}")
        if self.valve_type not in VALVE_TYPES:
            raise ParameterError("valve_type", self.valve_type, f"one of {VALVE_TYPES}")
        if self.valve_group not in VALVE_GROUPS:
            raise ParameterError("valve_group", self.valve_group, f"one of {VALVE_GROUPS}")
        if self.valve_group == "bogie" and self.n_bogies == 0:
            raise ParameterError("valve_group", "bogie", "axle where n_bogies is 0 (no bogies)")
        self._check_structure()
        if self.tau_fill < self.tau_vent:
            raise ParameterError(
                "tau_fill", self.tau_fill, f">= tau_vent = {self.tau_vent} (filling slower)"
            )

    def _check_structure(self) -> None:
        """A body on bogies: the axles are the bogies', and the body and bogies carry the mass."""
        if self.n_bogies == 0:
            return
        axles = self.n_bogies * self.axles_per_bogie
        if self.n_axles != axles:
            msg = f"n_bogies x axles_per_bogie = {axles} with n_bogies >= 1"
            raise ParameterError("n_axles", self.n_axles, msg)
        if self.m_carried != 0.0:
            msg = "0 with n_bogies >= 1 (the body and the bogies are carried)"
            raise ParameterError("m_carried", self.m_carried, msg)
        needed = {
            "m_body": True,
            "pivot_spacing": self.n_bogies > 1,
            "bogie_wheelbase": self.axles_per_bogie > 1,
        }
        for name, required in needed.items():
            if required and getattr(self, name) <= 0.0:
                raise ParameterError(name, getattr(self, name), "> 0 for this structure")

    # derived quantities, computed once (the model reads them in every step)
    @cached_property
    def axle_mass(self) -> float:
        """Mass per axle, wheelset plus carried share (kg)."""
        if self.n_bogies == 0:
            return self.m_wheelset + self.m_carried
        return self.m_wheelset + (self.m_body / self.n_bogies + self.m_bogie) / self.axles_per_bogie

    @cached_property
    def roll_height(self) -> float:
        """Height of the centre of gravity of an axle's mass (its wheelset and carried share),
        at which the unbalanced lateral force acts in the wheel load split (m)."""
        if self.n_bogies == 0:
            return self.cg_height
        body = self.m_body / self.n_axles * self.h_body
        bogie = self.m_bogie / self.axles_per_bogie * self.h_bogie
        return (body + bogie + self.m_wheelset * self.r0) / self.axle_mass

    @cached_property
    def vehicle_mass(self) -> float:
        """Mass carried by all simulated wheelsets, M_v (kg)."""
        return self.n_axles * self.axle_mass

    @cached_property
    def axle_load(self) -> float:
        """Static axle load W on level track (N); the paper's 12262.5 N."""
        return self.axle_mass * self.g

    @cached_property
    def contact(self) -> ContactEllipse:
        """The tread's contact ellipse at the static wheel load on level track (hertz.py)."""
        return contact_ellipse(
            0.5 * self.axle_load, self.r0, self.wheel_profile_radius, self.rail_crown_radius,
            self.youngs_modulus, self.poisson_ratio,
        )  # fmt: skip

    @cached_property
    def brake_gain(self) -> float:
        """Brake torque per cylinder pressure, A mu_pad n R_d of eq (24) (N m/Pa)."""
        return self.pad_area * self.pad_mu * self.n_pad * self.friction_radius

    def replace(self, **changes: Any) -> VehicleParams:
        """A copy with some fields changed, validated again."""
        return dataclasses.replace(self, **changes)


_INTEGERS = ("n_axles", "n_pad", "n_bogies", "axles_per_bogie")

# allowed ranges, (minimum, maximum, inclusive-minimum)
_RANGES: dict[str, tuple[float, float, bool]] = {
    "n_axles": (1, 16, True),
    "axle_spacing": (0.0, 100.0, False),
    "n_bogies": (0, 4, True),
    "axles_per_bogie": (1, 4, True),
    "pivot_spacing": (0.0, 100.0, True),
    "bogie_wheelbase": (0.0, 10.0, True),
    "m_body": (0.0, 1e6, True),
    "h_body": (0.0, 10.0, True),
    "m_bogie": (0.0, 1e5, True),
    "h_bogie": (0.0, 10.0, True),
    "h_pivot": (0.0, 10.0, True),
    "secondary_k_y": (0.0, INF, True),
    "secondary_k_psi": (0.0, INF, True),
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
    "wheel_profile_radius": (0.0, INF, False),
    "rail_crown_radius": (0.0, INF, False),
    "youngs_modulus": (1e9, 1e13, True),
    "poisson_ratio": (0.0, 0.5, True),
    "flange_radius_offset": (0.0, 0.1, True),
    "flange_clearance": (0.0, 0.1, False),
    "flange_angle": (0.0, 1.5, False),
    "flange_stiffness": (0.0, 1e10, False),
    "flange_damping": (0.0, 1e8, True),
    "flange_mu": (0.0, 1.0, True),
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
    "hold_leak": (0.0, 1e6, True),
    "cylinder_volume": (0.0, 1.0, False),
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


def kalker_for(wheel_load: float, r0: float) -> dict[str, float]:
    """f11, f22, f23, f33 of Kalker's theory for a wheel of rolling radius r0 (m) under
    wheel_load (N) on the default rail, tread and steel (hertz.py, eq (H4))."""
    d = VehicleParams()
    ellipse = contact_ellipse(
        wheel_load, r0, d.wheel_profile_radius, d.rail_crown_radius, d.youngs_modulus,
        d.poisson_ratio,
    )  # fmt: skip
    values = kalker_coefficients(ellipse, d.youngs_modulus, d.poisson_ratio)
    return dict(zip(("f11", "f22", "f23", "f33"), values, strict=True))


_LRV_WHEEL_LOAD = (1200.0 + (15000.0 + 2600.0) / 2) * 9.81 / 2  # N per wheel (49.05 kN)
_LRV: dict[str, Any] = {
    "name": "lrv",
    "n_axles": 2,
    "n_bogies": 1,  # one bogie under the share of the body it carries (docs/model.md 11)
    "axles_per_bogie": 2,
    "bogie_wheelbase": 1.8,  # (m), assumption typical of LRV bogies
    "m_body": 15000.0,  # the body's share on this bogie (kg), assumption: 10 t per axle
    "h_body": 1.5,  # (m), assumption
    "m_bogie": 2600.0,  # frame, motors, brakes; wheelsets excluded (kg), assumption
    "h_bogie": 0.5,  # (m), assumption
    "h_pivot": 0.45,  # traction link height (m), assumption
    "secondary_k_y": 3.0e5,  # (N/m), assumption
    "secondary_k_psi": 5.0e5,  # (N m/rad), assumption
    "m_wheelset": 1200.0,  # (kg), assumption
    "I_x": 600.0,
    "I_z": 600.0,
    "I_y": 110.0,  # wheelset with two discs (kg m^2), assumption
    "r0": 0.33,  # 660 mm wheels (m), assumption
    "a": 0.7175,
    "conicity": 0.15,  # worn-profile equivalent conicity (-), assumption
    "delta0": 0.05,
    "k_y": 5.0e6,  # primary lateral stiffness (N/m), assumption
    "k_psi": 2.0e6,
    **kalker_for(_LRV_WHEEL_LOAD, 0.33),  # Kalker's coefficients for its contact ellipse
    "pad_area": 0.03,
    "pad_mu": 0.35,
    "n_pad": 4,  # two discs per axle, two pad faces each
    "friction_radius": 0.21,
    "p_max": 6.0e5,
    "flange_contact": True,
}

# A UIC-Z1-type coach: sources and assumptions in docs/model.md section 11
_COACH_WHEEL_LOAD = 42600.0 * 9.81 / 8  # N per wheel, tare (52.2 kN)
_COACH: dict[str, Any] = {
    "name": "coach",
    "n_axles": 4,
    "n_bogies": 2,
    "axles_per_bogie": 2,
    "pivot_spacing": 19.0,  # (m), it.wikipedia Carrozza UIC-Z1: "Interperno 19 000 mm"
    "bogie_wheelbase": 2.56,  # (m), ibid.: "Passo dei carrelli 2 560 mm"
    # masses: the tare 42.6 t (ibid.) split by assumption
    "m_wheelset": 1600.0,  # wheelset with four discs (kg), assumption
    "m_bogie": 3700.0,  # frame, suspension, calipers (kg), assumption: 6.9 t with wheelsets
    "m_body": 42600.0 - 2 * (3700.0 + 2 * 1600.0),  # 28.8 t (kg)
    "h_body": 1.75,  # (m), assumption (floor at 1.06 m, ibid.)
    "h_bogie": 0.60,  # (m), assumption
    "h_pivot": 0.55,  # traction link height (m), assumption
    "secondary_k_y": 3.0e5,  # lateral, per bogie (N/m), assumption
    "secondary_k_psi": 1.0e6,  # yaw, per bogie (N m/rad), assumption; yaw dampers not modelled
    "I_x": 900.0,  # (kg m^2), assumption
    "I_z": 900.0,  # (kg m^2), assumption
    "I_y": 180.0,  # wheelset with four discs (kg m^2), assumption
    "r0": 0.46,  # 920 mm new wheels (m), issue figure, not confirmed by a source
    "a": 0.75,  # contact points 1.5 m apart, standard gauge (m)
    "conicity": 0.10,  # (-), assumption
    "delta0": 0.05,
    "k_y": 5.0e6,  # primary lateral stiffness per wheelset (N/m), assumption
    "k_psi": 5.0e6,  # (N m/rad), assumption
    **kalker_for(_COACH_WHEEL_LOAD, 0.46),  # Kalker's coefficients for its contact ellipse
    # brakes: four axle-mounted discs, eight pad faces; pad_area is the cylinder area times the
    # caliper's lever ratio, sized for the emergency deceleration (docs/model.md 11)
    "n_pad": 8,
    "pad_mu": 0.35,  # organic pads (-), assumption
    "friction_radius": 0.247,  # 640 mm discs (m), assumption
    "pad_area": 0.0242,  # (m^2), sized for 1.2 m/s^2 at 3.8 bar: docs/model.md section 11
    "p_max": 5.0e5,  # (Pa)
    # a WSP unit's dump/hold valve pair per axle; timings as the paper's unit, assumptions
    "valve_type": "dump_hold",
    "valve_group": "axle",
    "hold_leak": 2000.0,  # 0.02 bar/s while holding (Pa/s), assumption
    "cylinder_volume": 0.004,  # four 1 L disc brake cylinders per axle (m^3), assumption
    "flange_contact": True,  # flange data: the defaults, docs/model.md section 11
}

PRESETS: Mapping[str, Mapping[str, Any]] = {"paper": {}, "lrv": _LRV, "coach": _COACH}


def preset(name: str, overrides: Mapping[str, Any] | None = None) -> VehicleParams:
    """The named preset with `overrides` applied; unknown names and fields raise ParameterError.
    The same preset and overrides give the same (frozen) parameters, built once: a sweep's
    checks build each case's scenario."""
    items = tuple((overrides or {}).items())
    try:  # keyed by each value's type too: 1, 1.0 and True are equal as keys
        return _preset(name, tuple((k, type(v), v) for k, v in items))
    except TypeError:  # an unhashable override value: built here, and refused by its check
        return _build_preset(name, items)


@functools.lru_cache(maxsize=256)
def _preset(name: str, typed: tuple[tuple[str, type, Any], ...]) -> VehicleParams:
    return _build_preset(name, tuple((k, v) for k, _, v in typed))


def _build_preset(name: str, items: tuple[tuple[str, Any], ...]) -> VehicleParams:
    if name not in PRESETS:
        raise ParameterError("preset", name, f"one of {sorted(PRESETS)}")
    values = dict(PRESETS[name])
    known = {spec.name for spec in fields(VehicleParams)}
    for key, value in items:
        if key not in known:
            raise ParameterError(key, value, f"a field of VehicleParams: {sorted(known)}")
        values[key] = value
    return VehicleParams(**values)


def load_params(path: str | Path) -> VehicleParams:
    """Parameters from a YAML file ``{preset: name, overrides: {...}}``."""
    try:
        data = parse(read_text(Path(path)), str(path)) or {}
    except ScenarioError as err:
        raise ParameterError("file", str(path), str(err)) from None
    if not isinstance(data, Mapping):
        raise ParameterError("file", str(path), "a YAML mapping with preset and overrides")
    return preset(str(data.get("preset", "paper")), data.get("overrides") or {})
