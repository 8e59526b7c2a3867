"""The stepper Plant: advances the model's equations one control period at a time, in the
compiled kernel (model/kernel/), and gives its outputs (outputs.py).

Numerics (docs/model.md section 10): the kernel advances with a semi-implicit (linearised
implicit Euler) scheme per sub-step h <= max_substep. The spin and speed equations are solved
together, implicitly in the creep forces through the secant creep stiffness q f11 / V (an
arrow-shaped linear system, solved by elimination); the lateral and yaw velocities are implicit in
their creep damping; positions follow with the new velocities; the pressure lag is integrated
exactly. This stays stable as V -> 0 (the stiffness grows like 1/V). Speeds in denominators use
max(V, V_MIN). When V would cross zero inside a sub-step the vehicle stops there (linear
interpolation of the crossing) and all wheels stop with it: the stop is clean and final.

The state lives in the kernel's arrays: X (per axle, kernel.A_*), S (the vehicle, kernel.S_*),
F (each wheelset's contact quantities, kernel.F_*) and the contaminated rail's cells; Plant
holds them, feeds the valves' targets in, and reads the outputs out.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from rail_abs_sim.model import kernel, kernel_data
from rail_abs_sim.model.brake import (
    MODE_APPLY,
    DeadTime,
    free_air,
    valve_groups,
    valve_targets,
)
from rail_abs_sim.model.dynamics import I_PSID, I_WL, I_WR, I_YD, N_STATE, ModelContext, rhs
from rail_abs_sim.model.equilibrium import steady_curving
from rail_abs_sim.model.errors import InputError, IntegrationError, StateError
from rail_abs_sim.model.frames import axle_bends, suspension_references
from rail_abs_sim.model.lateral import small_creep_factor, steady_state
from rail_abs_sim.model.oracle import OracleParams, strategy_array
from rail_abs_sim.model.outputs import BrakeSample, PlantOutput, TruthSample
from rail_abs_sim.model.params import VALVE_TYPES, VehicleParams
from rail_abs_sim.model.scenario import Scenario
from rail_abs_sim.model.sensors import AxleSpeedSample, SensorModel
from rail_abs_sim.model.vehicle import axle_positions
from rail_abs_sim.model.wheelset import WheelsetForces, nadal_limit

__all__ = ["AxleValues", "Plant"]

Axles = tuple[float, ...]
# Plant.axle_values(): V, V_dot, then per axle omega, creepage_x, creepage_y, slip_resultant and
# the cylinder pressure
AxleValues = tuple[float, float, Axles, Axles, Axles, Axles, Axles]


def _column(index: int) -> property:
    """A per-axle column of the kernel's X as a property (a view: item assignment writes X)."""

    def get(self: Plant) -> np.ndarray:
        return self.X[:, index]

    return property(get)


def _scalar(index: int) -> property:
    """A vehicle quantity of the kernel's S as a float property."""

    def get(self: Plant) -> float:
        return float(self.S[index])

    def put(self: Plant, value: float) -> None:
        self.S[index] = value

    return property(get, put)


# ------------------------------------------------------------------------------ the stepper


