"""The available adhesion the plant publishes: the peak of the creep-force curve."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from rail_abs_sim.model.adhesion import CONDITIONS
from rail_abs_sim.model.contact import peak_adhesion, saturation_factor

N = 6131.25  # half the paper's axle load (N)
F11 = 7.44e6  # (N)


def brute_force(law: str, name: str, V: float) -> float:
    cond = CONDITIONS[name]
    gx = np.logspace(-5, 0, 20001)
    coefficients = [
        saturation_factor(law, F11 * g, cond.mu(g * V) * N, cond.kA, cond.kS) * F11 * g / N
        for g in gx
    ]
    return float(max(coefficients))


def test_she_at_constant_friction_reaches_mu_exactly():
    assert peak_adhesion("she", CONDITIONS["constant"], 20.0, N, F11) == pytest.approx(
        0.3, abs=1e-12
    )


def test_polach_at_constant_friction_tends_to_mu():
    assert peak_adhesion("polach", CONDITIONS["constant"], 20.0, N, F11) == pytest.approx(
        0.3, rel=1e-3
    )


@pytest.mark.parametrize("name", ["dry", "wet", "paper", "low"])
@pytest.mark.parametrize("V", [0.5, 5.0, 22.2])
def test_golden_section_finds_the_dense_grid_maximum(name, V):
    found = peak_adhesion("polach", CONDITIONS[name], V, N, F11)
    assert found == pytest.approx(brute_force("polach", name, V), rel=1e-4)


@pytest.mark.parametrize("name", ["dry", "wet", "paper"])
def test_available_adhesion_lies_between_sliding_and_static_friction(name):
    cond = CONDITIONS[name]
    speeds = [1.0, 5.0, 10.0, 20.0, 30.0]
    peaks = [peak_adhesion("polach", cond, V, N, F11) for V in speeds]
    assert all(a > b for a, b in itertools.pairwise(peaks)), "falls with speed"
    for V, peak in zip(speeds, peaks, strict=True):
        assert cond.mu(V) * cond.kS < peak < cond.mu0


def test_no_load_no_adhesion():
    assert peak_adhesion("polach", CONDITIONS["wet"], 10.0, 0.0, F11) == 0.0
