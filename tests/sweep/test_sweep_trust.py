"""Sweeps and batteries refuse what they cannot run, before anything starts: a malformed
scheduler address, more cases than the bound, unbounded generators, YAML aliases that expand
without end, an integer key; the store they resume from is checked, case file by case file."""

from __future__ import annotations

import itertools
import json
import shlex
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from rail_abs_sim import sweep
from rail_abs_sim.sweep import SweepError, load_sweep
from rail_abs_sim.sweep import cli as sweep_cli
from rail_abs_sim.sweep.spec import MAX_CASES, Grid, _design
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


def test_a_metric_no_row_holds_is_bad_input_with_the_nearest_names(tmp_path, capsys):
    spec = write_sweep(tmp_path, SMALL)
    out = tmp_path / "out"
    assert sweep_cli.main([str(spec), "--out", str(out), "--metric", "stoping_distance"]) == 2
    error = capsys.readouterr().err
    assert "--metric = 'stoping_distance' is invalid" in error
    assert "the nearest: stopping_distance" in error
    assert not out.exists()
    # a metric of another axle than the paper's one, and one of the coach's four
    with pytest.raises(SweepError, match="slide_time_max_axle_0"):
        sweep.run_spec(spec, metric="slide_time_max_axle_3")
    coach = write_sweep(tmp_path, {**SMALL, "base": "coach_emergency_160.yaml"}, "coach.yaml")
    argv = [str(coach), "--print-case", "0", "--metric", "slide_time_max_axle_3"]
    assert sweep_cli.main(argv) == 0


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


