# What a vehicle gives its controller each control period: the measurement y_k, and from
# a simulated vehicle (the `vehicles` node) also its ground truth: the true state x_k and
# what the step that led to it applied (the command used, the input after the actuator
# faults, the interaction term). The agent node controls on y only; the truth goes into
# its telemetry (NaN from a real vehicle, which sends y only). Published only when the
# vehicle runs apart from the agent (the agent's `-p vehicle:=topic`, issue 13 item 8).
name: vehicle_state
topic: /agent_{id}/vehicle/state
type: sensor_msgs/msg/JointState
publishers: [vehicles]
subscribers: [agent, recorder]
qos:
  reliability: reliable
  durability: volatile
  history: keep_last
  depth: 50
  why: >-
    A sensor-to-controller path on one machine: lossless, so that the control loop sees
    every measurement (the scenario's link model is the communication network's, not the
    vehicle's); depth 50 covers a catching-up burst of the vehicle or a slow agent.
fields:
  header.stamp: {meaning: "run start + scenario time t_k of the measurement", unit: s}
  header.frame_id: {meaning: "'agent_<i>' (1-based), the vehicle's agent", unit: none}
  name: {meaning: "labels y.0 .. y.<p-1>, then (simulated vehicle) x.*, cmd.*, u.*, xi.*", unit: none}
  position: {meaning: "y_k; x_k; the command used, the applied input and xi of the step from t_k-1 to t_k (zeros at k = 0)", unit: "output / state / input units"}
  velocity: {meaning: "empty", unit: none}
  effort: {meaning: "empty", unit: none}
labels:
  y: p
  x: n
  cmd: q
  u: q
  xi: n
validation:
  unknown_sender: "frame_id is not 'agent_<i>' with i the topic's agent"
  wrong_length: "len(position) != len(name), or neither p (y only) nor the full layout"
  malformed: "labels are not y.* (and x.*, cmd.*, u.*, xi.*) in order, or the stamp is not on the tick grid of the run"
  non_finite: "a value of position is NaN or infinite"
