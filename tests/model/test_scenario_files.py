"""Scenario files: whatever the file holds, load_scenario answers a Scenario or a ScenarioError
that names the file or the field, the value and what is allowed; never another exception."""

from __future__ import annotations

import copy
import json
from pathlib import Path
from typing import Any

import pytest
import yaml

from rail_abs_sim.model.errors import ScenarioError
from rail_abs_sim.model.scenario import MAX_SCENARIO_BYTES, load_scenario

from .conftest import BASE, SCENARIOS


def _write(tmp_path: Path, text: str | bytes, name: str = "scenario.yaml") -> Path:
    path = tmp_path / name
    if isinstance(text, str):
        path.write_text(text, encoding="utf-8")
    else:
        path.write_bytes(text)
    return path


def _yaml(document: Any) -> str:
    return yaml.safe_dump(document, sort_keys=False)


def _refused(path: Path) -> ScenarioError:
    with pytest.raises(ScenarioError) as err:
        load_scenario(path)
    assert isinstance(err.value, ValueError) and "allowed" in str(err.value)
    return err.value


def test_a_file_that_is_not_utf8_names_the_file_and_the_offset(tmp_path: Path) -> None:
    path = _write(tmp_path, b"name: caf\xe9\ndescription: x\n")
    err = _refused(path)
    assert err.field == "<file>" and str(path) in str(err)
    assert "not UTF-8" in str(err) and "byte 0xe9 at byte offset 9" in str(err)


@pytest.mark.parametrize(
    ("text", "key", "lines"),
    [
        ("name: a\ndescription: x\nname: b\n", "'name'", (1, 3)),
        ("name: a\ninitial:\n  speed: 10.0\n  lateral: steady\n  speed: 22.2\n", "'speed'", (3, 5)),
        ("name: a\ninitial: {speed: 1.0, speed: 2.0}\n", "'speed'", (2, 2)),
    ],
)
def test_a_duplicate_key_is_refused_naming_the_key_and_both_lines(
    tmp_path: Path, text: str, key: str, lines: tuple[int, int]
) -> None:
    err = _refused(_write(tmp_path, text))
    assert err.field == "<file>"
    assert f"key {key} is at line {lines[0]} and again at line {lines[1]}" in str(err)


def test_a_merge_key_may_be_overridden(tmp_path: Path) -> None:
    """'<<' merges are not duplicates: an explicit key beats a merged one, as YAML says."""
    merged = "name: m\ninitial:\n  <<: {speed: 5.0, lateral: steady}\n  speed: 7.0\n"
    rest = {k: v for k, v in BASE.items() if k not in ("name", "initial")}
    assert load_scenario(_write(tmp_path, merged + _yaml(rest))).v0 == 7.0


NUMERIC_FIELDS = [
    ("initial", "speed", "initial.speed"),
    ("driver", "p_full_service", "driver.p_full_service"),
    ("control", "dt", "control.dt"),
    ("end", "t_max", "end.t_max"),
]


@pytest.mark.parametrize(("section", "key", "field"), NUMERIC_FIELDS)
@pytest.mark.parametrize("value", ["22.2", "3.0e5", True, [1.0]])
def test_a_number_must_be_a_yaml_number(
    tmp_path: Path, section: str, key: str, field: str, value: Any
) -> None:
    document = copy.deepcopy(BASE)
    document[section][key] = "VALUE"
    text = _yaml(document).replace("VALUE", json.dumps(value))  # "22.2": a quoted string
    err = _refused(_write(tmp_path, text))
    assert err.field == field and err.value == value
    assert repr(value) in str(err) and "a YAML number (int or float, not a string" in str(err)


WRONG_KINDS: list[tuple[str, Any, str]] = [
    ("track", {"segments": [{"kind": "straight", "length": "100"}]}, "track.segments[0].length"),
    (
        "adhesion",
        {"condition": "wet", "in_time": [{"from": "1", "to": 2, "condition": "low"}]},
        "adhesion.in_time[0].from",
    ),
    (
        "controller",
        {"name": "bang_bang", "params": {"threshold": "0.18"}},
        "controller.params.threshold",
    ),
    ("vehicle", {"overrides": {"pad_area": "0.02"}}, "vehicle.overrides.pad_area"),
    ("vehicle", {"overrides": {"solid_axle": 1}}, "vehicle.overrides.solid_axle"),
    ("vehicle", {"preset": ["paper"]}, "vehicle.preset"),
    ("sensors", {"noise_std": "0.1"}, "sensors.noise_std"),
    ("sensors", {"seed": 1.5}, "sensors.seed"),
    ("sensors", {"seed": -1}, "sensors.seed"),
    ("sensors", {"ground_speed": "yes"}, "sensors.ground_speed"),
    ("description", 12, "description"),
    ("adhesion", {"conditions": {1: {"mu0": 0.2}}}, "adhesion.conditions.1"),
]


