"""docs/controllers.md works as written: its example plugin package, taken from the document's
text, builds with colcon as an overlay on this workspace and runs the paper's stop through the
node graph; the document's own run_scenario and compare lines run as they stand; its controller
written as a ROS node of its own answers the plant in the graph the document starts by hand; and
its topic table shows the types and QoS the nodes use."""

from __future__ import annotations

import ast
import json
import os
import re
import shlex
import signal
import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from ament_index_python.packages import get_package_prefix

from rail_abs_controller.plugin_loader import GROUP
from rail_abs_controller.ros import qos_for
from rail_abs_sim import topics
from rail_abs_sim.bag import read_bag
from support.graph_run import explain
from support.ros_env import INSTALL, REPO, isolated_env

pytestmark = [pytest.mark.graph, pytest.mark.slow]

DOC = REPO / "docs" / "controllers.md"
PAPER = REPO / "ros2_ws" / "src" / "rail_abs_sim" / "scenarios" / "paper.yaml"
# a line `File: <path>` (the path may be in backticks) right before a fenced block: that file
FILE_BLOCK = re.compile(r"^File: `?([^`\n]+?)`?\n```[^\n]*\n(.*?)^```$", re.MULTILINE | re.DOTALL)
BASH_BLOCK = re.compile(r"^```bash\n(.*?)^```$", re.MULTILINE | re.DOTALL)
CODE_BLOCK = re.compile(r"^```(\w*)\n(.*?)^```$", re.MULTILINE | re.DOTALL)
TOPIC_ROW = re.compile(r"^\| `(rail/[^`]+)` \| ([^|]+) \| [^|]+ \| ([^|]+) \|$", re.MULTILINE)
# sources the project's environment (and an overlay, where given), then runs the arguments
IN_ENV = 'source "$1/env.sh" && shift && exec "$@"'
IN_OVERLAY = 'source "$1/env.sh" && source "$2/local_setup.bash" && shift 2 && exec "$@"'
BUILD_TIMEOUT = 600.0  # (s)
RUN_TIMEOUT = 300.0  # one run of the paper's stop through the graph, at most (s)
NODE_SCRIPT = "slip_node.py"  # the document's controller as a node of its own


def package_files() -> dict[str, str]:
    """The example package's files as the document gives them: path (relative to the overlay's
    src/) to text."""
    files = {path.strip(): text for path, text in FILE_BLOCK.findall(DOC.read_text())}
    assert files, f"{DOC} names no file (a line 'File: <path>' before a fenced block)"
    return files


def package_name(files: dict[str, str]) -> str:
    (xml,) = [path for path in files if path.endswith("/package.xml")]
    return xml.split("/")[0]


def entry_points(setup_py: str) -> dict[str, list[str]]:
    """The entry_points argument of the setup() call in setup.py's text."""
    for node in ast.walk(ast.parse(setup_py)):
        if isinstance(node, ast.Call) and getattr(node.func, "id", None) == "setup":
            for keyword in node.keywords:
                if keyword.arg == "entry_points":
                    return ast.literal_eval(keyword.value)
    raise AssertionError("setup.py calls setup() without entry_points")


def plugin_of(files: dict[str, str]) -> tuple[str, str]:
    """The plugin the package registers in the host's group: (name, module:Class)."""
    setup_py = files[f"{package_name(files)}/setup.py"]
    registered = entry_points(setup_py).get(GROUP, [])
    assert len(registered) == 1, f"setup.py registers {registered} in {GROUP}; expected one"
    name, _, target = (part.strip() for part in registered[0].partition("="))
    return name, target


def in_env(argv: list[str], overlay: Path | None = None, **kwargs) -> subprocess.CompletedProcess:
    """argv in bash, with env.sh sourced and, where given, the overlay's install/local_setup.bash
    on top, in an isolated ROS domain; the CompletedProcess."""
    if overlay is None:
        command = ["bash", "-c", IN_ENV, "bash", str(REPO), *argv]
    else:
        command = ["bash", "-c", IN_OVERLAY, "bash", str(REPO), str(overlay / "install"), *argv]
    kwargs.setdefault("env", isolated_env())
    return subprocess.run(command, capture_output=True, text=True, check=False, **kwargs)


