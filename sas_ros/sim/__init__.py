"""MuJoCo maze tasks (gymnasium-robotics), ROS-free."""
