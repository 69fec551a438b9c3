# Seed 000, Example 3 ("everything combined"): six agents in 3-D with time-varying model
# uncertainty, time-varying delay, a pulse disturbance, semi-Markov switching of three
# graphs and failure-distribution actuator faults; the paper's Theorem 3 gains.
# Paper: Yu et al., Drones 2024, 8(12), 778. Every number is read from
# ../shared/papers/notes_000.md (Sec. 1, 2, 4 and 7); each reading of a garbled passage
# and each of our choices where the paper is silent is commented where it is used.
# What the paper does not give (our choices, marked 'CHOICE' below): the three graphs
# (only in its Fig. 5, an image that is not in the text), the sojourn-time law between
# the rate bounds, the fault onset and the redraw period of xi_ij(k).
# Known inconsistency kept as printed (notes Sec. 7): the simulated Delta A(t) has
# amplitude 1 while the design bound E F G_a with E = G_a = 0.5 I allows 0.25; the
# loader reports it (Scenario.uncertainty_report, 'ft-formation check'), it is no error.

name: yu2024_example3
description: >-
  Seed 000, Example 3: N = 6 agents, three double integrators each (3-D), Delta A(t) with
  sin t / cos t entries, tau(t) = 0.6 - 0.6 cos t (<= 1.2 s), pulse disturbance on
  10-12 s, three switching graphs of our design, failure-distribution faults
  (rho in [0.65, 0.9] / [0.7, 0.9]), the paper's printed Theorem 3 gains.
# s; the paper's figures run to 100 s (Fig. 6, sigma(t)); 30 s covers the claims that can
# be checked (centre converged within 8 s, disturbance 10-12 s suppressed) at a third of
# the cost.
duration: 30.0
rate: 50.0           # Hz; our choice (the paper simulates in continuous time)
seed: 0              # switching path and fault draws

