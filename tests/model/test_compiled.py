"""The installed model's Python shell is compiled with mypyc (setup.py) around the numba kernel
(the package model/kernel/, which mypyc must leave alone), and gives the results of its source.

Both runs go through subprocesses: one imports the installed package (compiled), the other the
package's source tree put first on the path (pure Python). Every array of every run must agree
to the bit, so that the graph, which runs the compiled model, agrees with the readable source.
"""

from __future__ import annotations

import ast
import importlib
import json
import os
import subprocess
import sys
from importlib.machinery import EXTENSION_SUFFIXES
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SOURCE = ROOT / "ros2_ws/src/rail_abs_sim"


def _compiled_modules() -> list[str]:
    """setup.py's COMPILED list, read without running setup.py."""
    for node in ast.parse((SOURCE / "setup.py").read_text()).body:
        if isinstance(node, ast.Assign) and getattr(node.targets[0], "id", None) == "COMPILED":
            return list(ast.literal_eval(node.value))
    raise AssertionError("setup.py has no COMPILED list")


# The shipped scenarios at 100 Hz, the paper's at its own 1 kHz, and variants that reach the
# branches the shipped ones do not: independent wheels on two axles, She's law, noisy sensors,
# and the coach in flange contact with toothed wheels.
CASES = {
    "coach_curve_toothed": (
        "coach_curve",
        0.01,
        {},
        {"teeth": 80, "tooth_pitch_error": 5e-4, "edge_jitter": 2e-6, "seed": 5},
    ),
    "paper": ("paper", 0.01, {}, {}),
    "paper_1kHz": ("paper", None, {}, {}),
    "gradient_curve": ("gradient_curve", 0.01, {}, {}),
    "low_adhesion_patch": ("low_adhesion_patch", 0.01, {}, {}),
    "abs_off": ("abs_off", 0.01, {}, {}),
    "two_axles_independent_wheels_she_noisy": (
        "paper",
        0.01,
        {"n_axles": 2, "solid_axle": False, "saturation": "she"},
        {"noise_std": 0.2, "quantisation": 0.05, "dropout_probability": 0.05, "seed": 3},
    ),
}

DIGEST = """
import dataclasses, hashlib, json, sys
import numpy as np
import rail_abs_sim.model.sensors as compiled_module
from rail_abs_sim.model.scenario import load_scenario
from rail_abs_sim.model.sensors import SensorParams
from rail_abs_sim.model.simulate import run

name, dt, overrides, sensors = json.loads(sys.argv[1])
scenario = load_scenario(sys.argv[2] + f"/scenarios/{name}.yaml")
scenario = scenario.replace(sensors=SensorParams(**sensors))
result = run(scenario, dt=dt, params=dataclasses.replace(scenario.params, **overrides))
digest = hashlib.sha256()
arrays = 0
for key, value in sorted(vars(result).items()):
    if isinstance(value, np.ndarray):
        digest.update(key.encode() + np.ascontiguousarray(value).tobytes())
        arrays += 1
print(json.dumps({"module": compiled_module.__file__, "digest": digest.hexdigest(),
                  "arrays": arrays, "distance": result.stopping_distance}))
"""


def _digest(case: tuple, source_first: bool) -> dict:
    env = dict(os.environ)
    if source_first:
        env["PYTHONPATH"] = os.pathsep.join([str(SOURCE), env.get("PYTHONPATH", "")])
    proc = subprocess.run(
        [sys.executable, "-c", DIGEST, json.dumps(case), str(SOURCE)],
        env=env, capture_output=True, text=True, timeout=300, check=False,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout)


def test_the_installed_model_is_built_as_asked():
    """Compiled, unless built with RAIL_ABS_PURE_PYTHON=1; then no compiled module is left over."""
    pure = os.environ.get("RAIL_ABS_PURE_PYTHON") == "1"
    names = _compiled_modules()
    assert "sensors" in names
    assert "kernel" not in names  # numba compiles it from its Python functions
    for name in names:
        module = importlib.import_module(f"rail_abs_sim.model.{name}")
        assert module.__file__ is not None
        assert not module.__file__.startswith(str(SOURCE)), module.__file__
        assert module.__file__.endswith(tuple(EXTENSION_SUFFIXES)) != pure, module.__file__


def test_the_source_tree_holds_no_compiled_module():
    """Else the pure run below would not be pure."""
    assert not list((SOURCE / "rail_abs_sim").rglob("*.so"))


@pytest.mark.slow
@pytest.mark.parametrize("case", CASES.values(), ids=CASES.keys())
def test_the_compiled_model_gives_its_source_s_results_to_the_bit(case):
    installed = _digest(case, source_first=False)
    source = _digest(case, source_first=True)
    assert source["module"].endswith("sensors.py"), source["module"]
    assert source["module"].startswith(str(SOURCE)), source["module"]
    if os.environ.get("RAIL_ABS_PURE_PYTHON") != "1":
        assert installed["module"].endswith(tuple(EXTENSION_SUFFIXES)), installed["module"]
    print(f"{case[0]}: {installed['distance']:.6f} m, {installed['arrays']} arrays compared")
    assert installed["arrays"] > 10
    assert installed["digest"] == source["digest"]
    assert installed["distance"] == source["distance"]
