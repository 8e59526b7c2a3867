"""docker/compose.yaml cannot run here (no engine): check each service names a real executable,
that the plant starts once the other nodes are healthy, and what the healthcheck tells."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import time
from pathlib import Path

import pytest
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


# ------------------------------------------------------------------ start order and health

DOCKERFILE = REPO / "docker" / "Dockerfile"
HEALTHCHECK = REPO / "docker" / "healthcheck.sh"
ENTRYPOINT = REPO / "docker" / "entrypoint.sh"
WAITING_CONDITIONS = ("service_healthy", "service_completed_successfully")
TRIVIAL = {"true", "/bin/true", "/usr/bin/true", ":", "exit 0", "echo ok", "none"}
FREE_DOMAIN = 101  # outside the domains a runner takes by itself (rail_abs_sim.domain)


def installed_files() -> dict[str, str]:
    """Image path: repository path of each file the Dockerfile copies to an absolute path."""
    installed = {}
    for raw in DOCKERFILE.read_text().splitlines():
        words = [w for w in raw.split() if not w.startswith("--")]
        if len(words) == 3 and words[0].upper() == "COPY" and words[2].startswith("/"):
            installed[words[2]] = words[1]
    return installed


def health_command(service: dict) -> list[str]:
    """The healthcheck's command as words (CMD or CMD-SHELL or a string); [] when there is none."""
    check = service.get("healthcheck") or {}
    if check.get("disable"):
        return []
    test = check.get("test", [])
    if isinstance(test, str):
        return test.split()
    if not test or test[0] == "NONE":
        return []
    if test[0] == "CMD-SHELL":
        return " ".join(test[1:]).split()
    return list(test[1:]) if test[0] == "CMD" else list(test)


def seconds(duration: str | int | float) -> float:
    """A compose duration (1s, 500ms, 1m30s) in seconds."""
    if isinstance(duration, int | float):
        return float(duration)
    units = {"h": 3600.0, "m": 60.0, "s": 1.0, "ms": 1e-3, "us": 1e-6}
    parts = re.findall(r"([\d.]+)(ms|us|h|m|s)", duration)
    assert parts and "".join(a + b for a, b in parts) == duration, f"bad duration {duration!r}"
    return sum(float(value) * units[unit] for value, unit in parts)


def test_every_dependency_waits_for_a_condition():
    """No service starts on a peer that is merely started: each depends_on names the
    condition, one that waits for the peer to be ready (or to have done its work)."""
    for name, service in services().items():
        depends = service.get("depends_on", {})
        assert isinstance(depends, dict), f"service {name}: depends_on without conditions"
        for peer, spec in depends.items():
            assert peer in services(), f"service {name}: depends on unknown {peer}"
            condition = (spec or {}).get("condition")
            assert condition in WAITING_CONDITIONS, f"service {name} -> {peer}: {condition}"


def test_the_plant_starts_when_the_other_nodes_are_healthy():
    depends = services()["plant"].get("depends_on", {})
    assert isinstance(depends, dict), "the plant's depends_on names no condition"
    for peer in ("recorder", "controller", "driver"):
        assert (depends.get(peer) or {}).get("condition") == "service_healthy", peer


def test_every_service_waited_for_has_a_real_healthcheck():
    installed = installed_files()
    for name, service in services().items():
        for peer, spec in (service.get("depends_on") or {}).items():
            if (spec or {}).get("condition") != "service_healthy":
                continue
            command = health_command(services()[peer])
            assert command, f"service {peer} (waited for by {name}) has no healthcheck"
            text = " ".join(command)
            assert text.lower() not in TRIVIAL and not text.startswith(("true ", "exit 0")), (
                f"service {peer}: healthcheck {text!r} tells nothing"
            )
            assert command[0] in installed, f"service {peer}: {command[0]} is not in the image"
            source = REPO / installed[command[0]]
            assert source == HEALTHCHECK, f"service {peer}: {command[0]} is not the node check"
            check = services()[peer]["healthcheck"]
            assert seconds(check.get("interval", "30s")) <= 2.0, (
                f"service {peer}: checked every {check.get('interval', '30s')}, so the plant "
                "would start long after the node is up"
            )