@pytest.fixture(scope="module")
def overlay(tmp_path_factory) -> Path:
    """An overlay workspace with the document's package under src/, built by colcon as
    scripts/setup.sh builds the project's own workspace (no --symlink-install)."""
    root = tmp_path_factory.mktemp("overlay")
    for relative, text in package_files().items():
        path = root / "src" / relative
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    result = in_env(
        ["colcon", "build", "--base-paths", str(root / "src"), "--build-base", str(root / "build"),
         "--install-base", str(root / "install"), "--event-handlers", "console_cohesion-"],
        cwd=root, timeout=BUILD_TIMEOUT,
    )  # fmt: skip
    assert result.returncode == 0, f"colcon build failed:\n{result.stdout}\n{result.stderr}"
    assert (root / "install" / "local_setup.bash").is_file()
    return root


def run_scenario_argv(name: str, out: Path, domain_id: str) -> list[str]:
    return [
        "run_scenario", str(PAPER), "--controller", name, "--dt", "0.01", "--out", str(out),
        "--domain-id", domain_id, "--quiet",
    ]  # fmt: skip


def test_the_document_gives_a_whole_ament_python_package():
    files = package_files()
    package = package_name(files)
    for part in ("package.xml", "setup.py", "setup.cfg", f"resource/{package}"):
        assert f"{package}/{part}" in files, f"no File: {package}/{part} in {DOC}"
    xml = ET.fromstring(files[f"{package}/package.xml"].encode())
    assert xml.get("format") == "3"
    assert xml.findtext("name") == package
    assert xml.findtext("export/build_type") == "ament_python"
    depends = {d.text for tag in ("depend", "exec_depend") for d in xml.iter(tag)}
    # every package of this workspace the modules import is a dependency
    installed = {p.name for p in INSTALL.iterdir() if p.is_dir()}
    imported = {
        (alias.name if isinstance(node, ast.Import) else node.module or "").split(".")[0]
        for path, text in files.items()
        if path.endswith(".py") and not path.endswith("setup.py")
        for node in ast.walk(ast.parse(text))
        if isinstance(node, (ast.Import, ast.ImportFrom))
        for alias in node.names
    }
    assert imported & installed <= depends, f"imports {imported & installed}, depends {depends}"
    assert "rail_abs_controller" in depends
    for depend in depends:  # each resolves in the underlay's ament index
        get_package_prefix(depend)
    name, target = plugin_of(files)
    module, _, cls = target.partition(":")
    source = files[f"{package}/{module.replace('.', '/')}.py"]
    assert f"class {cls}(Controller)" in source
    assert f'NAME = "{name}"' in source, "the class's NAME should be its entry-point name"
    assert f"install_scripts=$base/lib/{package}" in files[f"{package}/setup.cfg"]


def test_the_package_builds_as_an_overlay_and_registers_its_plugin(overlay):
    files = package_files()
    package, (name, _) = package_name(files), plugin_of(files)
    marker = overlay / "install" / package / "share" / "ament_index" / "resource_index"
    assert (marker / "packages" / package).is_file()
    listed = in_env(
        ["python", "-c", "from rail_abs_controller import plugin_loader; "
         "print(plugin_loader.available())"],
        overlay, timeout=60.0,
    )  # fmt: skip
    assert listed.returncode == 0, listed.stderr
    assert repr(name) in listed.stdout, listed.stdout


def test_the_plugin_runs_the_papers_stop_through_the_graph(overlay, tmp_path):
    name, _ = plugin_of(package_files())
    out = tmp_path / "run"
    env = isolated_env()
    result = in_env(
        run_scenario_argv(name, out, env["ROS_DOMAIN_ID"]), overlay, env=env, timeout=RUN_TIMEOUT
    )
    assert result.returncode == 0, result.stderr + explain(out)
    assert (out / "bag" / "metadata.yaml").is_file()
    assert list((out / "bag").glob("*.mcap"))
    assert (out / "summary.md").is_file()
    summary = json.loads((out / "summary.json").read_text())
    assert summary["fallbacks"] == [], summary["fallbacks"]
    assert f"controller plugin {name!r}" in (out / "logs" / "controller.log").read_text()
    bag = read_bag(out / "bag")
    status = bag["/rail/abs/status"]
    assert set(status["controller"]) == {name}
    assert not np.any(np.asarray(status["fault"]))
    assert bag["/rail/truth/state"]["v"][-1] == 0.0, "the train did not stop"


def documented_commands() -> list[list[str]]:
    """The run_scenario and compare lines of the document's bash blocks, split into words."""
    commands = []
    for block in BASH_BLOCK.findall(DOC.read_text()):
        for line in block.replace("\\\n", " ").splitlines():
            words = shlex.split(line, comments=True)
            if words and words[0] in ("run_scenario", "compare"):
                commands.append(words)
    return commands


