# Live fault injection from the command line with stock ROS tools (ros2 topic pub).
name: fault_command
topic: /fault_injector/command
type: std_msgs/msg/String
publishers: [user]
subscribers: [fault_injector]
qos:
  reliability: reliable
  durability: volatile
  history: keep_last
  depth: 10
  why: "Matches the default QoS of 'ros2 topic pub', so a stock command reaches the injector."
fields:
  data: {meaning: "'agent=2 channel=1 type=loe value=0.5 [start=now|S] [end=S]' or 'clear agent=2 [channel=1]', optionally ending with 'id=TOKEN' (echoed as '[id=TOKEN]' in the response; a repeated id is answered, not applied again)", unit: none}
validation:
  rejected: "unknown key, value out of range (loe outside [0, 1]), agent or channel out of range"
