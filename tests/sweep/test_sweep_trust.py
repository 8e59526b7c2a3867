"""Sweeps and batteries refuse what they cannot run, before anything starts: a malformed
scheduler address; the store they resume from is checked, case file by case file."""

from __future__ import annotations

import pytest

from rail_abs_sim.sweep import cli as sweep_cli
from rail_abs_sim.wsp_test import cli as wsp_cli

from .conftest import SMALL, write_sweep

BAD_SCHEDULERS = ["tcp://", ":notaport", "foo://x:1", "[::1", "tcp://h:99999", "inproc://x"]


@pytest.mark.parametrize("address", BAD_SCHEDULERS)
def test_a_malformed_scheduler_is_bad_input_before_connecting(tmp_path, capsys, address):
    spec = write_sweep(tmp_path, SMALL)
    out = tmp_path / "out"
    assert sweep_cli.main([str(spec), "--out", str(out), "--scheduler", address]) == 2
    assert wsp_cli.main(["--controller", "none", "--out", str(out), "--scheduler", address]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 2 and all(f"--scheduler = {address!r} is invalid" in x for x in lines)
    assert "tcp://HOST:8786" in lines[0]
    assert not out.exists()


@pytest.mark.parametrize("value", ["x", "0", "1e9", "nan"])
def test_a_bad_cluster_timeout_is_bad_input(tmp_path, capsys, monkeypatch, value):
    monkeypatch.setenv("RAIL_ABS_CLUSTER_TIMEOUT", value)
    spec = write_sweep(tmp_path, SMALL)
    assert sweep_cli.main([str(spec), "--out", str(tmp_path / "out")]) == 2
    assert f"RAIL_ABS_CLUSTER_TIMEOUT = {value!r} is invalid" in capsys.readouterr().err