def test_a_ten_million_case_sweep_is_refused_before_a_case_is_built(tmp_path, capsys):
    doc = {**SMALL, "factors": {"initial.speed": {"from": 5.0, "to": 30.0, "count": 5000},
                                "sensors.seed": list(range(1000))}}  # fmt: skip
    spec = write_sweep(tmp_path, doc)  # x 2 controllers: 10^7 cases
    assert sweep_cli.main([str(spec), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "sweep field <cases> = 10000000 is invalid: allowed at most 10000 cases" in err
    assert "5000000 combinations x 2 controllers x 1 seeds" in err


def test_a_ten_thousand_case_sweep_is_checked_whole_and_max_cases_bounds_it(tmp_path, capsys):
    doc = {**SMALL, "factors": {"initial.speed": {"from": 5.0, "to": 30.0, "count": 50},
                                "sensors.seed": list(range(100))}}  # fmt: skip
    spec = write_sweep(tmp_path, doc)
    cases = load_sweep(spec).cases
    assert len(cases) == 10_000 and cases[-1].factors == {"initial.speed": 30.0, "sensors.seed": 99}
    assert cases[-1].document["initial"]["speed"] == 30.0
    assert sweep_cli.main([str(spec), "--out", str(tmp_path / "o"), "--max-cases", "9999"]) == 2
    assert "<cases> = 10000 is invalid: allowed at most 9999 cases" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("factor", "field"),
    [
        ({"from": 5.0, "to": 30.0, "count": 1_000_000_000_000}, "initial.speed.count"),
        ({"from": 5.0, "to": 30.0, "step": 1e-300}, "initial.speed.step"),
    ],
)
def test_a_numeric_generator_is_bounded(tmp_path, factor, field):
    spec = write_sweep(tmp_path, {**SMALL, "factors": {"initial.speed": factor}})
    with pytest.raises(SweepError, match=f"sweep field factors.{field} = .* (to|most) 10000 "):
        load_sweep(spec)


def test_a_random_design_on_a_huge_grid_draws_without_building_it():
    values = tuple(tuple(range(30)) for _ in range(7))  # 30^7 = 2.2e10 combinations
    grid = _design({"random": 5, "seed": 1}, values, MAX_CASES)
    assert len(grid) == 5 and all(len(c) == 7 for c in grid)
    small = ((1, 2, 3), ("a", "b"), (0.5, 0.25, 0.125, 0.0))
    assert list(Grid(small)) == list(itertools.product(*small))
    drawn = _design({"random": 7, "seed": 3}, small, MAX_CASES)
    chosen = np.random.default_rng(3).choice(24, size=7, replace=False)
    assert list(drawn) == [list(itertools.product(*small))[i] for i in sorted(chosen.tolist())]


def test_an_integer_top_level_key_is_named(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: s\n1: x\nbase: paper.yaml\n")
    assert sweep_cli.main([str(bad), "--out", str(tmp_path / "o")]) == 2
    programme = tmp_path / "programme.yaml"
    programme.write_text("name: p\n1: x\nbase: coach_emergency_160.yaml\ncases: []\n")
    args = ["--controller", "none", "--programme", str(programme), "--out", str(tmp_path / "w")]
    assert wsp_cli.main(args) == 2
    err = capsys.readouterr().err.splitlines()
    assert err[0].startswith("sweep: sweep field 1 = 'x' is invalid: allowed one of ['name'")
    assert err[1].startswith("wsp_test: programme field 1 = 'x' is invalid: allowed one of")


LAUGHS = "a: &a [lol, lol, lol, lol, lol, lol, lol, lol, lol]\n" + "".join(
    f"{b}: &{b} [{', '.join([f'*{a}'] * 9)}]\n" for a, b in zip("abcdefgh", "bcdefghi", strict=True)
)  # 9^9 = 387 million values in 600 bytes


@pytest.mark.parametrize("where", ["seeds", "programme"])
def test_a_billion_laughs_is_refused_as_it_is_read(tmp_path, capsys, where):
    path = tmp_path / "bomb.yaml"
    if where == "seeds":
        path.write_text(LAUGHS + "name: s\nbase: paper.yaml\nseeds: *i\n")
        assert sweep_cli.main([str(path), "--out", str(tmp_path / "o")]) == 2
    else:
        path.write_text(LAUGHS + "name: p\nbase: coach_emergency_160.yaml\ncases: *i\n")
        args = ["--controller", "none", "--programme", str(path), "--out", str(tmp_path / "w")]
        assert wsp_cli.main(args) == 2
    err = capsys.readouterr().err
    assert "at most 1000000 values with its aliases expanded" in err and len(err) < 1000


def test_an_output_folder_that_cannot_be_used_is_bad_input(tmp_path, capsys):
    spec = write_sweep(tmp_path, SMALL)
    a_file = tmp_path / "a_file"
    a_file.write_text("")
    for out, reason in ((a_file, "a folder (it is a file)"), (Path("/proc/rail-abs"), "written")):
        assert sweep_cli.main([str(spec), "--out", str(out)]) == 2
        assert wsp_cli.main(["--controller", "none", "--out", str(out)]) == 2
        err = capsys.readouterr().err.splitlines()
        assert all(f"--out = '{out}' is invalid" in line and reason in line for line in err)


def in_small_filesystem(folder: Path, size: str, script: str) -> subprocess.CompletedProcess:
    """script run by sh with a tmpfs of `size` mounted at folder, in a mount namespace of its
    own (unshare: no root needed); skipped where the system allows no such namespace."""
    folder.mkdir()
    mount = f"mount -t tmpfs -o size={size} tmpfs {folder} && {script}"
    argv = ["unshare", "--mount", "--map-root-user", "sh", "-c", mount]
    done = subprocess.run(argv, capture_output=True, text=True, timeout=600, check=False)
    if "unshare failed" in done.stderr or "mount:" in done.stderr:
        pytest.skip(f"no mount namespace here: {done.stderr.strip()}")
    return done


def test_a_read_only_output_folder_is_bad_input(tmp_path):
    spec = write_sweep(tmp_path, SMALL)
    mnt = tmp_path / "mnt"
    done = in_small_filesystem(
        mnt, "64k,ro", f"{shlex.join(sweep_command(str(spec), '--out', str(mnt / 'out')))}"
    )
    assert done.returncode == 2, done.stderr
    assert "(Read-only file system)" in done.stderr and "Traceback" not in done.stderr


def test_a_full_disk_ends_the_sweep_naming_the_path_and_leaves_no_truncated_table(tmp_path):
    """A 40 kB filesystem fills while the table is written: exit 3 and one sentence naming the
    file; the finished cases are whole files, and no results.parquet, whole or cut, is left."""
    spec = write_sweep(tmp_path, SMALL)
    mnt = tmp_path / "mnt"
    sweep = shlex.join(sweep_command(str(spec), "--out", str(mnt / "out"), "--serial", "--quiet"))
    look = f"cd {mnt / 'out'} && ls -a . cases && for f in cases/*; do cat $f; echo; done"
    done = in_small_filesystem(mnt, "40k", f"{sweep}; echo rc=$?; {look}")
    assert "rc=3" in done.stdout, done.stderr
    (line,) = done.stderr.strip().splitlines()
    assert line.startswith("sweep: cannot write ") and "No space left on device" in line
    assert "results.parquet" not in done.stdout and ".part" not in done.stdout
    records = [json.loads(x) for x in done.stdout.split("\n") if x.startswith('{"key"')]
    assert records and all(r["row"]["error"] == "" for r in records)


def sweep_command(*args: str) -> list[str]:
    return [sys.executable, "-m", "rail_abs_sim.sweep.cli", *args]


def test_a_factor_of_lists_runs_and_its_column_is_text(tmp_path):
    faults = [[], [{"axle": 0, "kind": "stuck", "time": 0.5}]]
    doc = {"name": "faults", "base": "paper.yaml", "controllers": ["bang_bang"],
           "factors": {"sensors.faults": faults, "control.dt": [0.01, 0.02],
                       "end.t_max": [1.0]}}  # fmt: skip
    spec = write_sweep(tmp_path, doc)
    result = sweep.run_spec(spec, tmp_path / "out", serial=True, metric="max_slip")
    frame = pd.read_parquet(tmp_path / "out" / "results.parquet")
    assert not frame["error"].astype(bool).any()
    texts = ["[]", '[{"axle": 0, "kind": "stuck", "time": 0.5}]']
    assert list(frame["sensors.faults"]) == [texts[0], texts[0], texts[1], texts[1]]
    assert (tmp_path / "out" / "heatmap_max_slip.png") in result.files
    assert frame["key"].nunique() == 4  # four scenarios, each run


def test_parameters_for_no_controller_are_refused(tmp_path, capsys):
    args = ["--controller", "none", "--params", "threshold=0.5", "--out", str(tmp_path / "o")]
    assert wsp_cli.main(args) == 2
    assert "--params = 'threshold=0.5' is invalid: allowed none with --controller none" in (
        capsys.readouterr().err
    )
