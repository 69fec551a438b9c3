# Counters of dropped input and per-link statistics of every node.
name: diagnostics
topic: /diagnostics
type: diagnostic_msgs/msg/DiagnosticArray
publishers: [agent, topology_manager, fault_injector, reference, recorder]
subscribers: [recorder]
qos:
  reliability: reliable
  durability: volatile
  history: keep_last
  depth: 10
  why: "The ROS convention for /diagnostics; published once a second and at shutdown."
fields:
  header.stamp: {meaning: "publication time", unit: s}
  status[].name: {meaning: "'ft_formation/<node name>'", unit: none}
  status[].hardware_id: {meaning: "'agent_<i>' or the node name", unit: none}
  status[].level: {meaning: "OK, or WARN once anything was dropped", unit: none}
  status[].values: {meaning: "KeyValue counters: dropped.<reason> (agent_output, topology, fault_state input), dropped.physics.<reason> (physics_state input), link.<j>.<sent|delivered|dropped|expired>, link.<j>.delay_mean, link.<j>.delay_min, link.<j>.delay_max, physics.<j>.<received|used|late|max_lag_ticks> (true states of physically coupled agent j: late = ticks that used an older state than x_j(t_k)), timing.<ticks|late|worst_lateness_s|lateness_p50_s|lateness_p99_s|caught_up|burst_max|calls|aims> (agents: ticks run, ticks run more than one period after they were due, the worst lateness, its median and 99th percentile over the last 5000 ticks, ticks run after another in the same callback, the longest such burst, timer callbacks since t = 0 (about one per tick once the timer is aligned to the tick grid), timing.aims: how often the timer was aimed at the tick grid (one, plus one per call more than 1/8 period late); the recorder's summary adds them up as 'timing' and its headline says whether the run kept real time; exchange_lag.<messages|p50_s|p99_s|max_s|above_dt> (agents: receive time minus stamp of the neighbour outputs received, percentiles over the last 5000, the summary's 'timing.exchange_lag' gives the worst agent's); lag.<output|telemetry>.<same> (the recorder's lag of what it records); switches and timer_calls (the topology manager: switches announced, and calls of its announcement timer, about one per switch plus one a second; team_wait.waited_s and team_wait.missing: how long it waited for the team before fixing t = 0 and how many expected nodes it had not seen then, present once such a wait ended))", unit: "count, s, ticks"}
validation: {}