agents:
  count: 6
  # x_i = [east pos, east vel, north pos, north vel, vertical pos, vertical vel].
  model:
    # Nominal A: three double integrators, (1,2) = (3,4) = (5,6) = 1 (notes Sec. 7).
    A: [[0, 1, 0, 0, 0, 0],
        [0, 0, 0, 0, 0, 0],
        [0, 0, 0, 1, 0, 0],
        [0, 0, 0, 0, 0, 0],
        [0, 0, 0, 0, 0, 1],
        [0, 0, 0, 0, 0, 0]]
    # B printed '0 0 0 1 0 0 0 0 0 0 1 0 0 0 0 0 0 1', read 6x3 row-major; q = 3.
    B: [[0, 0, 0],
        [1, 0, 0],
        [0, 0, 0],
        [0, 1, 0],
        [0, 0, 0],
        [0, 0, 1]]
    C: [[1, 0, 0, 0, 0, 0],      # C = I_6
        [0, 1, 0, 0, 0, 0],
        [0, 0, 1, 0, 0, 0],
        [0, 0, 0, 1, 0, 0],
        [0, 0, 0, 0, 1, 0],
        [0, 0, 0, 0, 0, 1]]
    Cy: [[1, 0, 0, 0, 0, 0],     # full-state measurement (the paper uses x_i in Eq. (7))
         [0, 1, 0, 0, 0, 0],
         [0, 0, 1, 0, 0, 0],
         [0, 0, 0, 1, 0, 0],
         [0, 0, 0, 0, 1, 0],
         [0, 0, 0, 0, 0, 1]]
    # SIMULATED uncertainty, Eq. (2): A + Delta A printed row-major with Delta_1 at (2,6),
    # '1 + Delta_2' at (3,4) and '1 + Delta_3' at (5,6) (the notes' parse), Delta_1 =
    # Delta_3 = sin t, Delta_2 = cos t; signs as printed (they may have been lost).
    # Delta A(2,6) couples the vertical velocity into the east acceleration (matched);
    # Delta A(3,4) and (5,6) scale the north and vertical velocities in the position rows
    # (unmatched: no input can cancel them). The controller's psi (Eq. (14)) and the gain
    # check use the nominal A, as the paper does (notes Sec. 5.2 caveat), so the residual
    # Delta A (h_i + r) acts as an unmodelled disturbance.
    delta_A: [[0, 0, 0, 0, 0, 0],
              [0, 0, 0, 0, 0, 'sin(t)'],
              [0, 0, 0, 'cos(t)', 0, 0],
              [0, 0, 0, 0, 0, 0],
              [0, 0, 0, 0, 0, 'sin(t)'],
              [0, 0, 0, 0, 0, 0]]
    # DESIGN description Delta A = E F(t) G_a, F^T F <= I (seed 000, Sec. 2):
    # E = G_a = diag{0.5, ..., 0.5}. The simulated Delta A above violates it:
    # ||E^-1 Delta A G_a^-1||_2 = 4 max(|cos t|, sqrt(2) |sin t|) up to 4 sqrt(2) = 5.66.
    uncertainty:
      E: &E_half [[0.5, 0, 0, 0, 0, 0],
                  [0, 0.5, 0, 0, 0, 0],
                  [0, 0, 0.5, 0, 0, 0],
                  [0, 0, 0, 0.5, 0, 0],
                  [0, 0, 0, 0, 0.5, 0],
                  [0, 0, 0, 0, 0, 0.5]]
      G_a: *E_half
  # Initial states as printed (notes: lost minus signs are possible; taken positive).
  initial_states:
    - [3.0, 2.0, 2.0, 0.0, 1.0, 2.0]
    - [3.0, 4.0, 6.0, 2.0, 4.0, 3.0]
    - [5.0, 3.0, 3.0, 4.0, 2.0, 2.0]
    - [4.0, 0.0, 3.0, 3.0, 2.0, 2.0]
    - [2.0, 5.0, 3.0, 3.0, 1.0, 4.0]
    - [3.0, 1.0, 3.0, 0.0, 4.0, 4.0]
  # omega_i(t) = omega~(t) (20 + i)/20, omega~ = [0.18, 0.24, 0.12, 0.27, 0.31, 0.16]
  # * wbar(t), wbar as in Example 1: 10 on [10, 10.5), 8 on [10.5, 11), 12 on [11, 11.5),
  # 6 on [11.5, 12), else 0 (notes Sec. 7). Signs as printed (alternating signs cannot be
  # excluded); half-open intervals (pulse) where the paper's are closed at both ends.
  disturbance:
    - '0.18*(10*pulse(t, 10, 10.5) + 8*pulse(t, 10.5, 11) + 12*pulse(t, 11, 11.5) + 6*pulse(t, 11.5, 12))*(20 + i)/20'
    - '0.24*(10*pulse(t, 10, 10.5) + 8*pulse(t, 10.5, 11) + 12*pulse(t, 11, 11.5) + 6*pulse(t, 11.5, 12))*(20 + i)/20'
    - '0.12*(10*pulse(t, 10, 10.5) + 8*pulse(t, 10.5, 11) + 12*pulse(t, 11, 11.5) + 6*pulse(t, 11.5, 12))*(20 + i)/20'
    - '0.27*(10*pulse(t, 10, 10.5) + 8*pulse(t, 10.5, 11) + 12*pulse(t, 11, 11.5) + 6*pulse(t, 11.5, 12))*(20 + i)/20'
    - '0.31*(10*pulse(t, 10, 10.5) + 8*pulse(t, 10.5, 11) + 12*pulse(t, 11, 11.5) + 6*pulse(t, 11.5, 12))*(20 + i)/20'
    - '0.16*(10*pulse(t, 10, 10.5) + 8*pulse(t, 10.5, 11) + 12*pulse(t, 11, 11.5) + 6*pulse(t, 11.5, 12))*(20 + i)/20'

