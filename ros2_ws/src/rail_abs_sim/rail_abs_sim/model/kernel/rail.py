"""The track and the adhesion along it, and the contaminated rail's cells that the wheels clean
(docs/model.md, sections 4.2 and 9)."""

from __future__ import annotations

import math

import numpy as np

from .forces import pymin
from .jit import jit
from .layout import *  # noqa: F403  (the arrays' names, used throughout)

# ------------------------------------------------------------------ track and adhesion


@jit
def segment_index(starts: np.ndarray, s: float) -> int:
    """bisect_right(starts, s) - 1, at least 0."""
    lo, hi = 0, starts.shape[0]
    while lo < hi:
        mid = (lo + hi) // 2
        if s < starts[mid]:
            hi = mid
        else:
            lo = mid + 1
    return lo - 1 if lo > 0 else 0


@jit
def track_at(TRACK: np.ndarray, s: float) -> tuple[float, float, float, float, float]:
    """(kappa, phi0, theta, dkappa/ds, dphi0/ds) at s (track.py's geometry)."""
    i = segment_index(TRACK[:, TR_START], s)
    seg = TRACK[i]
    if seg[TR_CLOTHOID] == 0.0 or s >= seg[TR_START] + seg[TR_LENGTH]:
        return seg[TR_KAPPA], seg[TR_CANT], seg[TR_GRADIENT], 0.0, 0.0
    dk = (seg[TR_KAPPA] - seg[TR_K0]) / seg[TR_LENGTH]
    dc = (seg[TR_CANT] - seg[TR_C0]) / seg[TR_LENGTH]
    x = s - seg[TR_START]
    return seg[TR_K0] + dk * x, seg[TR_C0] + dc * x, seg[TR_GRADIENT], dk, dc


@jit
def condition_at(base: int, ALONG: np.ndarray, IN_TIME: np.ndarray, s: float, t: float) -> int:
    """The adhesion map's condition (a COND row) at position s and time t: a time window beats
    a track patch, which beats the base condition."""
    for j in range(IN_TIME.shape[0]):
        if IN_TIME[j, 0] <= t < IN_TIME[j, 1]:
            return int(IN_TIME[j, 2])
    for j in range(ALONG.shape[0]):
        if ALONG[j, 0] <= s < ALONG[j, 1]:
            return int(ALONG[j, 2])
    return base


# ------------------------------------------------------------------ contaminated rail


@jit
def cleaned_mu0(energy: float, mu0_d: float, mu0_r: float, energy_scale: float) -> float:
    """mu0 of a cell that has taken `energy` (J/m^2), eqs (C3)-(C4)."""
    weight = 1.0 - math.exp(-energy / energy_scale)  # eq (C3)
    return mu0_d + weight * (mu0_r - mu0_d)  # eq (C4)


@jit
def locate(ZONES: np.ndarray, cell_length: float, s: float) -> tuple[int, int]:
    """(zone, cell) of position s (m); zone -1 outside every zone."""
    n = ZONES.shape[0]
    lo, hi = 0, n
    while lo < hi:
        mid = (lo + hi) // 2
        if s < ZONES[mid, Z_START]:
            hi = mid
        else:
            lo = mid + 1
    i = lo - 1
    if i < 0 or s >= ZONES[i, Z_END]:
        return -1, 0
    cell = int((s - ZONES[i, Z_START]) / cell_length)
    return i, min(cell, int(ZONES[i, Z_CELLS]) - 1)


@jit
def cell_index(ZONES: np.ndarray, zone: int, rail: int, cell: int) -> int:
    """Where a zone's rail's cell lies in ENERGY and MU0."""
    return int(ZONES[zone, Z_OFFSET]) + rail * int(ZONES[zone, Z_CELLS]) + cell


@jit
def seen_mu0(
    ZONES: np.ndarray, ENERGY: np.ndarray, MU0: np.ndarray, OWN: np.ndarray,
    energy_scale: float, wheel: int, zone: int, rail: int, cell: int,
) -> float:  # fmt: skip
    """The mu0 a wheel meets in the cell: as the wheels before it left it, without what it has
    cleaned there itself, which lies behind its contact."""
    j = cell_index(ZONES, zone, rail, cell)
    own = OWN[wheel]
    if own[0] != zone or own[1] != cell or own[2] == 0.0:
        return MU0[j]
    return cleaned_mu0(ENERGY[j] - own[2], ZONES[zone, Z_MU0_D], ZONES[zone, Z_MU0_R], energy_scale)


@jit
def deposit(
    ZONES: np.ndarray, ENERGY: np.ndarray, MU0: np.ndarray, OWN: np.ndarray, cell_len: float,
    width: float, energy_scale: float, wheel: int, zone: int, rail: int, cell: int,
    power: float, h: float,
) -> None:  # fmt: skip
    """A wheel dissipating `power` (W) over the cell for h (s), eqs (C2)-(C4)."""
    if ZONES[zone, Z_CLEANING] == 0.0 or power <= 0.0:
        return
    length = pymin(cell_len, ZONES[zone, Z_END] - ZONES[zone, Z_START] - cell * cell_len)
    added = power * h / (width * length)  # eq (C2)
    own = OWN[wheel]
    before = own[2] if own[0] == zone and own[1] == cell else 0.0
    own[0], own[1], own[2] = zone, cell, before + added
    j = cell_index(ZONES, zone, rail, cell)
    ENERGY[j] += added
    MU0[j] = cleaned_mu0(ENERGY[j], ZONES[zone, Z_MU0_D], ZONES[zone, Z_MU0_R], energy_scale)