def test_the_run_folder_is_the_users_own():
    """The nodes are not root: the bag goes to the bind-mounted ./runs, which compose must not
    create (Docker would make it root's, unwritable for them)."""
    for name, service in services().items():
        mounts = [v for v in service.get("volumes", []) if isinstance(v, dict)]
        runs = [m for m in mounts if m.get("target") == "/rail-abs/runs"]
        assert runs, f"service {name}: ./runs is not mounted with the long syntax"
        assert runs[0]["type"] == "bind" and runs[0]["source"] == "../runs", name
        assert runs[0].get("bind", {}).get("create_host_path") is False, (
            f"service {name}: Docker would create a missing ./runs, owned by root"
        )
    bag = [a for a in services()["recorder"]["command"] if a.startswith("bag:=")]
    assert bag and bag[0].removeprefix("bag:=").startswith("runs/"), bag


# The healthcheck itself: a fake node (a process that binds a UDP port, as a DDS participant
# binds its domain's) started through the entrypoint, which writes its pid and execs it.
FAKE_NODE = """
import socket, sys, time
first, last = int(sys.argv[1]), int(sys.argv[2])
for port in range(first, last + 1):
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        sock.bind(("0.0.0.0", port))
        break
    except OSError:
        sock.close()
else:
    sys.exit("no free port")
print(port, flush=True)
time.sleep(60)
"""

needs_proc = pytest.mark.skipif(
    not Path("/proc/net/udp").exists(), reason="the healthcheck reads Linux's /proc/net/udp"
)


def domain_range(domain: int) -> tuple[int, int]:
    first = 7400 + 250 * domain
    return first, first + 249


def health(pidfile: Path, domain: int = FREE_DOMAIN) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "ROS_DOMAIN_ID": str(domain), "RAIL_ABS_NODE_PIDFILE": str(pidfile)}
    return subprocess.run(
        ["bash", str(HEALTHCHECK)], check=False, env=env, capture_output=True, text=True, timeout=30
    )


def start_through_entrypoint(tmp_path: Path, argv: list[str]) -> tuple[subprocess.Popen, Path]:
    """argv run by docker/entrypoint.sh, its /rail-abs/env.sh replaced by an empty file."""
    (tmp_path / "env.sh").write_text("")
    entrypoint = tmp_path / "entrypoint.sh"
    entrypoint.write_text(
        ENTRYPOINT.read_text().replace("/rail-abs/env.sh", str(tmp_path / "env.sh"))
    )
    pidfile = tmp_path / "node.pid"
    env = {**os.environ, "RAIL_ABS_NODE_PIDFILE": str(pidfile)}
    process = subprocess.Popen(
        ["bash", str(entrypoint), *argv], env=env, stdout=subprocess.PIPE, text=True
    )
    return process, pidfile


@needs_proc
def test_healthcheck_is_healthy_once_the_node_has_bound_a_port_of_its_domain(tmp_path):
    first, last = domain_range(FREE_DOMAIN)
    process, pidfile = start_through_entrypoint(
        tmp_path, [sys.executable, "-c", FAKE_NODE, str(first), str(last)]
    )
    try:
        port = int(process.stdout.readline())
        assert pidfile.read_text().strip() == str(process.pid), "the pid file names the node"
        result = health(pidfile)
        assert result.returncode == 0, result.stderr
        other = health(pidfile, FREE_DOMAIN - 1)  # the node is in another domain than this one
        assert other.returncode == 1, other.stderr
        assert f"has not joined ROS domain {FREE_DOMAIN - 1}" in other.stderr
        assert first <= port <= last
    finally:
        process.kill()
        process.wait()
    gone = health(pidfile)
    assert gone.returncode == 1 and "is not running" in gone.stderr, gone.stderr


@needs_proc
def test_healthcheck_is_unhealthy_while_the_node_has_not_joined(tmp_path):
    missing = health(tmp_path / "none.pid")
    assert missing.returncode == 1 and "missing" in missing.stderr, missing.stderr
    first, _last = domain_range(FREE_DOMAIN)
    cases = {  # a node still starting (no socket yet), one with a socket outside the domain's ports
        "starting": ["sleep", "60"],
        "elsewhere": [sys.executable, "-c", FAKE_NODE, str(first - 50), str(first - 1)],
    }
    for case, argv in cases.items():
        (tmp_path / case).mkdir()
        process, pidfile = start_through_entrypoint(tmp_path / case, argv)
        try:
            if case == "elsewhere":
                assert int(process.stdout.readline()) < first
            deadline = time.monotonic() + 10
            while not (pidfile.exists() and pidfile.read_text().strip()):
                assert time.monotonic() < deadline, "the entrypoint wrote no pid file"
                time.sleep(0.01)
            result = health(pidfile)
            assert result.returncode == 1, f"{case}: healthy without a port of the domain"
            assert f"has not joined ROS domain {FREE_DOMAIN}" in result.stderr, result.stderr
        finally:
            process.kill()
            process.wait()
