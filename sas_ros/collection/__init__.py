"""Demonstrations from scripted maze experts: the experts, one run as a bag (collect) and the resumable, parallel
collections of make_demos (dataset); ROS-free."""
