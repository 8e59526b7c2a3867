"""rail_abs_sim as setup.py installs it: each console script resolves to a callable, and each
file that setup.py ships exists and is what the nodes read (scenarios that load, a Fast DDS
profile that parses). No ROS graph is started: nothing is called but the scenario loader.

`colcon test` runs this file (pytest, from the package folder); so can
`python -m pytest ros2_ws/src/rail_abs_sim/test` with the workspace sourced.
"""

from __future__ import annotations

import contextlib
import runpy
import sys
import xml.etree.ElementTree as ET
from functools import cache
from importlib.metadata import EntryPoint
from pathlib import Path
from typing import Any
from unittest import mock

import pytest
import setuptools

PACKAGE = "rail_abs_sim"
PACKAGE_DIR = Path(__file__).resolve().parents[1]
FASTDDS_PROFILES = "{http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles}profiles"


@cache
def setup_arguments() -> dict[str, Any]:
    """The keyword arguments setup.py gives setup(), as colcon reads them (setup() replaced,
    run from the package folder, no build command: nothing is compiled)."""
    captured: dict[str, Any] = {}
    with (
        contextlib.chdir(PACKAGE_DIR),
        mock.patch.object(setuptools, "setup", lambda **kwargs: captured.update(kwargs)),
        mock.patch.object(sys, "argv", [str(PACKAGE_DIR / "setup.py")]),
    ):
        runpy.run_path(str(PACKAGE_DIR / "setup.py"), run_name="__main__")
    assert captured, "setup.py did not call setuptools.setup()"
    return captured


def console_scripts() -> list[str]:
    return setup_arguments()["entry_points"]["console_scripts"]


def shipped(destination: str) -> list[str]:
    """The source files setup.py installs under share/rail_abs_sim/<destination>."""
    return [
        source
        for dest, sources in setup_arguments()["data_files"]
        if dest == f"share/{PACKAGE}/{destination}"
        for source in sources
    ]


def test_setup_names_the_package_of_package_xml():
    name = ET.parse(PACKAGE_DIR / "package.xml").getroot().findtext("name")
    assert setup_arguments()["name"] == name == PACKAGE


@pytest.mark.parametrize("spec", console_scripts())
def test_console_script_resolves_to_a_callable(spec):
    name, _, value = (part.strip() for part in spec.partition("="))
    target = EntryPoint(name, value, "console_scripts").load()
    assert callable(target), f"console script {name} = {value}: {target!r} is not callable"


def test_console_script_names_are_unique():
    names = [spec.partition("=")[0].strip() for spec in console_scripts()]
    assert len(names) == len(set(names)), names


def test_every_data_file_exists():
    missing = [
        f"{dest}: {source}"
        for dest, sources in setup_arguments()["data_files"]
        for source in sources
        if not (PACKAGE_DIR / source).is_file()
    ]
    assert not missing, f"data_files of setup.py name missing files: {missing}"
    assert (PACKAGE_DIR / "resource" / PACKAGE).is_file(), "the ament index marker is missing"


def test_every_scenario_file_is_shipped_and_loads():
    """Each YAML file under scenarios/ is installed, and is a valid scenario."""
    from rail_abs_sim.model.scenario import load_scenario  # noqa: PLC0415 - after collection

    sources = shipped("scenarios")
    on_disk = sorted(p.relative_to(PACKAGE_DIR).as_posix() for p in PACKAGE_DIR.glob("scenarios/*"))
    assert sorted(sources) == on_disk, "every file under scenarios/ is shipped, and only those"
    assert "scenarios/paper.yaml" in sources  # the scenario the documentation starts with
    for source in sources:
        scenario = load_scenario(PACKAGE_DIR / source)
        assert scenario.name, f"{source}: a scenario without a name"


def test_the_fast_dds_profile_is_shipped_and_parses():
    """config/fastdds.xml, which the runner points FASTRTPS_DEFAULT_PROFILES_FILE at."""
    assert shipped("config") == ["config/fastdds.xml"]
    root = ET.parse(PACKAGE_DIR / "config" / "fastdds.xml").getroot()
    assert root.tag == FASTDDS_PROFILES, f"fastdds.xml: root {root.tag}, no Fast DDS profiles"
