"""Benchmark behind the choice of compiler for the plant kernel (not a test).

The same minimal loop of contact arithmetic per axle and sub-step (bench_model.floor_contact:
Kalker's forces, falling friction, Polach saturation and an implicit spin update of both wheels)
timed three ways in one run:
- compiled by numba in nopython mode (the kernel's compiler, model/kernel/);
- compiled by Cython from a typed .pyx of the same loop, where Cython is installed (it is not a
  dependency of the bench: `pip install cython` in the venv to measure it);
- interpreted by CPython, the baseline.

It prints the cost per axle-sub-step of each and their ratios, and the cost of one call from
Python into the numba loop (the kernel is called once per control period).

Usage:  source env.sh; python bench/bench_kernel_choice.py [--repeat 5]
"""

from __future__ import annotations

import argparse
import importlib.util
import math
import subprocess
import sys
import sysconfig
import tempfile
import time
from pathlib import Path

from bench_model import floor_contact
from figures import Figures, cpu_model

STEPS, AXLES, V, H = 20000, 4, 40.0, 1e-3

CYTHON_SOURCE = """
# cython: boundscheck=False, wraparound=False, cdivision=True
from libc.math cimport exp, hypot, atan, fabs, M_PI

def floor_contact(int steps, int axles, double V, double h):
    cdef double f11 = 9.52e6, f22 = 8.77e6, f23 = 1.99e4, r0 = 0.46, inertia = 120.0
    cdef double normal = 7.8e4, mu0 = 0.3, A = 0.4, B = 0.2, kA = 0.3, kS = 0.1
    cdef double omega[64][2]
    cdef double total = 0.0, gx, gy, gsp, fx, fy, mu_n, f_lin, eps, q, damping
    cdef int k, i, w
    for i in range(axles):
        omega[i][0] = omega[i][1] = 0.98 * V / r0
    for k in range(steps):
        for i in range(axles):
            for w in range(2):
                gx = (V - r0 * omega[i][w]) / V
                gy, gsp = 1e-4, 1e-3
                fx, fy = -f11 * gx, -f22 * gy - f23 * gsp
                mu_n = mu0 * ((1.0 - A) * exp(-B * fabs(gx) * V) + A) * normal
                f_lin = hypot(fx, fy)
                eps = 0.25 * M_PI * f_lin / mu_n
                q = (kA * eps / (1.0 + (kA * eps) ** 2) + atan(kS * eps)) / (2.0 * eps)
                damping = q * f11 / V * r0 * r0
                omega[i][w] += h * (-r0 * q * fx - 8e3) / (inertia + h * damping)
                total += q * fx
    return total
"""


def best(function, repeat: int, steps: int) -> float:
    """The least wall time of `repeat` calls of function(steps, AXLES, V, H), per axle-sub-step
    (us)."""
    function(1, AXLES, V, H)  # compiled (or loaded) before the clock starts
    least = math.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        function(steps, AXLES, V, H)
        least = min(least, time.perf_counter() - t0)
    return least / (steps * AXLES) * 1e6


def cython_floor(folder: Path):
    """The Cython build of the loop, or None where Cython is not installed."""
    if importlib.util.find_spec("Cython") is None:
        return None
    (folder / "floor_cy.pyx").write_text(CYTHON_SOURCE)
    include = sysconfig.get_paths()["include"]
    suffix = sysconfig.get_config_var("EXT_SUFFIX")
    c_file, so_file = folder / "floor_cy.c", folder / f"floor_cy{suffix}"
    subprocess.run([sys.executable, "-m", "cython", "-3", str(folder / "floor_cy.pyx"),
                    "-o", str(c_file)], check=True)  # fmt: skip
    subprocess.run(["gcc", "-O3", "-shared", "-fPIC", f"-I{include}", str(c_file), "-o",
                    str(so_file), "-lm"], check=True)  # fmt: skip
    spec = importlib.util.spec_from_file_location("floor_cy", so_file)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.floor_contact


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--json", type=Path, help="write the figures here (write_benchmarks.py)")
    args = parser.parse_args()
    out = Figures()
    print(f"machine: {cpu_model()}; Python {sys.version.split()[0]}")
    numba_cost = best(floor_contact, args.repeat, STEPS)
    python_cost = best(floor_contact.py_func, 1, STEPS // 100)
    print(f"numba:   {numba_cost:.4f} us per axle-sub-step")
    out.add("numba 0.68.1, nopython", f"{numba_cost:.4f} us")
    with tempfile.TemporaryDirectory() as tmp:
        cython = cython_floor(Path(tmp))
        if cython is None:
            print("cython:  not installed (pip install cython to measure it)")
        else:
            cython_cost = best(cython, args.repeat, STEPS)
            print(f"cython:  {cython_cost:.4f} us per axle-sub-step; numba / cython "
                  f"{numba_cost / cython_cost:.2f}")  # fmt: skip
            out.add("Cython, typed .pyx, gcc -O3", f"{cython_cost:.4f} us "
                    f"(numba / Cython {numba_cost / cython_cost:.2f})")  # fmt: skip
    print(f"CPython: {python_cost:.3f} us per axle-sub-step (baseline); RATIO TO BASELINE "
          f"numba {python_cost / numba_cost:.0f}x")  # fmt: skip
    out.add("CPython, the baseline", f"{python_cost:.3f} us (numba "
            f"{python_cost / numba_cost:.0f}x faster)")  # fmt: skip
    calls, t0 = 20000, time.perf_counter()
    for _ in range(calls):
        floor_contact(0, AXLES, V, H)
    per_call = (time.perf_counter() - t0) / calls * 1e6
    print(f"a call from Python into the numba loop: {per_call:.2f} us")
    out.add("a call from Python into the numba loop", f"{per_call:.2f} us")
    out.write(args.json)


if __name__ == "__main__":
    main()
