# A simulated vehicle's true pose and velocity as nav_msgs/Odometry, for viewers (Foxglove,
# RViz) straight from a bag: published by the `vehicles` node when it is told which state
# entries are positions and velocities (-p odometry_position:=[0,2]
# -p odometry_velocity:=[1,3] for the planar double integrator x = [px, vx, py, vy]).
# Orientation is the identity: the models here have no attitude state in a pose frame.
name: vehicle_odometry
topic: /agent_{id}/vehicle/odom
type: nav_msgs/msg/Odometry
publishers: [vehicles]
subscribers: [recorder]
qos:
  reliability: reliable
  durability: volatile
  history: keep_last
  depth: 50
  why: >-
    For viewers and bags only (no node controls on it); reliable, with the depth of the
    other per-tick topics, so that a bag of the run holds every pose.
fields:
  header.stamp: {meaning: "run start + scenario time t_k", unit: s}
  header.frame_id: {meaning: "'world'", unit: none}
  child_frame_id: {meaning: "'agent_<i>'", unit: none}
  pose.pose.position: {meaning: "the state entries odometry_position (x, y[, z]; 0 where not given)", unit: m}
  twist.twist.linear: {meaning: "the state entries odometry_velocity", unit: m/s}
validation: {}
