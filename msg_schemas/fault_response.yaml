# One line per fault command: accepted (with the new state) or rejected (with the reason).
name: fault_response
topic: /fault_injector/response
type: std_msgs/msg/String
publishers: [fault_injector]
subscribers: [user, recorder]
qos:
  reliability: reliable
  durability: transient_local
  history: keep_last
  depth: 10
  why: "Latched with a short history, so 'ros2 topic echo' started after the command still shows the answer."
fields:
  data: {meaning: "'accepted: ...' or 'rejected: <reason>', followed by ' [id=TOKEN]' when the command carried one", unit: none}
validation: {}
