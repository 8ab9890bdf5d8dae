"""sas_ros: Subwords as Skills (Yunis et al.) for ROS 2.

The subpackages ``skills``, ``rl``, ``sim`` and ``data`` are ROS-free; only
``sas_ros.nodes`` imports rclpy and message packages.
"""

__version__ = "0.1.0"