formation:
  variables:
    phi: '(i - 1)*pi/3'            # phi_i = (i - 1) pi / 3
  # h_i = [5 sin, 2 cos, 5 cos, -2 sin, 5 sin, 2 cos](0.4t + phi_i) (the text's typo
  # 'h_21' read as h_i2); the minus sign of h_i4 is restored (notes Sec. 7: Eq. (15)
  # needs h_i4 = d/dt h_i3). E-N projection: a regular hexagon of radius 5.
  offsets:
    - '5*sin(0.4*t + phi)'
    - '2*cos(0.4*t + phi)'
    - '5*cos(0.4*t + phi)'
    - '-2*sin(0.4*t + phi)'
    - '5*sin(0.4*t + phi)'
    - '2*cos(0.4*t + phi)'
  # r(t) = [t^2/60, t/30, t/5, 1/5, t/5, 1/5] (consistent). The paper's psi_i,
  # [-0.8 sin(0.4t + phi_i) + 1/30, -0.8 cos(0.4t + phi_i), -0.8 sin(0.4t + phi_i)]
  # (minus signs restored), is what the controller computes from Eq. (14).
  reference:
    - 't**2/60'
    - 't/30'
    - 't/5'
    - '1/5'
    - 't/5'
    - '1/5'
  feasibility_tolerance: 1.0e-6

graphs:
  # CHOICE: the paper's G1, G2, G3 are only drawn in its Fig. 5, which is not in the text;
  # these three are our design. Edges are [receiver, sender] (the receiver uses the
  # sender's information), weight 1. Each has a directed spanning tree (Assumption A1,
  # checked at load time).
  modes:
    # Mode 1: bidirectional ring 1 - 2 - 3 - 4 - 5 - 6 - 1 (undirected, every agent a root).
    - name: ring2
      edges: [[2, 1], [1, 2], [3, 2], [2, 3], [4, 3], [3, 4], [5, 4], [4, 5], [6, 5], [5, 6],
              [1, 6], [6, 1]]
    # Mode 2: agent 1 broadcasts to 2, 4 and 6; 2 relays to 3 and 4 to 5; 6 also
    # listens to 5. Root: agent 1 only.
    - name: star_relay
      edges: [[2, 1], [4, 1], [6, 1], [3, 2], [5, 4], [6, 5]]
    # Mode 3: a directed chain rooted at agent 6: 6 -> 5 -> 4 -> 3 -> 2 -> 1 (the weakest
    # connectivity: one path, eigenvalues all 1). Root: agent 6 only.
    - name: chain_root6
      edges: [[5, 6], [4, 5], [3, 4], [2, 3], [1, 2]]

switching:
  # Seed 000, Eq. (1) with sojourn-dependent rates between the Example 3 bounds (notes
  # Sec. 3 table, 1/s): 0.2 <= l12 <= 0.8, 0.1 <= l13 <= 0.6, 0.5 <= l21 <= 1.1,
  # 0.5 <= l23 <= 1.32, 1.0 <= l31 <= 1.9, 1.2 <= l32 <= 2.1. CHOICE: the paper gives
  # only the bounds; lambda(h) = low + (high - low) min(h / h_ref, 1) with h_ref = 1 s
  # (core/switching.py, SojournRates).
  law: sojourn_rates
  initial_mode: 1                 # sigma(0) = 1 as in the paper
  rates_low: [[0.0, 0.2, 0.1],
              [0.5, 0.0, 0.5],
              [1.0, 1.2, 0.0]]
  rates_high: [[0.0, 0.8, 0.6],
               [1.1, 0.0, 1.32],
               [1.9, 2.1, 0.0]]
  h_ref: 1.0                      # s; CHOICE
  interpolation: ramp

links:
  # Printed tau(t) = 0.6 + 0.6 sin(t pi / 2); read as sin(t - pi/2) (notes Sec. 4: it
  # gives max |tau'| = 0.6 = mu_bar exactly and tau(0) = 0 as Assumption A3 asks), i.e.
  # tau(t) = 0.6 - 0.6 cos t, tau_bar = 1.2 s. The same tau(t), measured from the
  # sender's stamp, acts on every link.
  delay: {type: function, expr: '0.6 - 0.6*cos(t)', max: 1.2, mu_bar: 0.6}
  loss: {type: none}              # the paper has no packet loss

