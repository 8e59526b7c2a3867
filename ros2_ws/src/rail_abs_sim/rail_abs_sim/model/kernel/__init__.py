"""The plant's compiled kernel: every equation of a sub-step, over flat arrays of axles.

numba compiles these functions in nopython mode (compile_kernel, at the first call of any; cached
on disk, and scripts/setup.sh warms the cache so that no run pays for compiling). They are the
model's only implementation of the equations that advance the state: Plant (plant.py), the
readable rhs (dynamics.py) and the Python helpers of wheelset.py, contact.py, frames.py,
brake.py and contamination.py call them. Equation numbers are docs/model.md's.

Layout (model/kernel_data.py builds the arrays; kernel/layout.py names their parts):
- P: the vehicle's parameters and derived constants, indexed by the P_* names;
- TRACK[segment, TR_*]: the track's segments; COND[condition, C_*]: the adhesion conditions;
  ALONG, IN_TIME[patch, (start, end, condition)]: the adhesion map's patches and windows;
- ZONES[zone, Z_*], ENERGY and MU0 (flat, per zone, rail, cell) and OWN[wheel, (zone, cell,
  energy)]: the contaminated rail and what each wheel has left in its present cell;
- GEO: axle and pivot positions, offsets in the bogie, the load-transfer matrix (per axle row);
- X[axle, A_*]: each axle's state and what its last evaluation found; S[S_*]: the vehicle's;
- F[axle, F_*]: each wheelset's contact quantities (WheelsetForces' fields, in its order);
- ORACLE[O_*]: the oracle's strategy; a truth row: TRUTH_SCALARS, then TRUTH_AXLES per axle.
"""

from __future__ import annotations

from .bogies import (
    axle_bends,
    body_lateral_share,
    bogie_frames,
    evaluate,
    forces_with,
    frame_references,
    locate_wheels,
    resistance,
    suspension_references,
    track_offset,
    track_under,
)
from .forces import (
    falling_friction,
    flange,
    flange_damping,
    lateral_force,
    lateral_yaw_accelerations,
    longitudinal_force,
    peak_coefficient,
    peak_point,
    polach_factor,
    pymax,
    pymin,
    saturation_factor,
    she_factor,
    sign,
    spin_bound,
    spin_moment,
    spin_torques,
    wheelset_forces,
    yaw_moment,
)
from .jit import compile_kernel
from .layout import *  # noqa: F403  (every array's names)
from .rail import (
    cell_index,
    cleaned_mu0,
    condition_at,
    deposit,
    locate,
    seen_mu0,
    segment_index,
    track_at,
)
from .readout import (
    axle_cap,
    axle_values,
    conditioning_torque,
    derivatives,
    held_torque,
    oracle_caps,
    peak_torque,
    slides_through,
    spin_rate,
    truth_row,
    wheel_peaks,
)
from .stepping import (
    actuator_step,
    advance,
    clean,
    cylinder_step,
    cylinders,
    lateral_substep,
    pressure_rate,
    spin_dof,
    spin_plans,
    stop,
    substep,
    turn,
)
