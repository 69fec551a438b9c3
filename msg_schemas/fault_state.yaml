# The actuator faults in force for one agent, as specs the core evaluates (core/faults.py).
name: fault_state
topic: /agent_{id}/fault_state
type: std_msgs/msg/String
publishers: [fault_injector]
subscribers: [agent, recorder]
qos:
  reliability: reliable
  durability: transient_local
  history: keep_last
  depth: 1
  why: >-
    Latched: the fault state is a state, not an event; an agent that joins late must apply
    the faults already in force.
fields:
  data: {meaning: "JSON object, keys below", unit: none}
json:
  sender: "'fault_injector'"
  agent: "agent id, 1-based"
  revision: "increases with every change"
  faults: "list of fault specs (agent, channel, type, value, start, end, ...), times in scenario s"
validation:
  malformed: "not JSON, agent mismatch, or a spec that core.faults.fault_from_spec rejects"
