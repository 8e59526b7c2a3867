"""Benchmark of the plant model library (not a test).

Prints, for the paper's stop (80 km/h to rest, bang-bang ABS at 1 kHz control), or the
scenario of --scenario (e.g. coach_emergency_160.yaml):
- the real-time factor of the in-process run (simulated stop time / wall time, best of N);
- the converged-accuracy ratio: stopping distance at the integration step h over that at h/2;
- a baseline measured in the same process: the same lock-step loop, but the readable model
  function rhs() integrated over each control period with scipy's solve_ivp (LSODA, rtol 1e-6),
  the "obvious" route. It is run over the first BASELINE_SECONDS of the stop only (it is slow),
  and compared per simulated second; its speed at the end of that span is also compared;
  (the paper's wheelset only: the baseline of another scenario is the paper's cost per
  axle-step, measured in the same run);
- a cost breakdown per control step (plant, controller interface, runner bookkeeping), and the
  plant's cost per axle-step;
- with --profile, the top of a cProfile of one run.

Usage:  source env.sh; python bench/bench_model.py [--repeat 3] [--profile] [--scenario FILE]
"""

from __future__ import annotations

import argparse
import cProfile
import math
import os
import platform
import pstats
import time
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

from rail_abs_controller.plugins.bang_bang import BangBang
from rail_abs_sim.model.dynamics import rhs
from rail_abs_sim.model.plant import Plant
from rail_abs_sim.model.scenario import Scenario, load_scenario
from rail_abs_sim.model.simulate import controller_input, load_controller, run

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "ros2_ws/src/rail_abs_sim/scenarios/paper.yaml"
BASELINE_SECONDS = 2.0


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def best_run(scenario, repeat: int, max_substep: float):
    """Best of `repeat` runs by wall time, and the least CPU time of the process over them."""
    results, cpu = [], math.inf
    for _ in range(repeat):
        cpu0 = time.process_time()
        results.append(run(scenario, max_substep=max_substep, record=False))
        cpu = min(cpu, time.process_time() - cpu0)
    return min(results, key=lambda r: r.wall_time), cpu


def stepper_prefix(scenario, seconds: float) -> tuple[float, float]:
    """Wall time and final speed of the Plant stepper over the first `seconds` of the stop."""
    plant = Plant.from_scenario(scenario)
    ctl = BangBang(1, dict(scenario.controller_params))
    steps = round(seconds / scenario.dt)
    wall0 = time.perf_counter()
    for _ in range(steps):
        demand = scenario.demand_at(plant.t, plant.s)[2]
        answer = ctl.step(controller_input(plant, demand)).pressure
        plant.advance([min(max(c, 0.0), demand) for c in answer])
    return time.perf_counter() - wall0, plant.V


def solve_ivp_prefix(scenario, seconds: float) -> tuple[float, float]:
    """The same lock-step loop with rhs() integrated by solve_ivp (LSODA) per control period.

    rhs() has no dead time; the command is delayed here by the same whole number of periods.
    """
    plant = Plant.from_scenario(scenario)  # initial state and the controller-input helper
    ctx = plant.context
    ctl = BangBang(1, dict(scenario.controller_params))
    dead = [0.0] * round(plant.params.dead_time / scenario.dt)
    x = plant.state_vector()
    steps = round(seconds / scenario.dt)
    wall0 = time.perf_counter()
    for k in range(steps):
        t = k * scenario.dt
        demand = scenario.demand_at(t, float(x[0]))[2]
        _load_state(plant, x, t, k)
        answer = ctl.step(controller_input(plant, demand)).pressure
        dead.append(min(max(answer[0], 0.0), demand))
        u = np.array([dead.pop(0)])
        sol = solve_ivp(
            rhs, (t, t + scenario.dt), x, method="LSODA", args=(u, ctx), rtol=1e-6, atol=1e-9
        )
        if not sol.success:
            raise RuntimeError(sol.message)
        x = sol.y[:, -1]
        x[6:8] = np.maximum(x[6:8], 0.0)
    return time.perf_counter() - wall0, float(x[1])


def _load_state(plant: Plant, x: np.ndarray, t: float, k: int) -> None:
    plant.s, plant.V = float(x[0]), float(x[1])
    plant.y[0], plant.yd[0], plant.psi[0], plant.psid[0] = (float(v) for v in x[2:6])
    plant.omega_l[0], plant.omega_r[0], plant.pressure[0] = (float(v) for v in x[6:9])
    plant.t, plant.k = t, k
    plant._evaluate()


