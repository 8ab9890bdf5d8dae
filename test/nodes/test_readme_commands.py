"""Every `ros2 run sas_ros ...` command line in the README and docs/ parses as written.

The lines are taken from the documents' text, so a document cannot drift from what rcl accepts:
each `--ros-args` part must pass rcl's own parser (rclpy.init), and every `-p name:=value` must name a
parameter of that node, with a value of the parameter's kind (a list for list parameters).
"""

from __future__ import annotations

import re
import shlex
from pathlib import Path

import pytest
import rclpy
from rclpy.context import Context

from sas_ros.nodes.common import defaults_of
from sas_ros.nodes.params import NODE_PARAMS

ROOT = Path(__file__).resolve().parents[2]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
BLOCK = re.compile(r"```(?:bash|sh|console)?\n(.*?)```", re.DOTALL)


def _command_lines() -> list[tuple[str, str]]:
    found = []
    for doc in DOCS:
        for block in BLOCK.findall(doc.read_text()):
            for line in block.replace("\\\n", " ").splitlines():
                line = line.split(" && ")[-1].strip()
                if line.startswith("ros2 run sas_ros "):
                    found.append((f"{doc.name}: {line[:60]}", line))
    return found


COMMANDS = _command_lines()


def test_the_documents_have_ros2_run_lines() -> None:
    assert len(COMMANDS) >= 2  # the README's vocab_builder and skill_executor lines


@pytest.mark.parametrize("line", [line for _, line in COMMANDS], ids=[name for name, _ in COMMANDS])
def test_a_documented_command_line_parses_and_names_real_parameters(line: str) -> None:
    words = shlex.split(line.split("#", 1)[0])
    executable = words[3]
    assert executable in NODE_PARAMS or executable == "bringup", f"unknown executable {executable}"
    ros_args = words[words.index("--ros-args") + 1:] if "--ros-args" in words else []
    overrides = [ros_args[i + 1] for i, word in enumerate(ros_args) if word == "-p"]
    context = Context()
    rclpy.init(args=["sas_ros", "--ros-args", *ros_args], context=context)  # raises on what rcl cannot parse
    try:
        node = rclpy.create_node("readme_check", context=context, automatically_declare_parameters_from_overrides=True,
                                 start_parameter_services=False)
        defaults = defaults_of(NODE_PARAMS[executable])  # as ROS holds them
        for override in overrides:
            name = override.split(":=", 1)[0]
            assert name in defaults, f"{executable} has no parameter {name!r}"
            value = node.get_parameter(name).value
            default = defaults[name]
            if isinstance(default, list) and not isinstance(value, list):
                value = [value]  # a list parameter given one value is a list of it (declare_params)
            assert isinstance(value, type(default)) or (isinstance(default, float) and isinstance(value, int)), (
                f"{executable} -p {override}: {type(value).__name__}, the parameter is {type(default).__name__}")
        node.destroy_node()
    finally:
        rclpy.shutdown(context=context)
