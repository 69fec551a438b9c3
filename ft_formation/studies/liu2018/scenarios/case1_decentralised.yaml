# Seed 004, Case 1 with the BASELINE of the paper's ref. [15] (Lan & Patton): the
# decentralised integrated FE/FTC u_i = -K_x x_hat_i - K_f f_hat_i, no neighbour term,
# which the paper's Figs. 5-7 compare with the hierarchical scheme. Everything else is
# ft_formation/studies/liu2018/scenarios/case1_printed.yaml (same model, faults, observer with the fault
# re-parametrised onto range(B), initial states, printed K_x); only `name`,
# `description` and the `controller` section differ. The paper does not print [15]'s
# gain; we use its printed K_x of Eq. (12) for both, so the comparison isolates the
# neighbour term g K_g sum_j a_ij (y_i - y_j). The header of that file lists every
# reading and choice (notes_004 Sec. 5.1).
#
name: liu2018_case1_decentralised
description: >-
  Seed 004, Case 1 with ref. [15]'s decentralised FE/FTC baseline (no neighbour term):
  three quadrotor attitude agents, motor-voltage faults f_12 and f_34, UIO with the fault
  re-parametrised onto range(B), the paper's printed K_x.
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
  type: decentralised_ftc  # ref. [15]: u_i = -K_x x_hat_i - K_f f_hat_i
  gains:
    Kx: [[0.0344, 0.1587, 0.0516, -0.3533, 3.4160, 0.3700],
         [-0.5903, -0.1130, -0.5768, -0.8790, -3.1430, 0.0057],
         [1.1491, -0.1178, 1.3891, 1.8240, -0.8156, 3.0232],
         [-0.5929, 0.0720, -0.8636, -0.5913, 0.5423, -3.3977]]
