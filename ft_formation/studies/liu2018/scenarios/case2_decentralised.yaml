# Seed 004, Case 2 with the BASELINE of the paper's ref. [15] (Lan & Patton): the
# decentralised integrated FE/FTC u_i = -K_x x_hat_i - K_f f_hat_i, no neighbour term,
# which the paper's Figs. 8-11 compare with the node-based scheme. Everything else is
# ft_formation/studies/liu2018/scenarios/case2_printed.yaml (same model, line interaction, faults, observer,
# initial states, printed K_x); only `name`, `description` and the `controller` section
# differ. The paper does not print [15]'s gain; we use the printed K_x of Eq. (21) for
# both, so the comparison isolates the adaptive neighbour term. The header of that file
# lists every reading and choice (notes_004 Sec. 5.2).
#
name: liu2018_case2_decentralised
description: >-
  Seed 004, Case 2 with ref. [15]'s decentralised FE/FTC baseline (no neighbour term):
  three-machine power system coupled by sin(delta_i - delta_j) line terms, steam-valve
  faults, UIO, the paper's printed K_x.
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
  type: decentralised_ftc  # ref. [15]: u_i = -K_x x_hat_i - K_f f_hat_i
  gains:
    Kx: [[0.2097, 0.0856, 1.9222, -0.6742]]
