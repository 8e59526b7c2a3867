"""Tier 2: the compiled kernel's contact forces against the equations written out by hand here,
at random states (hypothesis), and its arrays against the objects they come from."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rail_abs_sim.model import kernel, kernel_data
from rail_abs_sim.model.adhesion import CONDITIONS
from rail_abs_sim.model.errors import InputError
from rail_abs_sim.model.params import preset
from rail_abs_sim.model.plant import Plant
from rail_abs_sim.model.scenario import load_scenario
from rail_abs_sim.model.wheelset import WheelsetForces

SETTINGS = settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
SCENARIOS = Path(__file__).resolve().parents[2] / "ros2_ws/src/rail_abs_sim/scenarios"
COACH = preset("coach").replace(flange_contact=False)
WET = CONDITIONS["wet"]


@st.composite
def wheelset_state(draw):
    V = draw(st.floats(0.5, 60.0))
    return {
        "V": V,
        "kappa": draw(st.floats(-0.005, 0.005)),
        "cant": draw(st.floats(0.0, 0.1)),
        "y": draw(st.floats(-0.005, 0.005)),
        "y_dot": draw(st.floats(-0.1, 0.1)),
        "psi": draw(st.floats(-0.005, 0.005)),
        "psi_dot": draw(st.floats(-0.05, 0.05)),
        "omega_l": V / COACH.r0 * draw(st.floats(0.0, 1.2)),
        "omega_r": V / COACH.r0 * draw(st.floats(0.0, 1.2)),
        "transfer": draw(st.floats(-2e4, 2e4)),
        "y_ref": draw(st.floats(-0.003, 0.003)),
        "body": draw(st.floats(-5e3, 5e3)),
    }


def forces(state: dict, law: str = "polach") -> np.ndarray:
    p = COACH.replace(saturation=law)
    out = np.empty(kernel.N_FORCES)
    kernel.wheelset_forces(
        kernel_data.parameters(p), np.array(kernel_data.condition_row(WET)), 1.0, 1.0,
        state["V"], state["kappa"], state["cant"], state["y"], state["y_dot"], state["psi"],
        state["psi_dot"], state["omega_l"], state["omega_r"], state["transfer"], state["y_ref"],
        state["body"], out,
    )  # fmt: skip
    return out


def by_hand(state: dict, law: str) -> dict[str, float]:
    """Eqs (1)-(6), (13)-(14), Kalker's linear forces, the saturation laws and (H6) written out
    for one wheelset off the flange."""
    p, V = COACH, state["V"]
    a, lam, r0 = p.a, p.conicity, p.r0
    cd, sd = math.cos(p.delta0), math.sin(p.delta0)
    y, kappa, psi, psi_dot = state["y"], state["kappa"], state["psi"], state["psi_dot"]
    wl, wr = state["omega_l"], state["omega_r"]
    r_l, r_r = r0 + lam * y, r0 - lam * y
    gx_l = (V * (1 - a * kappa) - a * psi_dot - r_l * wl) / V  # eq (4)
    gx_r = (V * (1 + a * kappa) + a * psi_dot - r_r * wr) / V  # eq (1)
    gy = (state["y_dot"] - V * psi) / V  # eqs (2), (5)
    gsp_l = (-wl * sd + (psi_dot + V * kappa) * cd) / V  # eq (6)
    gsp_r = (wr * sd + (psi_dot + V * kappa) * cd) / V  # eq (3)
    side = 1.0 if kappa > 0 else -1.0 if kappa < 0 else 0.0
    f_s = -p.k_y * (y - state["y_ref"]) - p.c_y * state["y_dot"]
    moment = (
        p.roll_height * p.axle_mass * (p.g * state["cant"] * side - V * V * kappa)
        - p.I_y * 0.5 * (wl + wr) * (psi_dot + V * kappa)
        + r0 * f_s
        + p.h_body * state["body"]
    )
    total = p.axle_load + state["transfer"]
    n_l = min(max(0.5 * total + 0.5 * moment / a, 0.0), total)
    n_r = total - n_l
    out = {"gx_l": gx_l, "gx_r": gx_r, "gy": gy, "n_l": n_l, "n_r": n_r}
    for w, gx, gsp, n in (("l", gx_l, gsp_l, n_l), ("r", gx_r, gsp_r, n_r)):
        fx, fy = -p.f11 * gx, -p.f22 * gy - p.f23 * gsp
        mu = WET.mu0 * ((1 - WET.A) * math.exp(-WET.B * V * math.hypot(gx, gy)) + WET.A)
        f_lin, mu_n = math.hypot(fx, fy), mu * n
        if law == "linear":
            q = 1.0
        elif mu_n <= 0.0:  # a lifted wheel
            q = 0.0
        elif law == "polach":  # F = (2 mu N / pi) (kA eps / (1 + (kA eps)^2) + atan(kS eps))
            eps = math.pi * f_lin / (4 * mu_n)
            shape = WET.kA * eps / (1 + (WET.kA * eps) ** 2) + math.atan(WET.kS * eps)
            q = 2 * mu_n / math.pi * shape / f_lin
        else:  # Shen-Hedrick-Elkins
            u = f_lin / mu_n
            q = 1 - u / 3 + u * u / 27 if u <= 3 else 1 / u
        bound = mu_n * p.contact.spin_arm * (n / (0.5 * p.axle_load)) ** (1 / 3)
        mz = q * (p.f23 * gy - p.f33 * gsp)
        if law != "linear":  # the linear law saturates nothing, the spin moment included
            mz = max(-bound, min(mz, bound))
        out |= {f"fx_{w}": q * fx, f"fy_{w}": q * fy, f"mz_{w}": mz, f"q_{w}": q}
    return out


@SETTINGS
@given(state=wheelset_state(), law=st.sampled_from(["polach", "she", "linear"]))
def test_the_kernels_forces_are_the_hand_written_equations(state, law):
    row = forces(state, law)
    expected = by_hand(state, law)
    for name, value in expected.items():
        got = row[kernel.F_NAMES.index(name)]
        assert got == pytest.approx(value, rel=1e-9, abs=1e-9 * (1.0 + abs(value))), name


@SETTINGS
@given(state=wheelset_state())
def test_the_track_frame_forces_are_the_projection_of_the_wheelset_frame_ones(state):
    row = forces(state)
    f = dict(zip(kernel.F_NAMES, row.tolist(), strict=True))
    psi, cd = state["psi"], math.cos(COACH.delta0)
    for w in ("l", "r"):
        assert f[f"FX_{w}"] == pytest.approx(f[f"fx_{w}"] - psi * f[f"fy_{w}"] * cd, abs=1e-6)
        assert f[f"FY_{w}"] == pytest.approx(psi * f[f"fx_{w}"] + f[f"fy_{w}"] * cd, abs=1e-6)


def test_the_kernels_track_is_the_scenarios_track():
    scenario = load_scenario(SCENARIOS / "coach_curve.yaml")
    track = scenario.track()
    start = 0.0
    for seg in track.segments:
        mid = start + 0.5 * seg.length
        kappa, cant, theta, dk, _ = track.at(mid)
        assert theta == seg.gradient
        if seg.kind == "clothoid":
            assert dk == pytest.approx((seg.curvature - track.at(start)[0]) / seg.length)
        else:
            assert (kappa, cant) == (seg.curvature, seg.cant)
        start += seg.length


def test_the_forces_record_names_the_kernels_columns_in_order():
    assert tuple(WheelsetForces.__annotations__) == kernel.F_NAMES
    row = np.arange(float(kernel.N_FORCES))
    record = WheelsetForces(row)
    assert [getattr(record, name) for name in kernel.F_NAMES] == row.tolist()


def test_the_cache_folder_follows_every_kernel_module(tmp_path, monkeypatch):
    """numba checks a cached function against its own file only; the kernel's cache folder is
    named by the digest of all its modules, so that an edit to a callee's module (not the
    caller's) still compiles the caller afresh."""
    import shutil  # noqa: PLC0415

    from rail_abs_sim.model.kernel import jit  # noqa: PLC0415

    copy = tmp_path / "kernel"
    shutil.copytree(jit.HERE, copy, ignore=shutil.ignore_patterns("__pycache__"))
    monkeypatch.setattr(jit, "HERE", copy)
    first = jit.cache_dir()
    assert first.parent == copy / "__pycache__" and first.name.startswith("numba-")
    forces = copy / "forces.py"
    text = forces.read_text()
    forces.write_text(text + "\n# an edit\n")
    assert jit.cache_dir() != first
    forces.write_text(text)
    assert jit.cache_dir() == first
    assert jit.cache_dir(str(tmp_path / "elsewhere")) == tmp_path / "elsewhere" / first.name


