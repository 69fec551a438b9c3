# Seed 000, Example 2 (comparison with Miao [29] and Shen [44]): four agents, actuator
# faults of the failure-distribution model under semi-Markov switching of three graphs;
# no delay, no disturbance, no uncertainty.
# Paper: Yu et al., Drones 2024, 8(12), 778. Every number is read from
# ../shared/papers/notes_000.md (Sec. 2, 3 and 7); each reading of a garbled passage and
# each of our choices where the paper is silent is commented where it is used.
# What the paper does not give (our choices, marked 'CHOICE' below): the simulation
# horizon, the fault onset and the redraw period of xi_ij(k), the sojourn-time law
# between the rate bounds, the controller gains (none are reported for Ex 2) and the
# tau_bar / mu_bar of the LMI design (tau(t) = 0 in this example).

name: yu2024_example2
description: >-
  Seed 000, Example 2: N = 4 double integrators, three switching graphs (semi-Markov,
  rates between the paper's bounds), failure-distribution actuator faults on every
  channel (rho in [0.65, 0.9]), no delay, no disturbance; default gains (the paper reports
  none for this example).
duration: 20.0       # s; CHOICE: the paper does not state the horizon (Ex 1 shows 0-20 s)
rate: 100.0          # Hz; our choice (the paper simulates in continuous time)
seed: 0              # switching path and fault draws

agents:
  count: 4
  # Same x_i, A, B, C, H, E as Example 1 (notes Sec. 7): x_i = [east pos, east vel,
  # north pos, north vel], two double integrators, E = 0 (no uncertainty).
  model:
    A: [[0, 1, 0, 0],
        [0, 0, 0, 0],
        [0, 0, 0, 1],
        [0, 0, 0, 0]]
    B: [[0, 0],            # B^T = [0 1 0 0; 0 0 0 1], q = 2
        [1, 0],
        [0, 0],
        [0, 1]]
    C: [[1, 0, 0, 0],      # C = I_4 (unused: omega_i = 0)
        [0, 1, 0, 0],
        [0, 0, 1, 0],
        [0, 0, 0, 1]]
    Cy: [[1, 0, 0, 0],     # full-state measurement: the paper uses x_i directly in Eq. (7)
         [0, 1, 0, 0],
         [0, 0, 1, 0],
         [0, 0, 0, 1]]
  # Initial states as printed (notes: lost minus signs are possible; we take them as
  # positive).
  initial_states:
    - [2.5, 2.0, 8.0, 3.0]
    - [9.0, 4.2, 0.5, 7.0]
    - [6.0, 1.8, 5.0, 3.3]
    - [9.0, 5.2, 1.7, 0.0]
  # omega_i(t) = 0 in Example 2: no disturbance key.

formation:
  variables:
    phi: '(i - 1)*pi/2'            # phi_i = (i - 1) pi / 2, as Example 1
  # h_i as Example 1, with the restored minus sign of h_i4 (notes Sec. 7: Eq. (15)
  # requires h_i4 = d/dt h_i3; the text prints '0.77 sin').
  offsets:
    - '1.8*sin(0.6*t + phi)'
    - '1.08*cos(0.6*t + phi)'
    - '1.1*cos(0.7*t + phi)'
    - '-0.77*sin(0.7*t + phi)'
  # r(t) = [t/2, 1/2, t^2/4, t/2] (consistent: r1' = r2, r3' = r4). psi_i of the paper,
  # [-0.648 sin(0.6t + phi_i), -0.539 cos(0.7t + phi_i) + 1/2] (minus signs restored),
  # is what the controller computes from Eq. (14).
  reference:
    - 't/2'
    - '1/2'
    - 't**2/4'
    - 't/2'
  feasibility_tolerance: 1.0e-6

graphs:
  # Laplacians L1, L2, L3 of Example 2 with the signs restored from zero row sums (notes
  # Sec. 7). Each has a directed spanning tree (Assumption A1, checked at load time).
  modes:
    # Directed ring 1 <- 4 <- 3 <- 2 <- 1; eigenvalues {0, 1 +/- j, 2}.
    - name: L1
      laplacian: [[1, 0, 0, -1],
                  [-1, 1, 0, 0],
                  [0, -1, 1, 0],
                  [0, 0, -1, 1]]
    # Root 1: 2 <- 1, 3 <- 1, 3 <- 2, 4 <- 3; eigenvalues {0, 1, 1, 2}.
    - name: L2
      laplacian: [[0, 0, 0, 0],
                  [-1, 1, 0, 0],
                  [-1, -1, 2, 0],
                  [0, 0, -1, 1]]
    # Root 1: 2 <- 1, 2 <- 4, 3 <- 4, 4 <- 1; eigenvalues {0, 1, 1, 2}.
    - name: L3
      laplacian: [[0, 0, 0, 0],
                  [-1, 2, 0, -1],
                  [0, 0, 1, -1],
                  [-1, 0, 0, 1]]

switching:
  # Seed 000, Eq. (1) with sojourn-dependent rates between the Example 2 bounds (notes
  # Sec. 3 table, 1/s): 0.1 <= l12 <= 0.65, 0.1 <= l13 <= 0.9, 0.4 <= l21 <= 1.2,
  # 0.6 <= l23 <= 1.41, 1.06 <= l31 <= 2.2, 1.2 <= l32 <= 2.2. CHOICE: the paper gives
  # only the bounds; lambda(h) = low + (high - low) min(h / h_ref, 1) with h_ref = 1 s
  # (core/switching.py, SojournRates).
  law: sojourn_rates
  initial_mode: 1                 # sigma(0) = 1 as in the paper
  rates_low: [[0.0, 0.1, 0.1],
              [0.4, 0.0, 0.6],
              [1.06, 1.2, 0.0]]
  rates_high: [[0.0, 0.65, 0.9],
               [1.2, 0.0, 1.41],
               [2.2, 2.2, 0.0]]
  h_ref: 1.0                      # s; CHOICE
  interpolation: ramp

links:
  delay: {type: none}             # tau(t) = 0 in Example 2
  loss: {type: none}              # the paper has no packet loss

# Failure distribution, seed 000, Eqs. (4)-(5), on every agent i = 1..4 and channel
# j = 1, 2: rho~_ij = 0.8, E{xi_ij(k) = 1} = 0.3, 0.65 <= rho_ij < 0.8 (xi = 1, serious),
# 0.8 <= rho_bar_ij <= 0.9 (xi = 0, minor). CHOICE: the paper gives no onset (faults are
# taken present from t = 0) and never defines how often xi_ij(k) is redrawn (the index k
# is undefined, notes Sec. 2): we redraw every 1.0 s.
faults:
  - {agent: 1, channel: 1, type: failure_distribution, rho_min: 0.65, rho_tilde: 0.8, rho_max: 0.9, serious_prob: 0.3, redraw_period: 1.0, start: 0.0}
  - {agent: 1, channel: 2, type: failure_distribution, rho_min: 0.65, rho_tilde: 0.8, rho_max: 0.9, serious_prob: 0.3, redraw_period: 1.0, start: 0.0}
  - {agent: 2, channel: 1, type: failure_distribution, rho_min: 0.65, rho_tilde: 0.8, rho_max: 0.9, serious_prob: 0.3, redraw_period: 1.0, start: 0.0}
  - {agent: 2, channel: 2, type: failure_distribution, rho_min: 0.65, rho_tilde: 0.8, rho_max: 0.9, serious_prob: 0.3, redraw_period: 1.0, start: 0.0}
  - {agent: 3, channel: 1, type: failure_distribution, rho_min: 0.65, rho_tilde: 0.8, rho_max: 0.9, serious_prob: 0.3, redraw_period: 1.0, start: 0.0}
  - {agent: 3, channel: 2, type: failure_distribution, rho_min: 0.65, rho_tilde: 0.8, rho_max: 0.9, serious_prob: 0.3, redraw_period: 1.0, start: 0.0}
  - {agent: 4, channel: 1, type: failure_distribution, rho_min: 0.65, rho_tilde: 0.8, rho_max: 0.9, serious_prob: 0.3, redraw_period: 1.0, start: 0.0}
  - {agent: 4, channel: 2, type: failure_distribution, rho_min: 0.65, rho_tilde: 0.8, rho_max: 0.9, serious_prob: 0.3, redraw_period: 1.0, start: 0.0}

observer:
  type: none                       # full-state feedback as in the paper (x_hat = y = x)
  compensate: false

controller:
  type: delayed_consensus_tracker
  # Eq. (7) literally: u^F = F~ u + psi, psi bypasses the actuator fault.
  fault_on_feedforward: false
  # CHOICE: the paper reports no Example 2 gains. Default design (LQR, checked at every
  # mode and at the effectiveness vertices 1.0, 0.65 and the faults' worst case) until
  # 'ft-formation design' (Theorem 3, below) writes a gains file.
  gains: {design: default}

# Parameters of 'ft-formation design' (design/delayed_consensus_hinf.py), validated by that tool.
design:
  H: [[1, 0, 0, 0], [0, 0, 1, 0]]   # z_i = H (x_i - h_i - r), positions (notes Sec. 7)
  method: delayed_consensus_hinf_uncertain_faults
  gamma: 10.5                     # H-infinity level (Example 2)
  c4: 0.6
  delta: [0.25, 0.25, 0.25]       # delta_1 = delta_2 = delta_3 = 0.25
  # CHOICE: Example 2 has tau(t) = 0 and states no tau_bar / mu_bar for the LMIs;
  # tau_bar = 0.01 s (a small positive bound keeps the delay terms of Theorem 3 well
  # posed) and mu_bar = 0.0.
  tau_bar: 0.01
  mu_bar: 0.0
  vertices: 2                     # K = 2 vertices of Eq. (28)-(29), notes Sec. 3