# Failure distribution, seed 000, Eqs. (4)-(5), on every agent and channel j = 1, 2, 3:
# rho~_ij = 0.8, E{xi_ij(k) = 1} = 0.3; agents 1-3: 0.65 <= rho_ij < 0.8 (serious),
# agents 4-6: 0.7 <= rho_ij < 0.8; all: 0.8 <= rho_bar_ij <= 0.9 (minor). CHOICE: the
# paper gives no onset (faults present from t = 0) and never defines how often xi_ij(k)
# is redrawn (notes Sec. 2): we redraw every 1.0 s.
faults:
  - {agent: 1, channel: 1, type: failure_distribution, rho_min: 0.65, rho_tilde: 0.8, rho_max: 0.9, serious_prob: 0.3, redraw_period: 1.0, start: 0.0}
  - {agent: 1, channel: 2, type: failure_distribution, rho_min: 0.65, rho_tilde: 0.8, rho_max: 0.9, serious_prob: 0.3, redraw_period: 1.0, start: 0.0}
  - {agent: 1, channel: 3, type: failure_distribution, rho_min: 0.65, rho_tilde: 0.8, rho_max: 0.9, serious_prob: 0.3, redraw_period: 1.0, start: 0.0}
  - {agent: 2, channel: 1, type: failure_distribution, rho_min: 0.65, rho_tilde: 0.8, rho_max: 0.9, serious_prob: 0.3, redraw_period: 1.0, start: 0.0}
  - {agent: 2, channel: 2, type: failure_distribution, rho_min: 0.65, rho_tilde: 0.8, rho_max: 0.9, serious_prob: 0.3, redraw_period: 1.0, start: 0.0}
  - {agent: 2, channel: 3, type: failure_distribution, rho_min: 0.65, rho_tilde: 0.8, rho_max: 0.9, serious_prob: 0.3, redraw_period: 1.0, start: 0.0}
  - {agent: 3, channel: 1, type: failure_distribution, rho_min: 0.65, rho_tilde: 0.8, rho_max: 0.9, serious_prob: 0.3, redraw_period: 1.0, start: 0.0}
  - {agent: 3, channel: 2, type: failure_distribution, rho_min: 0.65, rho_tilde: 0.8, rho_max: 0.9, serious_prob: 0.3, redraw_period: 1.0, start: 0.0}
  - {agent: 3, channel: 3, type: failure_distribution, rho_min: 0.65, rho_tilde: 0.8, rho_max: 0.9, serious_prob: 0.3, redraw_period: 1.0, start: 0.0}
  - {agent: 4, channel: 1, type: failure_distribution, rho_min: 0.7, rho_tilde: 0.8, rho_max: 0.9, serious_prob: 0.3, redraw_period: 1.0, start: 0.0}
  - {agent: 4, channel: 2, type: failure_distribution, rho_min: 0.7, rho_tilde: 0.8, rho_max: 0.9, serious_prob: 0.3, redraw_period: 1.0, start: 0.0}
  - {agent: 4, channel: 3, type: failure_distribution, rho_min: 0.7, rho_tilde: 0.8, rho_max: 0.9, serious_prob: 0.3, redraw_period: 1.0, start: 0.0}
  - {agent: 5, channel: 1, type: failure_distribution, rho_min: 0.7, rho_tilde: 0.8, rho_max: 0.9, serious_prob: 0.3, redraw_period: 1.0, start: 0.0}
  - {agent: 5, channel: 2, type: failure_distribution, rho_min: 0.7, rho_tilde: 0.8, rho_max: 0.9, serious_prob: 0.3, redraw_period: 1.0, start: 0.0}
  - {agent: 5, channel: 3, type: failure_distribution, rho_min: 0.7, rho_tilde: 0.8, rho_max: 0.9, serious_prob: 0.3, redraw_period: 1.0, start: 0.0}
  - {agent: 6, channel: 1, type: failure_distribution, rho_min: 0.7, rho_tilde: 0.8, rho_max: 0.9, serious_prob: 0.3, redraw_period: 1.0, start: 0.0}
  - {agent: 6, channel: 2, type: failure_distribution, rho_min: 0.7, rho_tilde: 0.8, rho_max: 0.9, serious_prob: 0.3, redraw_period: 1.0, start: 0.0}
  - {agent: 6, channel: 3, type: failure_distribution, rho_min: 0.7, rho_tilde: 0.8, rho_max: 0.9, serious_prob: 0.3, redraw_period: 1.0, start: 0.0}

