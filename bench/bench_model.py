"""Benchmark of the plant model library (not a test).

Prints the in-process figures, each with its goal:
- the real-time factor (simulated stop time / wall time, best of N, no recording) of the coach's
  emergency stop at 100 Hz and at 1 kHz control and of the paper's stop at 1 kHz;
- the plant's cost per axle and 1 ms sub-step: plant.advance at 1 kHz (the whole call), and the
  compiled kernel alone (kernel.advance over a 100 Hz period of ten sub-steps);
- a compiled floor measured in the same run: the same contact arithmetic (Kalker forces,
  falling friction, Polach saturation and an implicit spin update of both wheels) as a minimal
  numba loop, and the kernel's ratio to it;
- the controller path per control step: controller_input, and rule_based.step on four axles;
- for the scenario of --scenario (default the paper's): the converged-accuracy ratio (stopping
  distance at the step h over that at h/2), a cost breakdown per control step, and against the
  paper's wheelset the baseline of the "obvious" route, the readable rhs() integrated over each
  control period with scipy's solve_ivp (LSODA, rtol 1e-6), over the first BASELINE_SECONDS;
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
from figures import Figures, cpu_model
from numba import njit
from scipy.integrate import solve_ivp

from rail_abs_controller.plugins.bang_bang import BangBang
from rail_abs_controller.plugins.rule_based import RuleBased
from rail_abs_sim.model import kernel
from rail_abs_sim.model.dynamics import rhs
from rail_abs_sim.model.plant import Plant
from rail_abs_sim.model.scenario import Scenario, load_scenario
from rail_abs_sim.model.simulate import controller_input, load_controller, run

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "ros2_ws/src/rail_abs_sim/scenarios"
PAPER = SCENARIOS / "paper.yaml"
COACH = SCENARIOS / "coach_emergency_160.yaml"
BASELINE_SECONDS = 2.0
# (figure, scenario, control period (s) or None for the file's; goal, real-time factor)
REAL_TIME_GOALS = (
    ("coach_emergency_160 at 100 Hz", COACH, 0.01, 250.0),
    ("coach_emergency_160 at 1 kHz", COACH, 0.001, 100.0),
    ("paper at 1 kHz", PAPER, 0.001, 200.0),
)
PLANT_GOAL, INPUT_GOAL, RULE_BASED_GOAL = 0.5, 2.0, 5.0  # us


@njit(cache=True)
def floor_contact(steps: int, axles: int, V: float, h: float) -> float:
    """The compiled floor: per axle and sub-step, Kalker's forces, falling friction, Polach
    saturation and an implicit spin update of both wheels, in one minimal loop (a checksum)."""
    f11, f22, f23, r0, inertia, normal = 9.52e6, 8.77e6, 1.99e4, 0.46, 120.0, 7.8e4
    mu0, A, B, kA, kS = 0.3, 0.4, 0.2, 0.3, 0.1
    omega = np.full((axles, 2), 0.98 * V / r0)
    total = 0.0
    for _ in range(steps):
        for i in range(axles):
            for w in range(2):
                gx = (V - r0 * omega[i, w]) / V
                gy, gsp = 1e-4, 1e-3
                fx, fy = -f11 * gx, -f22 * gy - f23 * gsp
                mu_n = mu0 * ((1.0 - A) * math.exp(-B * abs(gx) * V) + A) * normal
                f_lin = math.hypot(fx, fy)
                eps = 0.25 * math.pi * f_lin / mu_n
                q = (kA * eps / (1.0 + (kA * eps) ** 2) + math.atan(kS * eps)) / (2.0 * eps)
                damping = q * f11 / V * r0 * r0
                omega[i, w] += h * (-r0 * q * fx - 8e3) / (inertia + h * damping)
                total += q * fx
    return total


def real_time_factor(path: Path, dt: float | None, repeat: int) -> float:
    """Simulated stop time over wall time, best of repeat, recording nothing."""
    scenario = load_scenario(path)
    best = min(
        (run(scenario, dt=dt, record=False) for _ in range(repeat)), key=lambda r: r.wall_time
    )
    return best.stopping_time / best.wall_time


def kernel_cost(repeat: int) -> float:
    """kernel.advance per axle and sub-step on the braking coach at 100 Hz (us)."""
    scenario = load_scenario(COACH).replace(dt=0.01, max_substep=0.001)
    plant = Plant.from_scenario(scenario)
    for _ in range(100):  # into the stop: the cylinders filled, the wheels creeping
        plant.advance([3.0e5] * plant.n_axles)
    periods, best = 200, math.inf
    for _ in range(repeat):
        saved = [a.copy() for a in plant._arrays]
        t0 = time.perf_counter()
        for _ in range(periods):
            kernel.advance(*plant._arrays, plant.h, plant.n_sub, False, plant._turns)
        best = min(best, time.perf_counter() - t0)
        for array, copy in zip(plant._arrays, saved, strict=True):
            array[...] = copy
    return best / (periods * plant.n_sub * plant.n_axles) * 1e6


def floor_cost(repeat: int, axles: int = 4) -> float:
    """floor_contact per axle and sub-step (us)."""
    floor_contact(1, axles, 40.0, 1e-3)  # compiled (or loaded) before the clock starts
    steps, best = 20000, math.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        floor_contact(steps, axles, 40.0, 1e-3)
        best = min(best, time.perf_counter() - t0)
    return best / (steps * axles) * 1e6


def rule_based_cost(steps: int = 4000) -> float:
    """rule_based.step on the coach's four axles, from the inputs of its 1 kHz stop (us)."""
    scenario = load_scenario(COACH)
    plant = Plant.from_scenario(scenario)
    inputs = []
    for _ in range(steps):
        demand = scenario.demand_at(plant.t, plant.s)[2]
        inputs.append(controller_input(plant, demand))
        plant.advance([demand] * plant.n_axles)
    controller = RuleBased(plant.n_axles, {})
    t0 = time.perf_counter()
    for inp in inputs:
        controller.step(inp)
    return (time.perf_counter() - t0) / steps * 1e6


