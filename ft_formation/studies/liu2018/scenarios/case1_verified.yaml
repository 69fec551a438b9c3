# Seed 004, Case 1 (Sec. V) with the package's VERIFIED design instead of the paper's
# printed gains (those are in case1_printed.yaml; the decentralised baseline of
# the paper's ref. [15] in case1_decentralised.yaml).
# Paper: Liu, Jiang, Patton, Zhang, IEEE TCNS 2018; numbers from
# ../shared/papers/notes_004.md, Sec. 5.1.
#
# Model, graph, faults, initial states and the fault re-parametrisation F_r = B V are
# those of case1_printed.yaml (its header lists every reading and choice).
# What differs, all departures from the paper:
# * The paper's design route is infeasible here (ft-formation design with
#   method output_coupled_constant_lmi says why: rank(C F) < q makes Omega_c3 of LMI (15) vanish,
#   and Q_c0 B = B Q~ (Eq. (20)) needs N_B^T A N_B Hurwitz, which fails).
# * Gains from `ft-formation design ft_formation/studies/liu2018/scenarios/case1_verified.yaml`
#   (design/output_coupled_ftc_verified.py), four steps: (1) UIO H, J_1 with a FULL Lyapunov
#   matrix (not diag(P_c1, P_c2)), which lifts the rank(C F) condition; (2) K_x from the
#   dual LMI He(A X - B Y) + 2 beta X < 0 (X = Q_c0^-1, Y = K_x X) instead of the
#   equality (20); (3) K_g by a local search that speeds up the disagreement modes;
#   (4) the certificate: the bounded-real inequality of the whole 3-agent closed loop
#   (Eq. (14)) with the gains as designed, re-checked in numpy.
# * C_ecf is mapped onto f_r (see design.Cecf).
# * The observer starts at the true initial state, like every scenario here.

name: liu2018_case1_verified
description: >-
  Seed 004, Case 1: three quadrotor attitude agents (yaw, pitch, roll), path graph
  2-1-3, motor-voltage faults f_12 and f_34, UIO with the fault re-parametrised onto
  range(B), constant-gain distributed FTC of Eq. (12) with gains of the package's
  verified design (design/output_coupled_ftc_verified.py), certified for the whole closed loop.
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
  # DEPARTURE (as case1_printed.yaml): F = B V, the fault re-parametrised onto
  # range(B).
  F: [[0, 0, 0],
      [0, 0, 0],
      [0, 0, 0],
      [-0.1304, 0, 0],
      [0, 0.847, 0],
      [0, 0, 0.847]]
  file: gains/case1_verified.yaml   # H, J_1 of the verified design
  compensate: true    # -K_f f_hat of Eq. (12)

controller:
  type: output_coupled_constant
  g: 1.0              # 5.1.5
  gains: {file: gains/case1_verified.yaml}   # K_x, K_g of the verified design

design:
  # ft-formation design ft_formation/studies/liu2018/scenarios/case1_verified.yaml (writes the file above).
  method: output_coupled_verified
  out: gains/case1_verified.yaml
  gamma: 0.1                      # gamma_c (5.1.5), only compared against
  Cxc0: [[1, 0, 1, 1, 0, 1]]      # 5.1.5
  Cecx: [[1, 1, 1, 0, 1, 1]]      # 5.1.5
  # C_ecf = [1.5, 1.5, 0, 0.5] weights f; with f = V f_r (the identifiable part) the
  # weight on f_r is C_ecf V = [2.5, 0, -0.5].
  Cecf: [[2.5, 0, -0.5]]
  decay: 0.5                      # Re eig(A - B K_x) < -0.5
  observer_decay: 0.5             # Re eig(M) < -0.5
  observer_gain_bound: 1000.0
  coupling_gain_bound: 2.0
