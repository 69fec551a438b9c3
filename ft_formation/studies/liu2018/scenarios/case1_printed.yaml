# Seed 004, Case 1 (Sec. V): three quadrotor attitude agents (Quanser-type 3-DOF hover)
# with the constant-gain distributed FTC of Eq. (12) and the paper's PRINTED gains.
# Paper: Liu, Jiang, Patton, Zhang, "Hierarchical Structure-based Fault Estimation and
# Fault-tolerant Control for Multi-agent Systems", IEEE TCNS 2018. Every number is read
# from ../shared/papers/notes_004.md, Sec. 5.1 (section numbers below); each reading of a
# garbled passage and each of our choices is commented where it is used.
#
# Departures and choices, in one place:
# * A = [[0, I3], [0, 0]]: the second block row is lost in the OCR, the only reading
#   consistent with the model (33) (notes 5.1.2).
# * B(6,3) printed 0.42365, read 0.4235 (pitch and roll have the same l K_f / J; 5.1.2).
# * K_x read as a 4x6 gain from 8 printed lines of 3 numbers in print order, entry (4,4)
#   printed '--0.5913' read -0.5913; K_g entries '04990 01092' read 0.4990, 0.1092
#   (5.1.6).
# * L = path 2-1-3 (the middle printed row is lost; symmetry and zero row sums force it;
#   5.1.3). Fixed graph, both directions, unit weights.
# * Faults (5.1.4): F = B, additive in the motor voltages, i.e. our 'bias' fault type in
#   input units. sat(.) is not defined by the paper: we read the standard UNIT
#   saturation, sat(z) = clip(z, -1, 1), so after the switch f_12 = 0.05 sat(0.1 sin 0.5t)
#   = 0.005 sin(0.5t) (tiny); a sign-like reading would instead give a +-0.05 square wave
#   (the range of the paper's Fig. 4 hints at that). Switch at t = 8 s (f_12) and 20 s
#   (f_34); the boundary point is immaterial.
# * OBSERVER: the UIO cannot be built for the printed case. With F = B (q = 4) the
#   augmented system has the direction w = [0_6; 1_4] (equal offsets on all four motors,
#   B 1_4 = 0) with Abar w = 0 and Cbar w = Cbar Abar w = 0, so M = Gamma Abar - J1 Cbar
#   has the eigenvalue 0 for EVERY H, J1 (notes 6.3.1; core/uio.py raises UioDesignError).
#   That fault component has no effect on the plant and cannot be estimated. Our fix,
#   the least-bad honest one we found: re-parametrise the fault onto range(B),
#   F_r = B V with V = [[1, 1, 0], [1, -1, 0], [-1, 0, 1], [-1, 0, -1]] (the yaw, pitch
#   and roll voltage patterns, a basis of the row space of B, orthogonal to 1_4):
#   F_r = [0; 0; 0; diag(-0.1304, 0.847, 0.847)], n x 3, full column rank, and
#   B f = F_r f_r for every input-units fault f (matching condition rank(B, F_r) =
#   rank(B) = 3 holds exactly). The UIO then estimates f_r and reports
#   f_hat = B^+ F_r f_r = the projection of f onto the row space of B: f_hat_12 tends to
#   0.75 f_12 and the three other channels of agent 1 to -0.25 f_12 (notes 6.3.1), while
#   B f_hat = B f, so the compensation -K_f f_hat (K_f = B^+ F_r) still cancels the whole
#   effect of the fault. rank(C F_r) = 0 < 3 (outputs are angles, faults act on
#   accelerations), so the paper's LMI for H, J1 is infeasible (Omega_c3 = He(-X5 C F)
#   vanishes): the observer gains are our pole placement (core/uio.py design_placement,
#   poles from -3 to -6). The LMI-infeasibility story of the printed case belongs to the
#   design tool (ft-formation design, design/output_coupled_ftc_*.py).
# * Not given by the paper (5.1.7), our choices: initial states (small angles, zero
#   rates, below), duration 30 s (the last switch is at 20 s), rate 100 Hz, observer
#   initial state = the true initial state (as every scenario here), no delay, no loss.