@pytest.mark.parametrize(("section", "value", "field"), WRONG_KINDS)
def test_every_field_has_its_kind(tmp_path: Path, section: str, value: Any, field: str) -> None:
    document = {**copy.deepcopy(BASE), section: value}
    err = _refused(_write(tmp_path, _yaml(document)))
    assert err.field == field


def test_exponents_without_a_dot_or_sign_read_as_numbers(tmp_path: Path) -> None:
    """3.0e5 and 1e-3 are floats in YAML 1.2 (PyYAML alone reads them as strings)."""
    text = _yaml(BASE).replace("300000.0", "3.0e5").replace("400000.0", "4e5")
    text = text.replace("dt: 0.001", "dt: 1e-3")
    assert "3.0e5" in text and "4e5" in text and "1e-3" in text
    scenario = load_scenario(_write(tmp_path, text))
    assert (scenario.p_full_service, scenario.p_emergency, scenario.dt) == (3.0e5, 4.0e5, 1e-3)


@pytest.mark.parametrize(
    "name",
    ["../../x", "/tmp/x", "a/b", ".hidden", "x..y", "-x", "with space", "tab\t", "é", "x" * 65],
)
def test_a_name_must_be_a_plain_file_name(tmp_path: Path, name: str) -> None:
    err = _refused(_write(tmp_path, _yaml({**BASE, "name": name})))
    assert err.field == "name" and repr(name) in str(err) and "no '..'" in str(err)


@pytest.mark.parametrize("name", ["paper", "run_1.v2-a", "1", "A" * 64])
def test_plain_names_are_accepted(tmp_path: Path, name: str) -> None:
    assert load_scenario(_write(tmp_path, _yaml({**BASE, "name": name}))).name == name


def test_a_file_over_the_size_limit_is_refused_before_it_is_read(tmp_path: Path) -> None:
    """A 10 MiB file (sparse: nothing to write) is refused from its size alone."""
    path = tmp_path / "huge.yaml"
    with path.open("wb") as stream:
        stream.truncate(10 * 2**20)
    err = _refused(path)
    assert err.field == "<file>" and str(path) in str(err)
    assert f"at most {MAX_SCENARIO_BYTES} bytes" in str(err) and f"{10 * 2**20} bytes" in str(err)


def test_the_size_limit_is_inclusive(tmp_path: Path) -> None:
    head = _yaml(BASE)
    padding = "#" * (MAX_SCENARIO_BYTES - len(head) - 1) + "\n"
    path = _write(tmp_path, head + padding)
    assert path.stat().st_size == MAX_SCENARIO_BYTES
    assert load_scenario(path).name == "test"
    path.write_text(head + "#" + padding)
    assert "at most" in str(_refused(path))


@pytest.mark.skipif(not Path("/dev/zero").exists(), reason="no /dev/zero")
def test_a_file_larger_than_it_claims_is_read_only_up_to_the_limit() -> None:
    """/dev/zero has size 0 and no end: the read stops at the limit + 1 byte."""
    err = _refused(Path("/dev/zero"))
    assert f"more than {MAX_SCENARIO_BYTES} bytes" in str(err)


BROKEN_FILES: dict[str, str] = {
    "syntax": "name: [unclosed\n",
    "top_level_list": "- 1\n- 2\n",
    "top_level_scalar": "just text\n",
    "empty": "",
    "two_documents": "name: a\n---\nname: b\n",
    "python_tag": "!!python/object/apply:os.system ['true']\n",
    "tab_indent": "name: a\ninitial:\n\tspeed: 1\n",
    "control_character": "name: a\x07\n",
    "deep_nesting": "name: " + "[" * 20_000 + "]" * 20_000 + "\n",
    "mixed_key_types": "name: a\n1: x\nb: y\n",
    "unhashable_key": "? [a, b]\n: 1\n",
    "bad_float": "name: a\ninitial: {speed: 1.5e}\n",
    "alias_bomb": "name: [&a [1,1,1,1,1,1,1,1,1], "
    + ", ".join(f"&{chr(98 + i)} [" + ", ".join([f"*{chr(97 + i)}"] * 9) + "]" for i in range(8))
    + "]\n",
}


@pytest.mark.parametrize("kind", sorted(BROKEN_FILES))
def test_a_broken_file_gives_a_scenario_error(tmp_path: Path, kind: str) -> None:
    err = _refused(_write(tmp_path, BROKEN_FILES[kind]))
    assert len(str(err)) < 2000  # the alias bomb's value alone would have 387 million elements


def test_a_folder_or_a_missing_file_gives_a_scenario_error(tmp_path: Path) -> None:
    assert "not a folder" in str(_refused(tmp_path))
    assert str(tmp_path / "missing.yaml") in str(_refused(tmp_path / "missing.yaml"))


@pytest.mark.parametrize("path", sorted(SCENARIOS.glob("*.yaml")), ids=lambda p: p.stem)
def test_the_shipped_scenarios_still_load(path: Path) -> None:
    assert load_scenario(path).name == path.stem