def _truth_against_arrays(plant) -> None:
    """Each of the truth's fields against the arrays it is read from, by name."""
    truth, X, F = plant.truth(), plant.X, plant.F
    rest = plant.stopped
    from_x = {"axle_curvature": kernel.A_KAPPA, "y": kernel.A_Y, "y_dot": kernel.A_YD,
              "psi": kernel.A_PSI, "psi_dot": kernel.A_PSID, "omega_left": kernel.A_WL,
              "omega_right": kernel.A_WR}  # fmt: skip
    for name, col in from_x.items():
        assert getattr(truth, name) == tuple(X[:, col].tolist()), name
    moving = {"creepage_x_left": kernel.F_GX_L, "creepage_x_right": kernel.F_GX_R,
              "creepage_y": kernel.F_GY, "force_x_left": kernel.F_FXT_L,
              "force_y_right": kernel.F_FYT_R, "slip_speed_left": kernel.F_W_L}  # fmt: skip
    for name, col in moving.items():
        expected = (0.0,) * plant.n_axles if rest else tuple(F[:, col].tolist())
        assert getattr(truth, name) == expected, name
    always = {"normal_force_left": kernel.F_N_L, "wheel_load_right": kernel.F_LOAD_R,
              "y_q_left": kernel.F_Y_Q_L}  # fmt: skip
    for name, col in always.items():
        assert getattr(truth, name) == tuple(F[:, col].tolist()), name
    resultant = [
        0.0 if rest else math.hypot(a, b)
        for a, b in zip(F[:, kernel.F_GX_R], F[:, kernel.F_GY], strict=True)
    ]
    assert truth.creepage_resultant_right == pytest.approx(resultant, rel=1e-15, abs=0.0)
    assert truth.mu_available_right == tuple(plant._peaks[:, 1, 1].tolist())
    assert (truth.s, truth.v) == (plant.s, plant.V)


