"""Sweeps and batteries refuse what they cannot run, before anything starts: a malformed
scheduler address; the store they resume from is checked, case file by case file."""

from __future__ import annotations

import json

import pandas as pd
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


DAMAGES = ["{}", '{"stopping_distance": 1.0}', "[1, 2]", '"hello"', "42", "{cut sho"]


def test_a_damaged_store_is_recomputed_and_counted(tmp_path, capsys):
    """Case files that are no valid record (empty, a bare row, not a mapping, cut short, another
    case's, another code's) are computed again, named in the summary line, and the table is the
    undisturbed one; the valid files are reused."""
    spec = write_sweep(tmp_path, SMALL)
    out = tmp_path / "out"
    assert sweep_cli.main([str(spec), "--out", str(out), "--serial", "--quiet"]) == 0
    undisturbed = pd.read_parquet(out / "results.parquet")
    files = sorted((out / "cases").glob("*.json"))
    for path, text in zip(files, DAMAGES, strict=False):
        path.write_text(text)
    records = [json.loads(p.read_text()) for p in files[len(DAMAGES) :][:3]]
    swapped, old_code, wrong_tag = records
    swapped["key"] = "0" * 24
    old_code["code"] = "0" * 16
    wrong_tag["tag"] = "graph"
    for path, record in zip(files[len(DAMAGES) :], records, strict=False):
        path.write_text(json.dumps(record))
    capsys.readouterr()
    assert sweep_cli.main([str(spec), "--out", str(out), "--serial", "--quiet"]) == 0
    err = capsys.readouterr().err
    assert "12 cases, 9 computed now, 0 failed" in err
    assert "9 stored case file(s) were not valid records and were computed again" in err
    again = pd.read_parquet(out / "results.parquet")
    columns = [c for c in again.columns if c != "wall_time"]
    pd.testing.assert_frame_equal(again[columns], undisturbed[columns], check_exact=True)
    for path in files:
        record = json.loads(path.read_text())
        assert record["key"] == path.stem and set(record) == {"key", "code", "tag", "row"}
