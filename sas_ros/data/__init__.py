"""Demonstration data: the in-memory type, bag I/O, readers and scripted experts (ROS-free)."""
