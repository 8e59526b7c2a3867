"""docker/compose.yaml cannot run here (no engine): check each service names a real executable."""

from __future__ import annotations

import yaml

from support.ros_env import REPO

COMPOSE = REPO / "docker" / "compose.yaml"


def services() -> dict:
    return yaml.safe_load(COMPOSE.read_text())["services"]


def test_one_service_per_node():
    assert set(services()) == {"recorder", "controller", "driver", "plant"}


def test_each_service_command_names_an_installed_executable():
    for name, service in services().items():
        command = service["command"]
        exe = REPO / command[0]  # the image's WORKDIR is the repository root
        assert exe.exists(), f"service {name}: {command[0]} is not in the workspace"
        assert exe.parent.parent.name == "lib", f"service {name}: not a ros2 run location"
        assert command[1] == "--ros-args", f"service {name}: parameters must follow --ros-args"


def test_files_named_in_parameters_exist():
    for name, service in services().items():
        for arg in service["command"]:
            if arg.startswith("scenario:="):
                path = REPO / arg.removeprefix("scenario:=")
                assert path.exists(), f"service {name}: {path} missing"


def test_services_build_the_set_up_image():
    for name, service in services().items():
        assert service["build"]["dockerfile"] == "docker/Dockerfile", name
        assert service["environment"]["ROS_DOMAIN_ID"] == "42", name


def test_services_load_the_installed_fast_dds_profile():
    for name, service in services().items():
        profile = service["environment"]["FASTRTPS_DEFAULT_PROFILES_FILE"]
        assert profile.startswith("/rail-abs/"), f"service {name}: not in the image's WORKDIR"
        path = REPO / profile.removeprefix("/rail-abs/")
        assert path.is_file(), f"service {name}: {path} is not installed"
