"""Compile the plant kernel into numba's on-disk cache (scripts/setup.sh runs it after a build),
so that no run, node or Dask worker on this install pays for compiling: a few steps of the
shipped paper and contaminated-coach scenarios, plain, under the oracle (acting and not) and
with independently rotating wheels, their truth, the controller's input and the readable rhs.
The caches of earlier kernel sources (other digests, kernel/jit.py's cache_dir) are removed.

Usage: python -m rail_abs_sim.model.kernel_warm [SCENARIO_DIR]  (default: the source tree's)
"""

from __future__ import annotations

import shutil
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from rail_abs_sim.model.dynamics import rhs
from rail_abs_sim.model.kernel.jit import cache_dir
from rail_abs_sim.model.oracle import OracleParams
from rail_abs_sim.model.plant import Plant
from rail_abs_sim.model.scenario import load_scenario, scenario_dir, scenario_from_mapping


def warm(folder: Path) -> float:
    """Run each of the kernel's entries on the scenarios of folder; the seconds it took
    (compiling, or loading the cache)."""
    t0 = time.perf_counter()
    coach = load_scenario(folder / "coach_contaminated_160.yaml")
    paper = load_scenario(folder / "paper.yaml")
    loose = coach.params.replace(solid_axle=False)
    plants = (
        Plant.from_scenario(paper),
        Plant.from_scenario(coach),
        Plant(coach.params, coach, peak_hold=OracleParams()),
        Plant(coach.params, coach, peak_hold=OracleParams(act=False)),
        Plant(loose, coach.replace(params=loose)),
    )
    for plant in plants:
        for _ in range(3):
            plant.step([3.0e5] * plant.n_axles)
        plant.truth()
        plant.axle_values()
        rhs(0.0, plant.state_vector(), np.zeros(plant.n_axles), plant.context)
    return time.perf_counter() - t0


# the least scenario that steps a plant: the paper's wheelset on a straight, braking
LOAD_SCENARIO = {
    "name": "kernel",
    "track": {"segments": [{"kind": "straight", "length": 100.0}]},
    "initial": {"speed": 10.0},
    "driver": {"p_full_service": 3.0e5, "p_emergency": 4.0e5,
               "steps": [{"time": 0.0, "demand": 1.0, "emergency": False}]},
}  # fmt: skip


def load() -> None:
    """What a process about to step a plant of any scenario can do before it has read its own:
    import numba and load the kernel's compiled code from the cache (0.4 s and 0.3 s here), by
    a step of LOAD_SCENARIO's plant, which is then dropped. The functions that only another
    vehicle calls load at their first call."""
    Plant.from_scenario(scenario_from_mapping(LOAD_SCENARIO)).step([0.0])


def remove_stale() -> None:
    """Remove numba's caches of other kernel sources than these (in NUMBA_CACHE_DIR, where it
    is set)."""
    import numba  # noqa: PLC0415

    config: Any = numba.config  # its settings are set at run time
    current = cache_dir(config.CACHE_DIR or None)
    for old in current.parent.glob("numba-*"):
        if old != current:
            shutil.rmtree(old, ignore_errors=True)


def main() -> int:
    folder = Path(sys.argv[1]) if len(sys.argv) > 1 else scenario_dir()
    remove_stale()
    print(f"rail_abs_sim: plant kernel ready ({warm(folder):.1f} s)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
