"""
ROS-free core: every formula of the package lives here.

Nothing in this subpackage imports rclpy; the ROS nodes and the offline engine both
drive the same objects.
"""
