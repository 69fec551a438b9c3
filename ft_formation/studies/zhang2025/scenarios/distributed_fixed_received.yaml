# Zhang et al., Drones 2025, 9(9), 630 (seed 003), Sec. 5 (fixed, distributed, received): one leader and three quadrotor
# followers, position loop only, 0-40 s, the law as printed (Eqs. (19), (24), (38)-(40),
# Table 2) EXCEPT the term A^-1 O e', replaced by its distributed variant (controller
# coupling distributed, our labelled departure: O_i e_i' / sum_j a_ij). Readings of the sign-stripped text: ../shared/papers/notes_003.md (Sec. N).
#
# Agents: 1 is the leader P_0d(t) (vehicle `trajectory`, its own node, no dynamics, input
# ignored, controller `open_loop`); 2, 3, 4 are the paper's followers 1, 2, 3.
#
# Vehicle (Eqs. (4), (21), notes 1.2): P'' = rho u + G + d/m as the `linear` vehicle, state
# x, vx, y, vy, z, vz, B = C = the velocity rows, so that the declared disturbance w(t) =
# d/m + G = 0.1 sin t per axis plus G = [0, 0, -9.8] (Z up, the printed +g read as -g;
# m = 1 kg). The plant's zero-order hold is exact for u and G, and holds 0.1 sin t at
# t_k over each period. Velocity is measured (Cy = I). u is NOT saturated (none in the
# paper).
# Fault (Eq. (3), notes 2): rho_i through three `loe` faults per follower (one per
# channel, the same value: the whole-vector loss of effectiveness), rho = 1 until 10 s,
# then 0.5, 0.8, 0.4 (a = 2, 1.25, 2.5).
# Leader (Sec. 5, notes 7.1): X = 2t, Y = 5 sin(0.25t), Z = 10 + 10 cos(0.1t + 1) +
# 2 sin(0.05t), as printed (binary + signs survive; a lost leading minus cannot be ruled
# out); velocities and the acceleration P_0d'' (controller) are our derivatives.
# Graph (notes 7.1): the Laplacian read as the path 1-2-3 (L = [[1,-1,0],[-1,2,-1],
# [0,-1,1]]), pinning B = diag(1, 0, 1) as edges from the leader to followers 1 and 3.
# Offsets (notes 7.1): printed D_1 = D_2 = [2, 2, 2], D_3 = [1, 1, 1]: the signs are lost
# and two followers cannot share a place. OUR CHOICE: D_1 = [2, 2, 2], D_2 = [-2, -2, 2],
# D_3 = [1, -1, 1] (m). Initial positions as printed (signs may be lost).
# Gains: Table 2 (notes 7.2). Not given, OUR CHOICES: eta = 0.2 (Table 2's "l 0.2" read as
# eta; [1, 5] contains every a_i), a_hat(0) = 1, Gamma = I, Gamma_W = 1 I, Q = I_6, the
# literal beta map (beta_1 = gamma, beta_2 = 2 gamma^2), 27 Gaussian nodes on u in
# {-4, 0, 4} x {-4, 0, 4} x {5, 10, 15}, width 4, W_hat(0) = 0 (the notes' check, Sec. 9).
# Table 2's K_21, K_31 violate the proof's K_i1 > 1/(2 eta^2) I = 12.5 I (every entry is
# <= 5): `ft-formation check` reports it and the loader warns.
# Departures (also in the code): the distributed variant of the term A^-1 O e' (controller
# docstring: each follower uses only what its neighbours on the path send);
# forward-Euler observer and adaptation at the control rate; 200 Hz.
# RECEIVED P_0d'' (our departure from Assumption A1, core/leader_acceleration.py): no
# follower knows the leader's trajectory. Followers 1 and 3 (pinned) difference the
# leader's received velocity at its stamps; follower 2 (not pinned, no leader link)
# takes the weighted mean of its two neighbours' differenced velocities (their
# observers' estimates). OUR CHOICE: a first-order filter, time_constant 0.2 s: without
# it (0) this run diverges, the neighbours' start-up accelerations (60-250 m/s^2 in the
# first 20 ms) fed forward into follower 2 and back through the position coupling. The
# estimate lags by the link delay, half a stamp gap and the filter. With this and
# coupling distributed the law uses nothing a follower's own links do not carry.
# THE FIX (our departure, ../shared/papers/notes_003.md Sec. 9, finding 2): the NNESO
# models the command's nominal effect u / a_hat (observer.nominal_input: true), so that
# K_1d x_hat_4 estimates the rest (rho u - u/a_hat + d) and the law no longer subtracts
# its own command; as printed the sigma-modified NN decays and x_hat_4 absorbs rho u + d.
name: zhang2025_distributed_fixed_received
description: >-
  Quadrotor position-loop formation (leader and three followers) with the RBF-NN ESO,
  the adaptive fault observer and the adaptive sliding-mode law: the distributed variant of A^-1 O e' with the nominal-input fix and P_0d'' received, not declared; whole-vector
  loss of effectiveness at 10 s and a 0.1 sin t disturbance.