observer:
  type: none                       # full-state feedback as in the paper (x_hat = y = x)
  compensate: false

controller:
  type: delayed_consensus_tracker
  # Eq. (7) literally: u^F = F~ u + psi, psi bypasses the actuator fault.
  fault_on_feedforward: false
  # The paper's printed Theorem 3 gains (notes Sec. 7 table), one pair per mode, each
  # K = [[a, b, 0, 0, 0, 0], [0, 0, a, b, 0, 0], [0, 0, 0, 0, c, d]]; signs as printed
  # (positive, stabilising under u = -K e). They were designed for the paper's Fig. 5
  # graphs, which we do not have; the loader checks them on ours like every gain
  # (delay-free Eq. (16) Hurwitz at every mode and effectiveness vertex).
  gains:
    K1:
      - [[1.2673, 2.5783, 0, 0, 0, 0],           # K_11 (mode 1)
         [0, 0, 1.2673, 2.5783, 0, 0],
         [0, 0, 0, 0, 0.9958, 2.4141]]
      - [[0.6254, 1.5878, 0, 0, 0, 0],           # K_21 (mode 2)
         [0, 0, 0.6254, 1.5878, 0, 0],
         [0, 0, 0, 0, 0.4757, 1.5334]]
      - [[0.3330, 1.0448, 0, 0, 0, 0],           # K_31 (mode 3)
         [0, 0, 0.3330, 1.0448, 0, 0],
         [0, 0, 0, 0, 0.2605, 1.0671]]
    K2:
      - [[0.0022, 0.0164, 0, 0, 0, 0],           # K_12 (mode 1)
         [0, 0, 0.0022, 0.0164, 0, 0],
         [0, 0, 0, 0, 0.0020, 0.0161]]
      - [[0.0016, 0.0136, 0, 0, 0, 0],           # K_22 (mode 2)
         [0, 0, 0.0016, 0.0136, 0, 0],
         [0, 0, 0, 0, 0.0006, 0.0149]]
      - [[0.0011, 0.0044, 0, 0, 0, 0],           # K_32 (mode 3)
         [0, 0, 0.0011, 0.0044, 0, 0],
         [0, 0, 0, 0, 0.0004, 0.0059]]

# Parameters of 'ft-formation design' (design/delayed_consensus_hinf.py), validated by that tool.
design:
  H: [[1, 0, 0, 0, 0, 0], [0, 0, 1, 0, 0, 0], [0, 0, 0, 0, 1, 0]]   # z_i = H (x_i - h_i - r), positions (notes Sec. 7)
  method: delayed_consensus_hinf_uncertain_faults
  gamma: 5.5                      # H-infinity level (Example 3)
  c4: 0.8
  delta: [0.1, 0.1, 0.1]          # delta_1 = delta_2 = delta_3 = 0.1
  tau_bar: 1.2                    # s, as tau(t) above
  mu_bar: 0.6
  vertices: 2                     # K = 2 vertices of Eq. (28)-(29), notes Sec. 3
  solver: clarabel                # first where the LMI is small enough (seed000.CLARABEL_MAX_DIM)
  E: *E_half                      # as agents.model.uncertainty
  G_a: *E_half