class Plant:
    """Steps the model one control period at a time (lock-step with a controller).

    Plant(params, scenario) or Plant.from_scenario(scenario). `params` overrides the scenario's
    vehicle parameters (e.g. for sweeps). step(valve_command) takes one supervised pressure command
    per axle (Pa), advances exactly scenario.dt and returns the outputs at t_{k+1}.

    Lookahead: where the valve's dead time is one period or more (the default 20 ms at a period
    of 20 ms or less), the period after t_k does not depend on the command given at t_k.
    advance_ahead() then integrates it before that command comes, and advance(command) only
    queues the command; a lock-step graph computes while the command is in flight.
    """

    t = _scalar(kernel.S_T)
    s = _scalar(kernel.S_S)
    V = _scalar(kernel.S_V)
    V_dot = _scalar(kernel.S_V_DOT)
    stop_time = _scalar(kernel.S_STOP_TIME)  # when the vehicle came to rest (s)
    stop_fraction = _scalar(kernel.S_STOP_FRACTION)  # where in its sub-step it came to rest (-)
    y, yd = _column(kernel.A_Y), _column(kernel.A_YD)
    psi, psid = _column(kernel.A_PSI), _column(kernel.A_PSID)
    omega_l, omega_r = _column(kernel.A_WL), _column(kernel.A_WR)
    pressure = _column(kernel.A_P)
    vented = _column(kernel.A_VENTED)  # pressure each cylinder has exhausted so far (Pa)
    angle = _column(kernel.A_ANGLE)  # each axle's angle turned since the start (rad)

    def __init__(
        self,
        params: VehicleParams,
        scenario: Scenario,
        *,
        max_substep: float | None = None,
        peak_hold: OracleParams | None = None,
    ) -> None:
        self.params = params
        # the oracle's brake (its caps, kernel.oracle_caps and kernel.cylinders; model/oracle.py);
        # None: the cylinders as commanded. _strategy: the kernel's ORACLE array of it
        self.peak_hold = peak_hold
        self._strategy = None if peak_hold is None else strategy_array(peak_hold)
        self.scenario = scenario
        self.dt = scenario.dt
        h_max = scenario.max_substep if max_substep is None else max_substep
        self.n_sub = max(1, math.ceil(self.dt / h_max - 1e-9))
        self.h = self.dt / self.n_sub
        n = self.n_axles = params.n_axles
        self.track = scenario.track()
        self.adhesion = scenario.adhesion()
        self.contamination = scenario.contamination_state()
        self.context = ModelContext(params, self.track, self.adhesion, self.contamination)
        self._positions = axle_positions(params)
        self._init_arrays()
        flange = params.flange_contact
        self._nadal = nadal_limit(params.flange_angle, params.flange_mu) if flange else 0.0
        self.k = 0
        self.s = scenario.s0
        self.V = scenario.v0
        self.stopped = scenario.v0 == 0.0
        self.stop_time = 0.0 if self.stopped else math.nan
        self.command = [0.0] * n
        self.modes = [MODE_APPLY] * n  # valve mode per axle of the latest command (-)
        self._valves = valve_groups(params)
        self._valve_type = VALVE_TYPES.index(params.valve_type)  # BrakeStatus.VALVE_*
        k = params.axles_per_bogie
        self._bogie = tuple(i // k if params.n_bogies else 0 for i in range(n))
        omega0 = [self.V / params.r0 * ratio for ratio in self._init_lateral()]
        self.omega_l[:] = omega0
        self.omega_r[:] = omega0
        self._dead = DeadTime(params.dead_time, self.dt, (0.0,) * n)
        self._sensors = SensorModel(scenario.sensors, n, self.dt, self.axle_omega())
        self._wheels = self._sensors.wheels  # toothed wheels, which need the axles' angles
        self._ahead = False  # the coming period is integrated, its valve command still owed
        self._truth: TruthSample | None = None  # truth() of the present step, once built
        self._forces: list[WheelsetForces] | None = None  # forces of the present step
        # each wheel's (mu0, peak coefficient, its creepage) at the present t_k, once found
        # (_find_peaks): the truth's available adhesion and the oracle's caps share it
        self._peaks = np.zeros((n, 2, 3))
        self._peaks_found = False
        self._row = np.zeros(kernel.truth_width(n))  # truth()'s row (truth_into)
        self._values = np.zeros(2 + 5 * n)  # axle_values()'s
        self._evaluate()
        self._sample: AxleSpeedSample | None = self._take_sample()

    def _init_arrays(self) -> None:
        """The kernel's arrays for this vehicle, track, adhesion and contaminated rail."""
        arrays = kernel_data.model_arrays(
            self.params, self.track, self.adhesion, self.contamination
        )
        self._arrays = arrays
        self.X, self.S, self.F = arrays.X, arrays.S, arrays.F
        self._turns = np.zeros((self.n_sub, 2 + self.n_axles))

    @classmethod
    def from_scenario(cls, scenario: Scenario, max_substep: float | None = None) -> Plant:
        """A plant with the scenario's own vehicle parameters."""
        return cls(scenario.params, scenario, max_substep=max_substep)

    # -------------------------------------------------------------- state access

    @property
    def stopped(self) -> bool:
        return bool(self.S[kernel.S_STOPPED])

    @stopped.setter
    def stopped(self, value: bool) -> None:
        self.S[kernel.S_STOPPED] = float(value)

    def _init_lateral(self) -> list[float]:
        """Start on the steady curving state where the scenario asks (initial.lateral: steady):
        that of the force-based model integrated here, from the linear one as the first guess
        (equilibrium.py). Returns each wheelset's spin ratio omega r0 / V there (1 otherwise)."""
        n = self.n_axles
        if self.scenario.initial_lateral != "steady" or self.V <= 0.0:
            return [1.0] * n
        p, s = self.params, self.s
        geoms = [self.track.at(s + x) for x in self._positions]
        pivots = [self.track.at(s + x)[0] for x in self._arrays.GEO[kernel.G_PIVOTS, : p.n_bogies]]
        bends = axle_bends(p, [g[0] for g in geoms], pivots)
        refs = suspension_references(p, bends, [0.0] * n, [0.0] * n)
        start = []
        for x, geom, (y_ref, psi_ref) in zip(self._positions, geoms, refs, strict=True):
            kappa, cant = geom[0], geom[1]
            cond = self.adhesion.at(s + x, 0.0)
            q0 = small_creep_factor(p, cond.kA, cond.kS)
            y0, psi0 = steady_state(p, self.V, kappa, cant, q0, y_ref, psi_ref)
            start.append((float(y0), float(psi0)))
        states = steady_curving(self._coasting_accelerations, start)
        self.y[:] = [y for y, _, _ in states]
        self.psi[:] = [psi for _, psi, _ in states]
        return [spin for _, _, spin in states]

    def _coasting_accelerations(self, z: np.ndarray) -> np.ndarray:
        """(y_dd, psi_dd, omega_dot) per wheelset at the start, unbraked, at rest laterally, at
        z's (y, psi, spin ratio - 1) per wheelset (rhs)."""
        x = [self.s, self.V]
        scale = self.V / self.params.r0
        for i in range(self.n_axles):
            y, psi, spin = z[3 * i : 3 * i + 3].tolist()
            omega = (1.0 + spin) * scale
            x += [y, 0.0, psi, 0.0, omega, omega, 0.0]
        dx = rhs(0.0, np.array(x), np.zeros(self.n_axles), self.context)
        out = []
        for i in range(self.n_axles):
            base = 2 + N_STATE * i
            out += [dx[base + I_YD], dx[base + I_PSID], 0.5 * (dx[base + I_WL] + dx[base + I_WR])]
        return np.array(out)

    def state_vector(self) -> np.ndarray:
        """The state as rhs's x."""
        x = [self.s, self.V]
        cols = (kernel.A_Y, kernel.A_YD, kernel.A_PSI, kernel.A_PSID, kernel.A_WL, kernel.A_WR,
                kernel.A_P)  # fmt: skip
        for i in range(self.n_axles):
            x += [float(self.X[i, c]) for c in cols]
        return np.array(x)

    def axle_omega(self) -> list[float]:
        """Mean spin of each axle's wheels (rad/s)."""
        left, right = self.X[:, kernel.A_WL].tolist(), self.X[:, kernel.A_WR].tolist()
        return [0.5 * (a + b) for a, b in zip(left, right, strict=True)]

    def axle_values(self) -> AxleValues:
        """What a controller's input reads of the present state: the speed (m/s) and the
        acceleration (m/s^2), then per axle the mean spin of its wheels (rad/s), the larger
        wheel's longitudinal creepage, the lateral creepage, the larger wheel's resultant (-;
        0 at rest) and the cylinder pressure (Pa)."""
        kernel.axle_values(self.X, self.S, self.F, self._values)
        v, n = self._values.tolist(), self.n_axles
        return (v[0], v[1], tuple(v[2 : 2 + n]), tuple(v[2 + n : 2 + 2 * n]),
                tuple(v[2 + 2 * n : 2 + 3 * n]), tuple(v[2 + 3 * n : 2 + 4 * n]),
                tuple(v[2 + 4 * n :]))  # fmt: skip

    def _take_sample(self) -> AxleSpeedSample:
        specific_force = self.V_dot + self.params.g * float(self.S[kernel.S_SIN_THETA])
        omega = self.axle_omega()
        return self._sensors.sample(omega, self.V, specific_force, self.t, self.s, self.k)

    # -------------------------------------------------------------- evaluation

    def _evaluate(self) -> None:
        """Forces at the present state (kernel.evaluate): each axle meets the track and the
        adhesion at its own position s + x_i."""
        kernel.evaluate(*self._arrays)
        self._forces = None

    @property
    def forces(self) -> list[WheelsetForces]:
        """Contact-model quantities per wheelset at the present state."""
        if self._forces is None:
            self._forces = [WheelsetForces(row) for row in self.F]
        return self._forces

    # -------------------------------------------------------------- stepping

    def step(
        self,
        valve_command: Sequence[float] | np.ndarray,
        modes: Sequence[int] | None = None,
        demand: float | None = None,
    ) -> PlantOutput:
        """Advance one control period with the supervised command per axle: pressure (Pa) and
        valve mode (BrakeCommand.MODE_*, default apply), under the driver's demand (Pa; default
        the scenario's). Which of them acts depends on the valve type (brake.py)."""
        self.advance(valve_command, modes, demand)
        return self.observe()

    def advance(
        self,
        valve_command: Sequence[float] | np.ndarray,
        modes: Sequence[int] | None = None,
        demand: float | None = None,
    ) -> None:
        """step() without building the output record (the in-process runner's hot path).
        After advance_ahead() it only queues the command: its period is integrated already."""
        command = self._check_command(valve_command)
        self.command = list(command)
        targets = command
        self.modes = self._check_modes(modes)
        if self._valves is not None:
            if demand is None:
                demand = self.scenario.demand_at(self.t, self.s)[2]
            p = self.params
            targets = valve_targets(command, tuple(self.modes), demand, self._valves, p.valve_type)
        delayed = self._dead.push(targets)
        if self._ahead:
            self._ahead = False
            return
        self._integrate(delayed)

    @property
    def lookahead(self) -> bool:
        """True when the valve's dead time is at least one period: the command given at t_k
        reaches the cylinder after t_{k+1}, so advance_ahead() can integrate to t_{k+1} first."""
        return self._dead.steps >= 1

    def advance_ahead(self) -> None:
        """Integrate the coming period before its valve command comes (lookahead only).

        The cylinder follows the command of dead-time periods before, which is queued already,
        so the state is bit for bit the one advance() gives. advance(command) must follow before
        observe() (the brake status reports that command); truth() needs none."""
        if not self.lookahead:
            msg = (
                f"advance_ahead: the dead time {self.params.dead_time} s is under one period "
                f"({self.dt} s), so this period's command reaches the cylinder within it"
            )
            raise StateError(msg)
        if self._ahead:
            raise StateError("advance_ahead called twice: give the period's command by advance()")
        self._integrate(self._dead.next_out())
        self._ahead = True

    def _integrate(self, cylinder_command: tuple[float, ...]) -> None:
        """One control period of sub-steps with the command reaching the cylinder (Pa)."""
        self.X[:, kernel.A_TARGET] = cylinder_command
        oracle = self._strategy is not None
        if self._strategy is not None:
            if self._strategy[kernel.O_ACT]:
                self._find_peaks()
            a = self._arrays
            kernel.oracle_caps(a.P, a.COND, a.ZONES, a.ENERGY, a.MU0, a.OWN, a.GEO, a.X, a.S, a.F,
                               self._strategy, self._peaks)  # fmt: skip
        wheels = self._wheels
        before = self.X[:, kernel.A_ANGLE].tolist() if wheels is not None else []
        status = kernel.advance(*self._arrays, self.h, self.n_sub, oracle, self._turns)
        if status != kernel.STATUS_OK:
            raise IntegrationError(f"non-finite state at t = {self.t}: V = {self.V}, s = {self.s}")
        if wheels is not None:
            wheels.turn(self._turns.tolist(), before)  # their edges over the sub-steps
        self._forces = None
        self.k += 1
        self.t = self.k * self.dt
        self._truth = None
        self._peaks_found = False
        self._sample = None if self._sensors.ideal else self._take_sample()

    def _check_command(self, valve_command: object) -> tuple[float, ...]:
        try:
            values = [float(v) for v in valve_command]  # type: ignore[attr-defined]
        except (TypeError, ValueError) as err:
            raise InputError(f"valve command {valve_command!r}: not a sequence of numbers") from err
        if len(values) != self.n_axles:
            raise InputError(
                f"valve command has {len(values)} entries; the plant has {self.n_axles} axle(s)"
            )
        p_max = self.params.p_max
        for i, value in enumerate(values):
            if not math.isfinite(value):
                raise InputError(f"valve command[{i}] = {value!r}: NaN and inf are refused")
            if value < 0.0:
                values[i] = 0.0
            elif value > p_max:
                values[i] = p_max
        return tuple(values)

    def _check_modes(self, modes: Sequence[int] | None) -> list[int]:
        if modes is None:
            return [MODE_APPLY] * self.n_axles
        values = [int(m) for m in modes]
        if len(values) != self.n_axles or any(m not in (0, 1, 2) for m in values):
            msg = f"valve modes {list(modes)!r}: one of 0 (apply), 1 (hold), 2 (vent) per axle"
            raise InputError(msg)
        return values

    # -------------------------------------------------------------- outputs

    def observe(self) -> PlantOutput:
        """Outputs at the present t_k."""
        if self._ahead:
            msg = "observe: the period was integrated ahead; give its command by advance() first"
            raise StateError(msg)
        return PlantOutput(self.t, self.k, self.stopped, self.truth(), self.brake_sample(),
                           self.sensor_sample)  # fmt: skip

    def brake_sample(self) -> BrakeSample:
        """The brake's state at the present t_k."""
        p = self.params
        _, _, demand_pressure = self.scenario.demand_at(self.t, self.s)
        pressure = self.pressure.tolist()
        gain = p.brake_gain
        return BrakeSample(
            demand_pressure=demand_pressure,
            pressure=tuple(pressure),
            pressure_command=tuple(self.command),
            torque=tuple([pc * gain for pc in pressure]),
            valve_mode=tuple(self.modes),
            air_used=tuple([free_air(drop, p) * 1000.0 for drop in self.vented.tolist()]),
            valve_type=self._valve_type,
        )

    def truth(self) -> TruthSample:
        """Ground truth at the present t_k, built once per step. It does not depend on the
        valve command, so it is ready after advance_ahead()."""
        if self._truth is None:
            self._truth = self._build_truth()
        return self._truth

    def _build_truth(self) -> TruthSample:
        self.truth_into(self._row)
        return TruthSample.from_row(
            self.k, self._row.tolist(), self.n_axles, self._nadal, self._bogie, self.sensor_faults
        )

    def truth_into(self, row: np.ndarray) -> None:
        """The truth at the present t_k into row, as kernel.truth_row lays it out (an in-process
        recording keeps these rows; TruthSample reads one)."""
        if row.shape != self._row.shape or row.dtype != self._row.dtype:
            msg = f"truth_into: a row of {self._row.shape[0]} floats, not {row.shape} {row.dtype}"
            raise InputError(msg)
        self._find_peaks()
        a = self._arrays
        kernel.truth_row(a.TRACK, a.X, a.S, a.F, self._peaks, row)

    @property
    def truth_constants(self) -> tuple[float, tuple[int, ...]]:
        """The truth's fields that stay through a run: its nadal_limit and bogie."""
        return self._nadal, self._bogie

    @property
    def sensor_faults(self) -> tuple[int, ...]:
        """Each axle speed sensor's fault at t_k (TruthState.SENSOR_*), sampling the sensors
        where they are sampled on demand."""
        if self._sensors.params.faults:
            _ = self.sensor_sample
        return self._sensors.fault_codes

    def _find_peaks(self) -> None:
        """Every wheel's (mu0, peak coefficient, its creepage) at the present t_k into _peaks, in
        one kernel call (kernel.wheel_peaks), once per step."""
        if not self._peaks_found:
            a = self._arrays
            kernel.wheel_peaks(a.P, a.COND, a.ZONES, a.ENERGY, a.MU0, a.OWN, a.X, a.F, self.V,
                               self._peaks)  # fmt: skip
            self._peaks_found = True

    @property
    def sensor_sample(self) -> AxleSpeedSample:
        """The sensor sample at the present t_k (ideal sensors are sampled on demand)."""
        if self._sample is None:
            self._sample = self._take_sample()
        return self._sample

    @property
    def sensors_ideal(self) -> bool:
        """The sensors read the true axle speeds, flawless (sampled only on demand)."""
        return self._sensors.ideal
