# The formation centre r(t) (seed 000: known to every agent, Assumption A3).
name: reference
topic: /formation/reference
type: sensor_msgs/msg/JointState
publishers: [reference]
subscribers: [recorder]
qos:
  reliability: reliable
  durability: volatile
  history: keep_last
  depth: 20
  why: "Recorded and plotted; agents evaluate r(t) themselves as seed 000 assumes (A3)."
fields:
  header.stamp: {meaning: "run start + t", unit: s}
  header.frame_id: {meaning: "'reference'", unit: none}
  name: {meaning: "r.0 .. r.<n-1>", unit: none}
  position: {meaning: "r(t)", unit: "state units"}
labels:
  r: n
validation: {}
