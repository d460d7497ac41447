"""Message definitions as rosbag2 stores them in MCAP schemas (encoding "ros2msg").

The schema of ``pkg/msg/Name`` is the text of Name.msg followed, for every type it uses
(recursively, once each), by a line of 80 '=' then ``MSG: dep_pkg/DepName`` and that
type's .msg text: the format rosbag2's message-definition encoder writes and that Foxglove,
the ``mcap_ros2`` decoder and ``rosbags`` parse.
"""

from __future__ import annotations

import pathlib
import re

from ament_index_python.packages import get_package_share_directory

BUILTIN = {"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32", "uint32",
           "int64", "uint64", "string", "wstring"}
SEPARATOR = "=" * 80


ACTION_PARTS = {"Goal": 0, "Result": 1, "Feedback": 2}  # the sections of a .action file, split by '---'
ACTION_MESSAGE = {"FeedbackMessage": "unique_identifier_msgs/UUID goal_id\n{action}_Feedback feedback\n"}


def msg_text(package: str, name: str) -> str:
    """Text of share/<package>/msg/<name>.msg, or of an action's part (``Name_Feedback``, ``Name_FeedbackMessage``:
    from share/<package>/action/<Name>.action, as rosidl generates them); LookupError naming it when absent."""
    action, _, part = name.partition("_")
    if part in ACTION_MESSAGE:
        return ACTION_MESSAGE[part].format(action=action)
    if part in ACTION_PARTS:
        path = pathlib.Path(get_package_share_directory(package)) / "action" / f"{action}.action"
        if not path.is_file():
            raise LookupError(f"no action definition {package}/action/{action} at {path}")
        sections = re.split(r"^---\s*$", path.read_text(), flags=re.MULTILINE)
        return sections[ACTION_PARTS[part]].strip("\n") + "\n"
    path = pathlib.Path(get_package_share_directory(package)) / "msg" / f"{name}.msg"
    if not path.is_file():
        raise LookupError(f"no message definition {package}/msg/{name} at {path}")
    return path.read_text()


def field_types(text: str, package: str) -> list[tuple[str, str]]:
    """The non-builtin (package, name) types a .msg text uses, in order of first use."""
    found: list[tuple[str, str]] = []
    for raw in text.splitlines():
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        type_token = line.split()[0]  # constants are of builtin types, so they are skipped below
        base = re.sub(r"\[.*\]$", "", type_token)
        base = re.sub(r"<=\d+$", "", base)
        if base in BUILTIN:
            continue
        dep = tuple(base.split("/", 1)) if "/" in base else (package, base)
        if dep not in found:
            found.append(dep)
    return found


def message_definition(type_name: str) -> str:
    """The full rosbag2 "ros2msg" definition of ``pkg/msg/Name`` (or ``pkg/action/Name_FeedbackMessage``) with
    its dependencies."""
    package, _, name = type_name.split("/")
    root = msg_text(package, name)
    parts = [root.rstrip("\n")]
    seen: set[tuple[str, str]] = set()
    pending = field_types(root, package)
    while pending:
        dep = pending.pop(0)
        if dep in seen:
            continue
        seen.add(dep)
        text = msg_text(*dep)
        kind = "action/" if dep[1].partition("_")[2] in ACTION_PARTS else ""  # as rosbags resolves them
        parts.append(f"{SEPARATOR}\nMSG: {dep[0]}/{kind}{dep[1]}\n{text.rstrip(chr(10))}")
        pending.extend(d for d in field_types(text, dep[0]) if d not in seen)
    return "\n".join(parts) + "\n"
