# Seed 004, Case 2 (Sec. V): three-machine power system with the node-based (adaptive
# coupling) distributed FTC of Eqs. (21)-(22) and the paper's PRINTED gains, the machines
# coupled physically by their transmission lines (the interaction term xi_i of Eq. (1)).
# Paper: Liu, Jiang, Patton, Zhang, "Hierarchical Structure-based Fault Estimation and
# Fault-tolerant Control for Multi-agent Systems", IEEE TCNS 2018. Every number is read
# from ../shared/papers/notes_004.md, Sec. 5.2 (section numbers below); each reading of a
# garbled passage and each of our choices is commented where it is used.
#
# Departures and choices, in one place:
# * A(4,2) printed 0.6366 without a sign; we restore -0.6366 (5.2.2): the entries match
#   the standard turbine/governor model (H = 5.1 s, D = 3, T_M = 0.35 s, T_E = 0.1 s,
#   R = 0.05), whose governor droop feedback is -1/(R omega_0 T_E) = -0.6366, and with
#   +0.6366 the open loop would have an eigenvalue at +1.018.
# * C is NOT given by the paper; C = [[1, 0, 0, 0], [0, 0, 0, 1]] (measure the rotor
#   angle and the valve aperture) is an ASSUMPTION, the minimal choice consistent with
#   p = 2 (L_d is 1x2), observability (Delta delta is an integrator) and rank(C F) = q
#   (5.2.2).
# * F = B (steam-valve input fault, q = 1), additive: our 'bias' fault type.
# * L = K_3 (the middle printed row is garbled; 5.2.3), unit weights.
# * Interaction (5.2.4): xi_i = sum_j w_ij sin(Delta delta_i - Delta delta_j). Two
#   readings are INFERENCES, not the paper's words: it enters the Delta omega row (the
#   paper writes xi_i as a scalar; physically it is the swing equation's line-power
#   term), and the line weights are w_ij = -(L_a)_ij (the unit communication weights
#   would violate the printed bound by a factor of about 3). The bound of Assumption 2.2
#   is the printed E^T E = L_a (x) C_a^T C_a with sym(L_a) clipped to PSD (L_a is not
#   symmetric as printed). The loader checks the bound numerically and WARNS: along the
#   near-consensus direction of the rotor angles sym(L_a) is 0 after clipping while xi
#   is not (Scenario.interaction_report).
# * Faults (5.2.5): f_1, f_3 have the shapes of Case 1's f_12, f_34 with sat(z) read as
#   the unit saturation clip(z, -1, 1) (a sign-like reading would give a square wave of
#   +-0.05 / +-0.1); f_2 = 0.2, then 0.1 from 40 s.
# * OBSERVER: the observer block of LMI (15)/(25) at the paper's gamma_d = 0.1 and
#   eps_1d = 1 is infeasible here (solver status 'infeasible' for every candidate reading
#   of the garbled C_edx, 5.2.6; feasible only with eps1 = 100, which ignores the
#   interaction channel). Our choice: pole placement (core/uio.py design_placement,
#   poles from -3 to -6). Like the paper's UIO it does not know xi_i (decentralised
#   estimation, Eq. (4)), so the interaction biases the estimates.
# * Controller (5.2.7): printed K_x, Xi_d, L_d read as in the notes. tau_i = 1 and
#   d_i(0) = 1 are our choices (not given). d_i is integrated by forward Euler once per
#   control period (core/controllers/output_coupled_ftc.py).
# * Not given by the paper, our choices: initial states (rotor-angle deviations, below),
#   rate 100 Hz, observer initial state = the true initial state, no delay, no loss.
#   Duration 80 s as the paper's Figs. 9-11.

name: liu2018_case2_printed
description: >-
  Seed 004, Case 2: three-machine power system coupled by sin(delta_i - delta_j) line
  terms, complete communication graph, steam-valve faults, UIO, node-based adaptive FTC
  of Eqs. (21)-(22) with the paper's printed K_x, Xi_d, L_d.
duration: 80.0       # s; the time axis of the paper's Figs. 9-11
rate: 100.0          # Hz; our choice (the paper simulates in continuous time)
seed: 0

agents:
  count: 3
  # x_i = [Delta delta (rad), Delta omega (rad/s), Delta P_m (p.u.), Delta X_e (p.u.)].
  model:
    A: [[0, 1, 0, 0],
        [0, -0.2941, 30.7999, 0],
        [0, 0, -2.8571, 2.8571],
        [0, -0.6366, 0, -10]]            # A(4,2): sign restored (see the header)
    B: [[0], [0], [0], [10]]
    Cy: [[1, 0, 0, 0],                   # ASSUMPTION (the paper gives no C; 5.2.2)
         [0, 0, 0, 1]]
  # CHOICE (not in the paper): the rotor angles start apart, everything else at 0.
  initial_states:
    - [0.10, 0.0, 0.0, 0.0]
    - [-0.05, 0.0, 0.0, 0.0]
    - [0.05, 0.0, 0.0, 0.0]

formation:          # seed 004 regulates every agent to the origin
  offsets: [0, 0, 0, 0]
  reference: [0, 0, 0, 0]

graphs:
  modes:
    - name: complete_K3           # L = [[2, -1, -1], [-1, 2, -1], [-1, -1, 2]] (5.2.3)
      edges: [[1, 2], [1, 3], [2, 1], [2, 3], [3, 1], [3, 2]]

switching: {law: fixed}

interaction:        # 5.2.4 (the readings are inferences, see the header)
  type: sin_coupling
  state: 1          # Delta delta inside sin
  row: 2            # enters the Delta omega row
  weights: [[0, 0.3299, 0.3299],  # physical lines w_ij = -(L_a)_ij, NOT the comm graph
            [0.2772, 0, 0.2772],
            [0.3299, 0.2772, 0]]
  bound:
    La: [[0.6598, -0.3299, -0.3299],
         [-0.2772, 0.5544, -0.2772],
         [-0.3299, -0.2772, 0.6071]]
    Ca: [[1, 0, 0, 0]]

faults:             # 5.2.5; sat(z) read as clip(z, -1, 1)
  - agent: 1
    channel: 1
    type: bias
    value: 'abs(0.1*sin(0.5*t)) if t < 8 else 0.05*clip(0.1*sin(0.5*t), -1, 1)'
  - agent: 2
    channel: 1
    type: bias
    value: '0.2 if t < 40 else 0.1'
  - agent: 3
    channel: 1
    type: bias
    value: 'abs(0.2*sin(0.5*t)) if t < 20 else 0.1*clip(0.2*sin(0.5*t), -1, 1)'

observer:
  type: uio         # F = B (default)
  design: placement # the paper's observer LMI is infeasible at gamma = 0.1, eps1 = 1
  compensate: true  # -K_f f_hat of Eq. (21)

controller:
  type: output_coupled_adaptive
  tau: 1.0          # CHOICE: tau_i (not given)
  d0: 1.0           # CHOICE: d_i(0) (not given)
  gains:
    Kx: [[0.2097, 0.0856, 1.9222, -0.6742]]
    Ld: [[-0.0022, -0.0451]]
    Xi: [[0.0474, 0.9518],
         [0.0456, 0.9153]]