def test_the_documents_own_command_lines_run(overlay, tmp_path):
    """Each run_scenario and compare line as the document gives it, from the repository's root,
    with its runs/ folders moved under tmp_path and the run in a domain of its own."""
    name, _ = plugin_of(package_files())
    commands = documented_commands()
    assert any(c[0] == "run_scenario" and name in c for c in commands), commands
    assert any(c[0] == "compare" for c in commands), commands
    for words in commands:
        argv = [str(tmp_path / w) if w.startswith("runs/") else w for w in words]
        env = isolated_env()
        if argv[0] == "run_scenario":
            argv += ["--domain-id", env["ROS_DOMAIN_ID"], "--quiet"]
        result = in_env(argv, overlay, env=env, cwd=REPO, timeout=RUN_TIMEOUT)
        out = Path(argv[argv.index("--out") + 1])
        assert result.returncode == 0, f"{shlex.join(words)}:\n{result.stderr}" + explain(out)
        if argv[0] == "compare":
            assert (out / "comparison.json").is_file()
        else:
            assert (out / "bag" / "metadata.yaml").is_file()


def code_block(language: str, containing: str) -> str:
    """The one fenced block of the document in language whose text contains containing."""
    blocks = CODE_BLOCK.findall(DOC.read_text())
    found = [text for lang, text in blocks if lang == language and containing in text]
    assert len(found) == 1, f"{len(found)} {language} blocks with {containing!r} in {DOC}"
    return found[0]


def test_the_documents_own_node_answers_the_plant_in_the_graph_started_by_hand(tmp_path):
    """The document's node script and its launch lines, run as they stand from a folder with the
    script, ros2_ws (a link to the repository's) and runs/, in a domain of its own."""
    node = code_block("python", "rclpy.spin(")
    launch = code_block("bash", f"python3 {NODE_SCRIPT}")
    (tmp_path / NODE_SCRIPT).write_text(node)
    (tmp_path / "ros2_ws").symlink_to(REPO / "ros2_ws")
    env = isolated_env()
    script = re.sub(r"ROS_DOMAIN_ID=\d+", f"ROS_DOMAIN_ID={env['ROS_DOMAIN_ID']}", launch)
    assert script != launch, "the launch lines set no ROS_DOMAIN_ID"
    command = ["bash", "-c", IN_ENV, "bash", str(REPO), "bash", "-c", script]
    process = subprocess.Popen(
        command, cwd=tmp_path, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
        text=True, start_new_session=True,
    )  # fmt: skip
    try:
        output, _ = process.communicate(timeout=RUN_TIMEOUT)
    except subprocess.TimeoutExpired:
        os.killpg(process.pid, signal.SIGKILL)  # the session it started: its nodes too
        output, _ = process.communicate()
        pytest.fail(f"the launch lines did not finish in {RUN_TIMEOUT} s:\n{output[-5000:]}")
    assert process.returncode == 0, output[-5000:]
    assert "stopping_distance" in output, output[-5000:]
    (bag_dir,) = {Path(m) for m in re.findall(r"bag:=(\S+)", script)}
    bag = read_bag(tmp_path / bag_dir)
    truth, command_topic = bag["/rail/truth/state"], bag["/rail/brake/command"]
    # every state answered, by its stamp, and the valves the controller's throughout
    np.testing.assert_array_equal(command_topic["answers_stamp_ns"], truth["header.stamp_ns"])
    assert not np.any(np.asarray(bag["/rail/brake/status"]["supervision"]))
    assert np.any(np.asarray(command_topic["mode"]) == 2), "the node never vented"
    assert truth["v"][-1] == 0.0, "the train did not stop"


def test_the_documents_topic_table_shows_the_types_and_qos_the_nodes_use():
    rows = TOPIC_ROW.findall(DOC.read_text())
    contract = {topics.TRUTH, topics.DEMAND, topics.COMMAND, topics.SENSORS, topics.BRAKE_STATUS}
    assert contract | {topics.ABS_STATUS} <= {topic for topic, _, _ in rows}, rows
    for topic, kind, qos_text in rows:
        assert kind.strip() == topics.TYPES[topic].replace("/msg/", "/"), topic
        qos = qos_for(topic)
        durability = {"VOLATILE": "volatile", "TRANSIENT_LOCAL": "transient-local"}
        expected = (
            f"{qos.reliability.name.lower()}, keep-last {qos.depth}, "
            f"{durability[qos.durability.name]}"
        )
        assert qos_text.strip() == expected, topic
