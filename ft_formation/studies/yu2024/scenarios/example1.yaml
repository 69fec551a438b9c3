# Seed 000, Example 1 (comparison with Cheng [11]): four agents, fixed topology,
# time-varying delay and a pulse disturbance, no faults, no uncertainty.
# Paper: Yu et al., Drones 2024, 8(12), 778. Every number is read from
# ../shared/papers/notes_000.md (Sec. 4 and Sec. 7); each reading of a garbled passage
# is commented where it is used.

name: yu2024_example1
description: >-
  Seed 000, Example 1: N = 4 double integrators, fixed Laplacian, tau(t) = 0.2 - 0.2 cos t,
  pulse disturbance on 10-12 s, the paper's gains K1, K2; full-state feedback, no faults.
duration: 20.0       # s; Fig. 1 shows t = 0-20 s
rate: 100.0          # Hz; our choice (the paper simulates in continuous time)
seed: 0              # nothing random in this scenario (fixed topology, no loss)

agents:
  count: 4
  # x_i = [east pos, east vel, north pos, north vel] (notes Sec. 7, Example 1).
  model:
    A: [[0, 1, 0, 0],
        [0, 0, 0, 0],
        [0, 0, 0, 1],
        [0, 0, 0, 0]]
    B: [[0, 0],            # B^T = [0 1 0 0; 0 0 0 1], q = 2
        [1, 0],
        [0, 0],
        [0, 1]]
    C: [[1, 0, 0, 0],      # C = I_4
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
    - [20.0, 16.0, 13.0, 13.6]
    - [13.0, 19.0, 13.5, 12.0]
    - [18.0, 16.0, 18.6, 8.2]
    - [11.6, 6.8, 8.8, 12.0]
  # omega_i(t) = [0.5, 0.32, 0.24, 0.18]^T * wbar(t) * (20 + i) / 20 with
  # wbar = 10 on [10, 10.5), 8 on [10.5, 11), 12 on [11, 11.5), 6 on [11.5, 12), else 0.
  # Signs as printed (notes: alternating signs cannot be excluded). The paper's intervals
  # are closed at both ends; we use half-open ones (pulse) so each instant has one value.
  disturbance:
    - '0.5*(10*pulse(t, 10, 10.5) + 8*pulse(t, 10.5, 11) + 12*pulse(t, 11, 11.5) + 6*pulse(t, 11.5, 12))*(20 + i)/20'
    - '0.32*(10*pulse(t, 10, 10.5) + 8*pulse(t, 10.5, 11) + 12*pulse(t, 11, 11.5) + 6*pulse(t, 11.5, 12))*(20 + i)/20'
    - '0.24*(10*pulse(t, 10, 10.5) + 8*pulse(t, 10.5, 11) + 12*pulse(t, 11, 11.5) + 6*pulse(t, 11.5, 12))*(20 + i)/20'
    - '0.18*(10*pulse(t, 10, 10.5) + 8*pulse(t, 10.5, 11) + 12*pulse(t, 11, 11.5) + 6*pulse(t, 11.5, 12))*(20 + i)/20'

formation:
  variables:
    phi: '(i - 1)*pi/2'            # phi_i = (i - 1) pi / 2
  # h_i = [1.8 sin(0.6t + phi), 1.08 cos(0.6t + phi), 1.1 cos(0.7t + phi),
  #        -0.77 sin(0.7t + phi)]; the minus sign of h_i4 is restored (notes Sec. 7:
  # Eq. (15) requires h_i4 = d/dt h_i3; the text prints '0.77 sin').
  offsets:
    - '1.8*sin(0.6*t + phi)'
    - '1.08*cos(0.6*t + phi)'
    - '1.1*cos(0.7*t + phi)'
    - '-0.77*sin(0.7*t + phi)'
  # r(t) = [t/11, 1/11, t^2/200, t/100] (consistent: r1' = r2, r3' = r4).
  reference:
    - 't/11'
    - '1/11'
    - 't**2/200'
    - 't/100'
  feasibility_tolerance: 1.0e-6

graphs:
  modes:
    # Fixed graph G-bar, Laplacian with signs restored from zero row sums (notes Sec. 7):
    # edges (i <- j) 1<-4, 2<-1, 2<-4, 3<-2, 4<-1; eigenvalues {0, 1, 2, 2}; root agent 1.
    - name: G_bar
      laplacian: [[1, 0, 0, -1],
                  [-1, 2, 0, -1],
                  [0, -1, 1, 0],
                  [-1, 0, 0, 1]]

switching:
  law: fixed                       # one mode for the whole run
  schedule: [[0.0, 1]]

links:
  # Printed tau(t) = 0.2 + 0.2 sin(t pi 2); read as sin(t - pi/2) (notes Sec. 4: it gives
  # max |tau'| = 0.2 = mu_bar exactly and tau(0) = 0 as Assumption A3 asks), i.e.
  # tau(t) = 0.2 - 0.2 cos t, tau_bar = 0.4 s.
  delay: {type: function, expr: '0.2 - 0.2*cos(t)', max: 0.4, mu_bar: 0.2}
  loss: {type: none}               # the paper has no packet loss

faults: []                         # Example 1 has no faults (F~ = I)

observer:
  type: none                       # full-state feedback as in the paper (x_hat = y = x)
  compensate: false

controller:
  type: delayed_consensus_tracker
  # Eq. (7) literally: u^F = F~ u + psi, psi bypasses the fault (irrelevant without faults).
  fault_on_feedforward: false
  gains:
    # Reported gains for the single mode ("by solving LMIs (26)", notes Sec. 7); checked
    # at load time like every gain.
    K1: [[16.0204, 7.2694, 0, 0],
         [0, 0, 16.0204, 7.2694]]
    K2: [[0.3360, 0.0699, 0, 0],
         [0, 0, 0.3360, 0.0699]]

# Parameters of 'ft-formation design' (design/delayed_consensus_hinf.py), validated by that tool.
# Example 1 is designed with Theorem 1 (LMIs (26)-(27), one fixed mode, no faults, E = 0).
design:
  H: [[1, 0, 0, 0], [0, 0, 1, 0]]   # z_i = H (x_i - h_i - r), positions (notes Sec. 7)
  method: delayed_consensus_hinf_known_rates
  gamma: 12.5                     # H-infinity level (Example 1)
  c4: 0.84
  delta: [0.8]                    # delta_1 = 0.8 (the only delta of Theorem 1)
  tau_bar: 0.4                    # s, as tau(t) above
  mu_bar: 0.2