name: liu2018_case1_printed
description: >-
  Seed 004, Case 1: three quadrotor attitude agents (yaw, pitch, roll), path graph
  2-1-3, motor-voltage faults f_12 and f_34, UIO with the fault re-parametrised onto
  range(B), constant-gain distributed FTC of Eq. (12) with the paper's printed K_x, K_g.
duration: 30.0       # s; our choice (the paper gives no length; the last switch is at 20 s)
rate: 100.0          # Hz; our choice (the paper simulates in continuous time)
seed: 0

agents:
  count: 3
  # x_i = [psi, theta, phi, psi', theta', phi'] (rad, rad/s); u_i = [V_f, V_b, V_r, V_l] (V).
  model:
    A: [[0, 0, 0, 1, 0, 0],
        [0, 0, 0, 0, 1, 0],
        [0, 0, 0, 0, 0, 1],
        [0, 0, 0, 0, 0, 0],
        [0, 0, 0, 0, 0, 0],
        [0, 0, 0, 0, 0, 0]]
    B: [[0, 0, 0, 0],
        [0, 0, 0, 0],
        [0, 0, 0, 0],
        [-0.0326, -0.0326, 0.0326, 0.0326],
        [0.4235, -0.4235, 0, 0],
        [0, 0, 0.4235, -0.4235]]         # B(6,3) printed 0.42365, read 0.4235 (5.1.2)
    Cy: [[1, 0, 0, 0, 0, 0],             # C = [I3 0]: the three angles are measured
         [0, 1, 0, 0, 0, 0],
         [0, 0, 1, 0, 0, 0]]
  # CHOICE (not in the paper): small initial angles, zero rates.
  initial_states:
    - [0.10, -0.05, 0.08, 0.0, 0.0, 0.0]
    - [-0.06, 0.04, -0.05, 0.0, 0.0, 0.0]
    - [0.05, 0.07, -0.03, 0.0, 0.0, 0.0]

formation:          # seed 004 regulates every agent to the origin
  offsets: [0, 0, 0, 0, 0, 0]
  reference: [0, 0, 0, 0, 0, 0]

graphs:
  modes:
    - name: path_2_1_3            # L = [[2, -1, -1], [-1, 1, 0], [-1, 0, 1]] (5.1.3)
      edges: [[1, 2], [2, 1], [1, 3], [3, 1]]

switching: {law: fixed}

faults:             # 5.1.4; sat(z) read as clip(z, -1, 1) (see the header)
  - agent: 1
    channel: 2      # behind motor of quadrotor 1
    type: bias
    value: 'abs(0.1*sin(0.5*t)) if t < 8 else 0.05*clip(0.1*sin(0.5*t), -1, 1)'
  - agent: 3
    channel: 4      # left motor of quadrotor 3
    type: bias
    value: 'abs(0.2*sin(0.5*t)) if t < 20 else 0.1*clip(0.2*sin(0.5*t), -1, 1)'

observer:
  type: uio
  # DEPARTURE (see the header): F = B V, the fault re-parametrised onto range(B).
  F: [[0, 0, 0],
      [0, 0, 0],
      [0, 0, 0],
      [-0.1304, 0, 0],
      [0, 0.847, 0],
      [0, 0, 0.847]]
  design: placement   # the paper's LMI is infeasible here: rank(C F) = 0 (notes 6.3.1)
  compensate: true    # -K_f f_hat of Eq. (12)

controller:
  type: output_coupled_constant
  g: 1.0              # 5.1.5
  gains:
    Kx: [[0.0344, 0.1587, 0.0516, -0.3533, 3.4160, 0.3700],
         [-0.5903, -0.1130, -0.5768, -0.8790, -3.1430, 0.0057],
         [1.1491, -0.1178, 1.3891, 1.8240, -0.8156, 3.0232],
         [-0.5929, 0.0720, -0.8636, -0.5913, 0.5423, -3.3977]]
    Kg: [[0.2917, -0.1152, 0.2727],
         [0.4990, 0.1092, -0.4821],
         [-0.6530, -0.0167, -0.8455],
         [-0.1378, 0.0227, 0.0905]]