def test_the_truth_row_reads_each_field_from_its_array_and_zeroes_the_creepages_at_rest():
    """kernel.truth_row's layout (TRUTH_SCALARS, TRUTH_AXLES, TRUTH_AT_REST) against the
    arrays, moving on the contaminated coach and standing still."""
    scenario = load_scenario(SCENARIOS / "coach_contaminated_160.yaml")
    plant = Plant.from_scenario(scenario)
    for _ in range(30):
        plant.step([3.0e5] * plant.n_axles)
    assert not plant.stopped
    _truth_against_arrays(plant)
    standing = Plant.from_scenario(scenario.replace(v0=0.0))
    assert standing.stopped
    _truth_against_arrays(standing)
    # its toothed wheels have given no edge yet: no reading, flagged
    assert scenario.sensors.teeth > 0
    assert standing.sensor_sample.axle_speed == (0.0,) * standing.n_axles
    assert not any(standing.sensor_sample.valid)
    assert len(kernel.TRUTH_AT_REST) == len(kernel.TRUTH_AXLES)
    with pytest.raises(InputError, match="truth_into"):
        plant.truth_into(np.zeros(3))


def test_threads_that_call_the_kernel_first_at_once_get_one_set_of_dispatchers(tmp_path):
    """compile_kernel under threads, in a fresh process: every thread's first call works, the
    package's names are dispatchers, and numba's cache setting is left as it was."""
    script = """
import threading
import numba
from rail_abs_sim.model import adhesion, kernel
before = numba.config.CACHE_DIR
results, errors = [], []
def first_call():
    try:
        results.append((kernel.pymax(1.0, 2.0), adhesion.falling_friction(0.3, 0.4, 0.1, 2.0)))
    except Exception as exc:
        errors.append(repr(exc))
threads = [threading.Thread(target=first_call) for _ in range(4)]
for t in threads: t.start()
for t in threads: t.join()
assert not errors, errors
assert len(set(results)) == 1 and len(results) == 4, results
assert type(kernel.pymax).__name__ == "CPUDispatcher", type(kernel.pymax)
assert numba.config.CACHE_DIR == before
print("ok")
"""
    import subprocess  # noqa: PLC0415
    import sys  # noqa: PLC0415

    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=300, check=False)  # fmt: skip
    assert done.returncode == 0 and done.stdout.strip() == "ok", done.stderr[-2000:]
