"""Message classes by ROS type name ('std_msgs/msg/Int32'), for nodes that handle any topic."""

from __future__ import annotations

import importlib
from typing import Any

from sas_ros.errors import BagError


def message_class(type_name: str) -> Any:  # noqa: ANN401 - a generated message class
    """The rclpy message class of ``type_name`` (``pkg/msg/Name``)."""
    try:
        package, kind, name = type_name.split("/")
        return getattr(importlib.import_module(f"{package}.{kind}"), name)
    except (ValueError, ImportError, AttributeError) as err:
        msg = f"message type {type_name!r} is not installed here"
        raise BagError(msg) from err
