"""Helpers shared by the ROS nodes (the only place besides the nodes that imports rclpy)."""
