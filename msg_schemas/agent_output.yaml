# What an agent sends to its neighbours: seed 000, Eq. (7) needs x_j(s) - h_j(s) of every
# in-neighbour j at the sender's stamp s; the receiver applies the link model (delay from s,
# loss, hold-last) to what arrives here.
name: agent_output
topic: /agent_{id}/output
type: sensor_msgs/msg/JointState
publishers: [agent]
subscribers: [agent, recorder]
qos:
  reliability: reliable
  durability: volatile
  history: keep_last
  depth: 50
  why: >-
    Transport must be lossless so that the scenario's artificial loss is the only loss a
    run sees; the artificial delay lives in the receiver's link model, not in DDS queues.
fields:
  header.stamp: {meaning: "sender's measurement time = run start + scenario time t", unit: s}
  header.frame_id: {meaning: "sender id, 'agent_<i>' (1-based)", unit: none}
  name: {meaning: "component labels xi.0 .. xi.<n-1>", unit: none}
  position: {meaning: "xi_i = x_hat_i - h_i at the stamp (state estimate minus offset)", unit: "state units (m, m/s)"}
  velocity: {meaning: "empty", unit: none}
  effort: {meaning: "empty", unit: none}
labels:
  xi: n
validation:
  unknown_sender: "frame_id is not 'agent_<j>' with j the topic's agent, or j is not in 1..N"
  wrong_length: "len(position) != n or len(name) != n"
  malformed: "name labels are not xi.0 .. xi.<n-1>, or the stamp is more than 0.5 s ahead of the receiver's clock"
  non_finite: "a value of position is NaN or infinite"
  stale: "the sample is older than links.max_age when it arrives"