duration: 40.0
rate: 200.0
seed: 3

agents:
  types:
    leader:
      model:
        type: trajectory
        inputs: 3
        state: ['2*t', 2, '5*sin(0.25*t)', '1.25*cos(0.25*t)',
                '10 + 10*cos(0.1*t + 1) + 2*sin(0.05*t)', '-sin(0.1*t + 1) + 0.1*cos(0.05*t)']
      components: [x, vx, y, vy, z, vz]
      observer: {type: none}
      controller: {type: open_loop, input: [0, 0, 0], payload: state}
    quadrotor:
      model:
        A: [[0, 1, 0, 0, 0, 0], [0, 0, 0, 0, 0, 0], [0, 0, 0, 1, 0, 0],
            [0, 0, 0, 0, 0, 0], [0, 0, 0, 0, 0, 1], [0, 0, 0, 0, 0, 0]]
        B: &vel [[0, 0, 0], [1, 0, 0], [0, 0, 0], [0, 1, 0], [0, 0, 0], [0, 0, 1]]
        C: *vel
      components: [x, vx, y, vy, z, vz]
  members: [leader, quadrotor, quadrotor, quadrotor]
  initial_states:
    - [0.0, 2.0, 0.0, 1.25, 15.403023058681399, -0.7414709848078965]
    - [3.0, 0.0, 4.0, 0.0, 11.0, 0.0]
    - [5.0, 0.0, 6.0, 0.0, 9.0, 0.0]
    - [1.5, 0.0, 2.0, 0.0, 18.0, 0.0]
  disturbance:
    - [0]
    - &dist ['0.1*sin(t)', '0.1*sin(t)', '0.1*sin(t) - 9.8']
    - *dist
    - *dist

formation:
  leader: 1
  components: [x, vx, y, vy, z, vz]
  position: [x, y, z]
  offsets:
    - [0, 0, 0, 0, 0, 0]
    - [2, 0, 2, 0, 2, 0]
    - [-2, 0, -2, 0, 2, 0]
    - [1, 0, -1, 0, 1, 0]

graphs:
  modes:
    - name: path_pinned_1_3
      edges: [[2, 1], [4, 1], [2, 3], [3, 2], [3, 4], [4, 3]]

faults:
  - {agent: 2, channel: 1, type: loe, value: 0.5, start: 10.0}
  - {agent: 2, channel: 2, type: loe, value: 0.5, start: 10.0}
  - {agent: 2, channel: 3, type: loe, value: 0.5, start: 10.0}
  - {agent: 3, channel: 1, type: loe, value: 0.8, start: 10.0}
  - {agent: 3, channel: 2, type: loe, value: 0.8, start: 10.0}
  - {agent: 3, channel: 3, type: loe, value: 0.8, start: 10.0}
  - {agent: 4, channel: 1, type: loe, value: 0.4, start: 10.0}
  - {agent: 4, channel: 2, type: loe, value: 0.4, start: 10.0}
  - {agent: 4, channel: 3, type: loe, value: 0.4, start: 10.0}

observer:
  type: nn_eso
  gravity: [0, 0, -9.8]
  disturbance_gain: [6, 4, 4]
  gamma: [4, 3, 3]
  beta_map: printed
  Q: 1.0
  output_scaling: 1.0
  learning_rate: 1.0
  leakage: 10.3
  nominal_input: true
  network:
    centres: {grid: [[-4, 0, 4], [-4, 0, 4], [5, 10, 15]]}
    widths: 4.0
    initial_weights: 0.0

controller:
  type: adaptive_sliding_mode
  coupling: distributed
  leader_acceleration: {received_from: 1, time_constant: 0.2}
  sliding_gain: [[5, 5, 5], [3, 15, 5], [5, 5, 5]]
  reaching_gain: [[3, 3, 1], [1, 5, 0.1], [1, 1, 0.1]]
  switching_gain: [0.2, 0.2, 0.2]
  boundary_layer: [1, 1, 1]
  adaptation: {rate: [1, 0.1, 0.1], leakage: [0.1, 1, 1], eta: 0.2, initial: 1.0}
