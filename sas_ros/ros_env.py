"""Network-safety defaults for every process that uses ROS.

DDS must never leave loopback. ROS 2 Kilted ignores ``ROS_LOCALHOST_ONLY``;
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` is what keeps discovery on this
host. The rmw reads the variables when the first context initialises, so
:func:`apply_network_defaults` must run before ``rclpy.init`` (the
``sas_ros.nodes`` package calls it on import).
"""

from __future__ import annotations

import os
from collections.abc import MutableMapping

DISCOVERY_RANGE_VAR = "ROS_AUTOMATIC_DISCOVERY_RANGE"
SAFE_DISCOVERY_RANGE = "LOCALHOST"
RMW_VAR = "RMW_IMPLEMENTATION"
DEFAULT_RMW = "rmw_fastrtps_cpp"


def apply_network_defaults(env: MutableMapping[str, str] | None = None) -> MutableMapping[str, str]:
    """Set loopback-only discovery and the rmw where the user has not chosen.

    Args:
        env: the environment to update (``os.environ`` by default, or the
            ``env`` of a child process about to be started).

    Returns:
        The updated mapping.
    """
    env = os.environ if env is None else env
    if not env.get(DISCOVERY_RANGE_VAR):
        env[DISCOVERY_RANGE_VAR] = SAFE_DISCOVERY_RANGE
    if not env.get(RMW_VAR):
        env[RMW_VAR] = DEFAULT_RMW
    return env
