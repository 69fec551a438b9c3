"""ROS 2 nodes (the ROS shell around the core)."""