def breakdown(scenario: Scenario, steps: int = 4000) -> dict[str, float]:
    """Mean wall time per control step of the parts of one in-process step (us), with the
    scenario's controller (bang-bang where it has none)."""
    plant = Plant.from_scenario(scenario)
    n = plant.n_axles
    ctl = load_controller(scenario.controller or "bang_bang", n, dict(scenario.controller_params))
    spent = {"plant.advance": 0.0, "controller_input": 0.0, "controller.step": 0.0}
    clock = time.perf_counter
    for _ in range(steps):
        demand = scenario.demand_at(plant.t, plant.s)[2]
        t0 = clock()
        inp = controller_input(plant, demand)
        t1 = clock()
        answer = ctl.step(inp)
        t2 = clock()
        plant.advance(answer.pressure, answer.mode, demand)
        t3 = clock()
        spent["controller_input"] += t1 - t0
        spent["controller.step"] += t2 - t1
        spent["plant.advance"] += t3 - t2
    return {key: value / steps * 1e6 for key, value in spent.items()}


def baseline_report(scenario: Scenario) -> None:
    """The solve_ivp route over the stop's first seconds (the paper's wheelset), else the
    paper's plant cost per axle-step against this scenario's."""
    if scenario.params.n_axles == 1 and scenario.params.valve_type == "pressure":
        wall_step, v_step = stepper_prefix(scenario, BASELINE_SECONDS)
        wall_ivp, v_ivp = solve_ivp_prefix(scenario, BASELINE_SECONDS)
        print(
            f"baseline over the first {BASELINE_SECONDS:g} s: solve_ivp(LSODA) route "
            f"{BASELINE_SECONDS / wall_ivp:.2f}x real time, stepper "
            f"{BASELINE_SECONDS / wall_step:.1f}x; RATIO TO BASELINE {wall_ivp / wall_step:.1f}x"
        )
        print(
            f"  speed at {BASELINE_SECONDS:g} s: stepper {v_step:.5f} m/s, solve_ivp "
            f"{v_ivp:.5f} m/s (difference {abs(v_step - v_ivp) / v_ivp * 100:.4f} %)"
        )
        return
    paper = breakdown(load_scenario(PAPER))["plant.advance"]
    own = breakdown(scenario)["plant.advance"] / scenario.params.n_axles
    print(
        f"baseline: the paper's wheelset, plant.advance {paper:.1f} us per axle-step; this "
        f"scenario {own:.1f} us; RATIO TO BASELINE {own / paper:.2f}"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--profile", action="store_true")
    parser.add_argument("--scenario", type=Path, default=PAPER, help="the scenario measured")
    args = parser.parse_args()
    scenario = load_scenario(args.scenario)
    h = scenario.max_substep
    print(f"machine: {os.cpu_count()} CPU(s), {cpu_model()}; Python {platform.python_version()}")
    print(
        f"scenario: {scenario.name}, control period {scenario.dt * 1e3:g} ms, step h = "
        f"{h * 1e3:g} ms"
    )

    coarse, cpu = best_run(scenario, args.repeat, h)
    fine, _ = best_run(scenario, 1, h / 2)
    sim_time = coarse.stopping_time
    rtf = sim_time / coarse.wall_time
    ratio = coarse.stopping_distance / fine.stopping_distance
    print(
        f"stop: {coarse.stopping_distance:.3f} m in {sim_time:.3f} s simulated, "
        f"{coarse.steps} control steps, wall {coarse.wall_time:.3f} s (best of {args.repeat})"
    )
    print(
        f"REAL-TIME FACTOR (h = {h * 1e3:g} ms): {rtf:.1f}x wall-clock, "
        f"{sim_time / cpu:.1f}x by process CPU time ({cpu:.3f} s)"
    )
    print(
        f"CONVERGED-ACCURACY RATIO d(h)/d(h/2): {ratio:.6f} "
        f"({abs(ratio - 1) * 100:.4f} % change; target < 0.1 %)"
    )
    print(
        f"  (h/2 run: {fine.stopping_distance:.3f} m, real-time factor "
        f"{fine.stopping_time / fine.wall_time:.1f}x)"
    )

    baseline_report(scenario)

    parts = breakdown(scenario)
    total = sum(parts.values())
    print(
        "cost per control step (us): "
        + ", ".join(f"{k} {v:.1f}" for k, v in parts.items())
        + f"; sum {total:.1f} -> bound {1e6 * scenario.dt / total:.0f}x real time"
    )
    n = scenario.params.n_axles
    print(f"COST PER AXLE-STEP (plant.advance / {n} axle(s)): {parts['plant.advance'] / n:.2f} us")
    if args.profile:
        profiler = cProfile.Profile()
        profiler.enable()
        run(scenario, record=False)
        profiler.disable()
        pstats.Stats(profiler).sort_stats("tottime").print_stats(12)
    if not math.isfinite(rtf):
        raise SystemExit(1)


if __name__ == "__main__":
    main()
