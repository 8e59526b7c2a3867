"""What the plant gives at each t_k: the truth, the brake's state and the sensors' sample,
as records whose fields are named like the messages the plant node publishes."""

from __future__ import annotations

from dataclasses import dataclass

from rail_abs_sim.model.kernel import TRUTH_AXLES, TRUTH_OFFSET, TRUTH_SCALARS
from rail_abs_sim.model.sensors import AxleSpeedSample


@dataclass(frozen=True)
class TruthSample:
    """Ground truth at t_k; fields named like rail_abs_msgs/TruthState."""

    step: int
    s: float
    v: float
    acceleration: float
    curvature: float
    cant: float
    gradient: float
    axle_curvature: tuple[float, ...]  # the track's curvature under each wheelset (1/m)
    y: tuple[float, ...]
    y_dot: tuple[float, ...]
    psi: tuple[float, ...]
    psi_dot: tuple[float, ...]
    omega_left: tuple[float, ...]
    omega_right: tuple[float, ...]
    creepage_x_left: tuple[float, ...]
    creepage_x_right: tuple[float, ...]
    creepage_y: tuple[float, ...]
    creepage_spin_left: tuple[float, ...]
    creepage_spin_right: tuple[float, ...]
    creepage_resultant_left: tuple[float, ...]
    creepage_resultant_right: tuple[float, ...]
    force_x_left: tuple[float, ...]
    force_x_right: tuple[float, ...]
    force_y_left: tuple[float, ...]
    force_y_right: tuple[float, ...]
    normal_force_left: tuple[float, ...]
    normal_force_right: tuple[float, ...]
    wheel_load_left: tuple[float, ...]
    wheel_load_right: tuple[float, ...]
    flange_force_left: tuple[float, ...]
    flange_force_right: tuple[float, ...]
    y_q_left: tuple[float, ...]
    y_q_right: tuple[float, ...]
    nadal_limit: float  # 0 without flange contact (-)
    mu_available_left: tuple[float, ...]
    mu_available_right: tuple[float, ...]
    slip_speed_left: tuple[float, ...]
    slip_speed_right: tuple[float, ...]
    bogie: tuple[int, ...]  # the bogie each wheelset runs in, 0 the leading (-)
    sensor_fault: tuple[int, ...]  # each axle speed sensor's fault, TruthState.SENSOR_* (-)

    @classmethod
    def from_row(
        cls,
        step: int,
        row: list[float],
        n_axles: int,
        nadal_limit: float,
        bogie: tuple[int, ...],
        sensor_fault: tuple[int, ...],
    ) -> TruthSample:
        """The sample of a truth row (kernel.truth_row's layout, as a list)."""
        m = TRUTH_OFFSET
        fields: dict[str, object] = dict(zip(TRUTH_SCALARS, row[:m], strict=True))
        for j, name in enumerate(TRUTH_AXLES):
            fields[name] = tuple(row[m + j * n_axles : m + (j + 1) * n_axles])
        return cls(step=step, nadal_limit=nadal_limit, bogie=bogie, sensor_fault=sensor_fault,
                   **fields)  # type: ignore[arg-type]  # fmt: skip


@dataclass(frozen=True)
class BrakeSample:
    """Brake state at t_k; fields named like rail_abs_msgs/BrakeStatus (plant part)."""

    demand_pressure: float  # (Pa)
    pressure: tuple[float, ...]  # cylinder pressure per axle (Pa)
    pressure_command: tuple[float, ...]  # valve command received by the plant (Pa)
    torque: tuple[float, ...]  # brake torque per axle (N m)
    valve_mode: tuple[int, ...]  # valve mode per axle the plant received (BrakeCommand.MODE_*)
    air_used: tuple[float, ...]  # free air each cylinder exhausted since the start (L)
    valve_type: int  # BrakeStatus.VALVE_*: 0 pressure-following, 1 dump/hold (-)


@dataclass(frozen=True)
class PlantOutput:
    """Everything the plant publishes at t_k."""

    t: float  # (s)
    k: int  # step index (-)
    stopped: bool  # vehicle at rest
    truth: TruthSample
    brake: BrakeSample
    sensors: AxleSpeedSample