def figures(repeat: int, out: Figures) -> None:
    """The in-process figures against their goals, printed and added to out."""

    def report(name: str, now: str, goal: str = "", met: bool | None = None) -> None:
        print(f"{name}: {now}" + (f" (goal {goal}: {'met' if met else 'MISSED'})" if goal else ""))
        out.add(name, now, goal, met)

    for name, path, dt, goal in REAL_TIME_GOALS:
        rtf = real_time_factor(path, dt, repeat)
        report(f"real-time factor, {name}", f"{rtf:.0f}x", f">= {goal:.0f}x", rtf >= goal)
    coach = breakdown(load_scenario(COACH))
    plant = coach["plant.advance"] / load_scenario(COACH).params.n_axles
    report("plant per axle and 1 ms sub-step, the whole plant.advance at 1 kHz (coach)",
           f"{plant:.2f} us", f"<= {PLANT_GOAL} us", plant <= PLANT_GOAL)  # fmt: skip
    own, floor = kernel_cost(repeat), floor_cost(repeat)
    report("the kernel alone per axle and sub-step (kernel.advance, coach at 100 Hz)",
           f"{own:.3f} us")  # fmt: skip
    report("the compiled floor per axle and sub-step, in the same run", f"{floor:.3f} us")
    report("the kernel over the floor", f"{own / floor:.1f}x")
    given = coach["controller_input"]
    report("controller input, built per step (coach, 1 kHz)", f"{given:.2f} us",
           f"<= {INPUT_GOAL} us", given <= INPUT_GOAL)  # fmt: skip
    rule = rule_based_cost()
    report("rule_based.step, 4 axles", f"{rule:.2f} us", f"<= {RULE_BASED_GOAL} us",
           rule <= RULE_BASED_GOAL)  # fmt: skip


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


def baseline_report(scenario: Scenario, out: Figures) -> None:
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
        change = abs(v_step - v_ivp) / v_ivp * 100
        print(
            f"  speed at {BASELINE_SECONDS:g} s: stepper {v_step:.5f} m/s, solve_ivp "
            f"{v_ivp:.5f} m/s (difference {change:.4f} %)"
        )
        out.add(
            f"the stepper over the solve_ivp (LSODA) route, the paper's first "
            f"{BASELINE_SECONDS:g} s",
            f"{wall_ivp / wall_step:.1f}x faster ({BASELINE_SECONDS / wall_ivp:.1f}x real time "
            f"against {BASELINE_SECONDS / wall_step:.0f}x), the same speed within {change:.3f} %",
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
    parser.add_argument("--json", type=Path, help="write the figures here (write_benchmarks.py)")
    args = parser.parse_args()
    scenario = load_scenario(args.scenario)
    h = scenario.max_substep
    print(f"machine: {os.cpu_count()} CPU(s), {cpu_model()}; Python {platform.python_version()}")
    out = Figures()
    figures(args.repeat, out)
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

    out.add(
        f"converged accuracy, {scenario.name}: d(h)/d(h/2)",
        f"{ratio:.6f} ({abs(ratio - 1) * 100:.3f} %)",
        "< 0.1 %",
        abs(ratio - 1) < 1e-3,
    )
    baseline_report(scenario, out)
    out.write(args.json)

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
