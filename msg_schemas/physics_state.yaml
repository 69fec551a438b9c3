# The TRUE plant state of an agent after each control period: the physics of seed 004's
# interaction term xi_i(x, t) (Eq. (1), e.g. the sin coupling of Case 2's transmission
# lines), which depends on the other agents' true states. It is not information any
# controller or observer uses: only the simulated plant of a physically coupled agent
# (w_ij != 0 in the scenario's `interaction.weights`) reads it. Published only when the
# scenario has an `interaction` section.
name: physics_state
topic: /agent_{id}/physics_state
type: sensor_msgs/msg/JointState
publishers: [agent]
subscribers: [agent, recorder]
qos:
  reliability: reliable
  durability: volatile
  history: keep_last
  depth: 10
  why: >-
    DDS is the stand-in for the physical line between two simulated vehicles, so it is
    reliable and gets no artificial delay or loss: a transmission line does not drop
    packets, and the link model (delay, loss) belongs to the communication network
    (agent_output), not to physics. At tick k an agent uses, per coupled agent j, the
    newest state stamped <= t_k (normally exactly x_j(t_k), published by j after its
    step k-1); it never waits: when j's state has not arrived yet (a late process, a
    catch-up burst) the newest older one is used and counted (physics.<j>.late on
    /diagnostics). Depth 10 covers a catching-up burst.
fields:
  header.stamp: {meaning: "run start + scenario time of the state: t_k+1 = (k + 1) / rate after step k", unit: s}
  header.frame_id: {meaning: "sender id, 'agent_<i>' (1-based)", unit: none}
  name: {meaning: "component labels x.0 .. x.<n-1>", unit: none}
  position: {meaning: "x_i(t_k+1), the true plant state after the step", unit: "state units"}
  velocity: {meaning: "empty", unit: none}
  effort: {meaning: "empty", unit: none}
labels:
  x: n
validation:
  unknown_sender: "frame_id is not 'agent_<j>' with j the topic's agent"
  wrong_length: "len(position) != n or len(name) != n"
  malformed: "name labels are not x.0 .. x.<n-1>, or the stamp is more than 0.5 s ahead of the receiver's clock"
  non_finite: "a value of position is NaN or infinite"
