"""The rosbags type store of the project: ROS 2 Jazzy plus rail_abs_msgs from their .msg files."""

from __future__ import annotations

from functools import cache
from pathlib import Path

from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

PACKAGE = "rail_abs_msgs"
MSGDEF_SEPARATOR = "=" * 80 + "\n"
# Source-tree fallback: <repo>/ros2_ws/src/rail_abs_msgs/msg, four levels above this file.
SOURCE_MSG_DIR = Path(__file__).resolve().parents[3] / PACKAGE / "msg"


def msg_dir() -> Path:
    """The folder of rail_abs_msgs' .msg files: installed share folder, else the source tree."""
    try:
        # Lazy: optional outside a ROS workspace.
        from ament_index_python.packages import get_package_share_directory  # noqa: PLC0415

        installed = Path(get_package_share_directory(PACKAGE)) / "msg"
    except (ImportError, LookupError, OSError, ValueError):
        installed = None
    if installed is not None and installed.is_dir():
        return installed
    return SOURCE_MSG_DIR


@cache
def msg_texts() -> dict[str, str]:
    """Map 'rail_abs_msgs/msg/Name' to the .msg text, comments included."""
    folder = msg_dir()
    texts = {f"{PACKAGE}/msg/{p.stem}": p.read_text("utf-8") for p in sorted(folder.glob("*.msg"))}
    if not texts:
        raise FileNotFoundError(f"no .msg files of {PACKAGE} found in {folder}")
    return texts


@cache
def typestore() -> Typestore:
    """The ROS 2 Jazzy type store with rail_abs_msgs registered. Cached: do not register into it."""
    store = get_typestore(Stores.ROS2_JAZZY)
    types = {}
    for name, text in msg_texts().items():
        types.update(get_types_from_msg(text, name))
    store.register(types)
    return store


@cache
def message_definition(msgtype: str) -> str:
    """The ros2msg definition of msgtype for an MCAP schema, keeping the .msg comments.

    rosbags generates the concatenated definition (the type, then each dependency after a line
    of 80 '=' and 'MSG: <type>') without comments; the rail_abs_msgs parts are replaced by their
    .msg texts. Other types (std_msgs, builtin_interfaces) keep rosbags' text.
    """
    generated, _ = typestore().generate_msgdef(msgtype, ros_version=2)
    head, *deps = generated.split(MSGDEF_SEPARATOR)
    texts = msg_texts()
    parts = [texts.get(msgtype, head)]
    for dep in deps:
        header, _, body = dep.partition("\n")
        depname = header.removeprefix("MSG: ").strip()
        parts.append(f"{header}\n{_full_name_text(depname, texts, body)}")
    return MSGDEF_SEPARATOR.join(_with_newline(p) for p in parts)


def _full_name_text(depname: str, texts: dict[str, str], fallback: str) -> str:
    """The .msg text of a dependency given as 'pkg/Name' or 'pkg/msg/Name', else fallback."""
    package, _, name = depname.rpartition("/")
    package = package.removesuffix("/msg")
    return texts.get(f"{package}/msg/{name}", fallback)


def _with_newline(text: str) -> str:
    return text if text.endswith("\n") else text + "\n"
