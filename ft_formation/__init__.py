"""Distributed fault-tolerant formation control for ROS 2 Jazzy."""

__version__ = '0.1.0'
