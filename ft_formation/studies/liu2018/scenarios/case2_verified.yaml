# Seed 004, Case 2 (Sec. V) with the package's VERIFIED design instead of the paper's
# printed gains (those are in case2_printed.yaml; the decentralised baseline of
# the paper's ref. [15] in case2_decentralised.yaml).
# Paper: Liu, Jiang, Patton, Zhang, IEEE TCNS 2018; numbers from
# ../shared/papers/notes_004.md, Sec. 5.2.
#
# Model, graph, interaction, faults and initial states are those of
# case2_printed.yaml (its header lists every reading and choice), except:
# * The printed Theorem 4.2 (LMI (25)) and Corollary 4.1 (LMI (31)) are infeasible:
#   their Young bounds leave I (x) He(Q_d0 A) alone, so A must be Hurwitz, and A has the
#   rotor-angle integrator at 0 (ft-formation design with method output_coupled_adaptive_lmi /
#   output_coupled_adaptive_lmi_lambda2 shows it).
# * The interaction bound of Assumption 2.2 is the provable Cauchy-Schwarz bound, not
#   the printed L_a (x) C_a^T C_a (see interaction.bound).
# * Gains from `ft-formation design ft_formation/studies/liu2018/scenarios/case2_verified.yaml`
#   (design/output_coupled_ftc_verified.py): (1) UIO with a full Lyapunov matrix and the
#   interaction channel attenuated; (2) K_x by the dual LMI, robust to every xi within
#   the bound; (3) L_d by a local search on the disagreement modes at d_i = alpha,
#   Xi_d = C^T+ Q_d0 B L_d as in Theorem 4.2; (4) the bounded-real certificate of the
#   whole closed loop (Eq. (24)) at all 8 vertices of d_i in [0, 2] with one common
#   Lyapunov matrix, so it holds for any time variation of d_i(t) inside that box. The
#   paper's own argument needs Q_d0 B L_d = C^T Xi_d, which our gains do not satisfy
#   (the residual is in the gains file); the box certificate does not need it, but it
#   needs the run to keep d_i(t) in [0, 2], which the report checks.

name: liu2018_case2_verified
description: >-
  Seed 004, Case 2: three-machine power system coupled by sin(delta_i - delta_j) line
  terms, complete communication graph, steam-valve faults, UIO, node-based adaptive FTC
  of Eqs. (21)-(22) with gains of the package's verified design, certified for every
  d_i(t) in [0, 2].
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
  # DEPARTURE: the bound that provably holds for this term (Cauchy-Schwarz with
  # |sin z| <= |z|; core/interaction.py), instead of the printed L_a (x) C_a^T C_a, which
  # fails (ratio up to about 1.9, unbounded along the near-consensus direction).
  bound: cauchy_schwarz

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
  file: gains/case2_verified.yaml   # H, J_1 of the verified design
  compensate: true  # -K_f f_hat of Eq. (21)

controller:
  type: output_coupled_adaptive
  tau: 1.0          # CHOICE: tau_i (not given)
  d0: 1.0           # CHOICE: d_i(0) (not given); inside the certified box [0, 2]
  gains: {file: gains/case2_verified.yaml}   # K_x, L_d, Xi_d

design:
  # ft-formation design ft_formation/studies/liu2018/scenarios/case2_verified.yaml (writes the file above).
  method: output_coupled_verified
  out: gains/case2_verified.yaml
  gamma: 0.1                      # gamma_d (5.2.6), only compared against
  alpha: 1.0                      # 5.2.6
  Cxc0: [[0.01, 0.1, 0.15, 1]]    # C_xd0 (5.2.6)
  Cecx: [[1, 1, 0.11, 0]]         # C_edx: garbled '[110.110]'; the notes' first candidate
  Cecf: [[0.1]]                   # C_edf (5.2.6)
  decay: 3.0                      # K_x: Re eig < -3 against every admissible xi
  observer_decay: 3.0             # Re eig(M) < -3 (slower designs fail the certificate:
                                  # the loop xi -> observer error -> K e -> x has too much
                                  # gain; 2.0 / 2.0 certifies only d_i in [0.5, 1.5])
  observer_gain_bound: 10000.0
  coupling_gain_bound: 2.0
  d_box: [0.0, 2.0]               # the certificate holds while every d_i(t) is in here
