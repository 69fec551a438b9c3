# The command an agent's controller sends its vehicle for period k: the actuators'
# command u_k after allocation, and (only for a controller that has one) the part that
# passes beside the actuator faults (the delayed-consensus tracker's literal psi_i).
# Published only when the vehicle runs apart from the agent (`-p vehicle:=topic`).
name: vehicle_command
topic: /agent_{id}/vehicle/command
type: sensor_msgs/msg/JointState
publishers: [agent]
subscribers: [vehicles, recorder]
qos:
  reliability: reliable
  durability: volatile
  history: keep_last
  depth: 50
  why: >-
    Lossless like the measurement: a missing command is the vehicle's to count (it
    holds the last one, `command.held` on /diagnostics), not a transport artefact.
fields:
  header.stamp: {meaning: "run start + scenario time t_k the command is for (the measurement's stamp)", unit: s}
  header.frame_id: {meaning: "'agent_<i>' (1-based), the sending agent", unit: none}
  name: {meaning: "labels u.0 .. u.<q-1>, then bypass.0 .. bypass.<q-1> when there is a bypass part", unit: none}
  position: {meaning: "u_k (actuators' command) [; the bypass part]", unit: "input units"}
  velocity: {meaning: "empty", unit: none}
  effort: {meaning: "empty", unit: none}
labels:
  u: q
  bypass: q
validation:
  unknown_sender: "frame_id is not 'agent_<i>' with i the topic's agent"
  wrong_length: "len(position) != len(name), or neither q nor 2q entries"
  malformed: "labels are not u.* (then bypass.*), or the stamp is not on the tick grid of the run, or more than 0.5 s ahead of the vehicle's clock"
  non_finite: "a value of position is NaN or infinite"
  late: "the command is for a period the vehicle has already stepped (it held the last one)"
