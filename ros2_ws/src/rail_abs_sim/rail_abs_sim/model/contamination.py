"""Contaminated rail that the wheels clean (docs/model.md section 4.2).

A zone from `start` to `end` (m along the track) holds a degraded condition on each rail, in
cells of length L. Each wheel over a cell with cleaning on dissipates the power
    P = |F_t| w                                            # eq (C1)
(its tangential creep force times its slip speed) in the contact strip of width b; over a
sub-step h the cell's mean specific energy grows by
    dE = P h / (b L)                                       # eq (C2)
so that a wheel crossing the whole cell at speed V leaves P / (b V) (J/m^2) in it. The cell's
friction coefficient moves from the degraded mu0_d toward the recovered mu0_r as E grows,
    lambda(E) = 1 - exp(-E / E_c)                          # eq (C3)
    mu0(E) = mu0_d + lambda(E) (mu0_r - mu0_d)             # eq (C4)
and Polach's falling friction with slip speed applies on top with the degraded condition's
A, B, kA and kS: mu(w) = mu0(E) ((1 - A) exp(-B w) + A). The weighting (C3)-(C4) follows the
structure of Allotta, Meli, Ridolfi and Rindi (Tribology International 69, 2014), in which
the energy dissipated in large sliding cleans the contact and lambda of it blends the degraded
and the recovered friction; there it is a function of the present contact's dissipation. Here
the energy is kept in cells along the rail, so that a wheel cleans the rail for the wheels
behind it. E_c, b and the cell length are this project's own values (docs/model.md).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from rail_abs_sim.model import kernel
from rail_abs_sim.model.adhesion import AdhesionCondition
from rail_abs_sim.model.errors import ParameterError

RAILS = ("left", "right")
MAX_WHEELS = 64  # wheels a Contamination tracks by default (Scenario gives the vehicle's)
cleaned_mu0 = kernel.cleaned_mu0  # eqs (C3)-(C4)


@dataclass(frozen=True)
class Zone:
    """A contaminated stretch of both rails: start <= s < end (m)."""

    start: float  # (m)
    end: float  # (m)
    level: str  # the degraded condition's name
    cleaning: bool = True  # the wheels clean it (False: it stays at the level)
    recovered: str = ""  # the clean condition; "" the scenario's base condition


@dataclass(frozen=True)
class CleaningParams:
    """The cleaning law's constants (this project's own values, docs/model.md section 4.2)."""

    cell: float = 0.2  # cell length L (m)
    energy_scale: float = 1.0e6  # E_c: specific energy that cleans 1 - 1/e of the way (J/m^2)
    contact_width: float = 0.012  # b: the contact strip's width across the rail (m)

    def __post_init__(self) -> None:
        checks = (
            ("cell", self.cell, 1e-3 <= self.cell <= 100.0, "1e-3 <= cell <= 100 m"),
            ("energy_scale", self.energy_scale, self.energy_scale > 0.0, "> 0 J/m^2"),
            ("contact_width", self.contact_width, 1e-4 <= self.contact_width <= 0.1,
             "1e-4 <= contact_width <= 0.1 m"),
        )  # fmt: skip
        for name, value, ok, allowed in checks:
            if not (math.isfinite(value) and ok):
                raise ParameterError(f"adhesion.contamination.{name}", value, allowed)


class Contamination:
    """The zones' cells on both rails and the energy each has taken, in the kernel's flat
    arrays (the kernel's: ZONES, ENERGY, MU0 and each wheel's OWN), which the plant advances."""

    def __init__(
        self,
        zones: Sequence[Zone],
        conditions: Mapping[str, AdhesionCondition],
        base: str,
        params: CleaningParams,
        wheels: int = MAX_WHEELS,
    ) -> None:
        self.zones = tuple(sorted(zones, key=lambda z: z.start))
        self.params = params
        for before, after in itertools.pairwise(self.zones):
            if after.start < before.end:
                allowed = f"zones apart: from >= {before.end}"
                raise ParameterError("adhesion.contamination.zones", after.start, allowed)
        self.levels = [conditions[z.level] for z in self.zones]
        recovered = [conditions[z.recovered or base].mu0 for z in self.zones]
        for zone, level, mu0_r in zip(self.zones, self.levels, recovered, strict=True):
            if mu0_r < level.mu0:
                msg = f"a recovered mu0 >= the level's {level.mu0}"
                raise ParameterError("adhesion.contamination.zones.recovered", zone.recovered, msg)
        self._cells = [
            max(1, math.ceil((z.end - z.start) / params.cell - 1e-9)) for z in self.zones
        ]
        self.ZONES = np.zeros((len(self.zones), 8))
        offset = 0
        for i, (z, level, mu0_r, n) in enumerate(
            zip(self.zones, self.levels, recovered, self._cells, strict=True)
        ):
            self.ZONES[i] = (z.start, z.end, -1, z.cleaning, level.mu0, mu0_r, n, offset)
            offset += 2 * n
        self.ENERGY = np.zeros(offset)  # per zone, then rail (0 left, 1 right), cell (J/m^2)
        self.MU0 = np.repeat(self.ZONES[:, kernel.Z_MU0_D], 2 * np.array(self._cells, int))
        # each wheel's (zone, cell, energy it left there) of the cell it is in (J/m^2)
        self.OWN = np.zeros((wheels, 3))
        self.OWN[:, 0] = -1.0

    @property
    def energy(self) -> list[list[np.ndarray]]:
        """Energy per zone, then per rail, then per cell (J/m^2): views of the cells."""
        return [
            [self._row(self.ENERGY, z, rail) for rail in (0, 1)] for z in range(len(self.zones))
        ]

    def _row(self, values: np.ndarray, zone: int, rail: int) -> np.ndarray:
        start = kernel.cell_index(self.ZONES, zone, rail, 0)
        return values[start : start + self._cells[zone]]

    def locate(self, s: float) -> tuple[int, int]:
        """(zone, cell) of position s (m); zone -1 outside every zone."""
        if not self.zones:
            return -1, 0
        return kernel.locate(self.ZONES, self.params.cell, s)

    def mu0(self, zone: int, rail: int, cell: int) -> float:
        """The cell's present mu0, after every wheel so far (-)."""
        return float(self.MU0[kernel.cell_index(self.ZONES, zone, rail, cell)])

    def seen_mu0(self, wheel: int, zone: int, rail: int, cell: int) -> float:
        """The mu0 a wheel (any index, one per wheel) meets in the cell: as the wheels before it
        left it, without what it has cleaned there itself, which lies behind its contact."""
        return kernel.seen_mu0(
            self.ZONES, self.ENERGY, self.MU0, self.OWN, self.params.energy_scale, wheel, zone,
            rail, cell,
        )  # fmt: skip

    def scale(self, wheel: int, zone: int, rail: int, cell: int) -> float:
        """seen_mu0 over the level's mu0: the factor on the level's mu(w) (-)."""
        return self.seen_mu0(wheel, zone, rail, cell) / self.levels[zone].mu0

    def deposit(self, wheel: int, zone: int, rail: int, cell: int, power: float, h: float) -> None:
        """A wheel dissipating `power` (W) over the cell for h (s), eqs (C2)-(C4)."""
        p = self.params
        kernel.deposit(
            self.ZONES, self.ENERGY, self.MU0, self.OWN, p.cell, p.contact_width,
            p.energy_scale, wheel, zone, rail, cell, power, h,
        )  # fmt: skip

    def profile(self, zone: int, rail: int) -> tuple[list[float], list[float]]:
        """(cell centres in m, mu0 per cell) of one zone and rail."""
        z, n = self.zones[zone], self._cells[zone]
        centres = [z.start + (j + 0.5) * self.params.cell for j in range(n)]
        return [min(c, z.end) for c in centres], self._row(self.MU0, zone, rail).tolist()


def intermittent(start: float, end: float, patch: float, gap: float) -> list[tuple[float, float]]:
    """(start, end) of patches `patch` long, `gap` apart, from start to end (m)."""
    out, s = [], start
    while s < end:
        out.append((s, min(s + patch, end)))
        s += patch + gap
    return out
