# design_delay_dependent: the design run of the delay-dependent gains (Case 1 scenario,
# sign-fixed gains as the start); `ft-formation design` this file to re-make
# ../gains/delay_dependent.yaml
#
# Paper: Journal of Control Science and Engineering 2022, article 1850090 (NSFC grant
# 61973278), Section 5; readings of the garbled OCR from ../shared/papers/notes_001.md.
# Agent 1 is the leader ("node 0"), agents 2-5 are the paper's followers 1-4.
#
# From the paper (with the notes' readings): plant Eq. (44) with a21 = -1.71,
# a22 = -0.178, a23 = -12.2, a33 = -6.67, A_d(3,3) = -3.35; B = E = [0; 0; 6.67],
# F = [0.2; 0.2; 0.2] (our model key C), C = [0 1 0; 0 0 1] (our Cy); d = 2; the ring of
# Eq. (45) (4->1, 1->2, 2->3, 3->4 in the paper's numbering) with pinning
# G = diag(1, 0, 1, 0) as edges from the leader of weight 1; 0-100 s; constant faults at 10 s, f_1 = 1 and f_4 = 2 (Eq. (48), notes' reading).
# Gains: the printed (46) and (47) with the sign fixes of notes Sec. 8: D_f -> -D_f (observer
# error max Re -0.331 at d = 2) and D_k(1) -> +33.2715 (FTC -0.286).
#
# CHOICES (the paper gives none of these):
# * r(t) = 0.2 (constant). The open-loop plant is unstable at d = 2 (rightmost root
#   0.206 +- 1.48i, notes Sec. 8), so any r(t) that excites the unstable mode makes the
#   leader grow like e^(0.2 t); the leader therefore starts at the equilibrium of r = 0.2,
#   x* = -(A + A_d)^-1 B 0.2 (written to 16 digits), with the constant history x*, and
#   stays there. Its outputs y_0 = (-0.5204, 0.1331) are what the followers track.
# * d_i(t) = 0.05 sin(0.8 t + i) on follower i (agent ids 2-5), none on the leader.
# * Initial states: x* plus 0.2 on x1 (agent 2), 0.3 on x2 (agent 3), -0.2 on x1 and 0.1
#   on x3 (agent 4), -0.3 on x2 (agent 5); every history is the agent's own constant
#   initial state. Observers start at the true state and history (e_x(0) = 0).
# * The leader runs the same observer (no in-neighbour: its y_0 - yhat_0 stays 0), so
#   that the followers' g_i (y_i - yhat_i) term of Eq. (5) is an ordinary neighbour term.
# * 500 Hz control rate, 1 sub-step (h = 2 ms, the delay = 1000 sub-steps): the inner
#   loop -6.67 (1 + 56 deg_i) of D_k (47) needs dt < 2.7 ms in sampled form
#   (core/controllers/dynamic_compensation_ftc.py). Links: no artificial delay or loss
#   (the paper has none); a neighbour value arrives one period late (transport).
# * "Without FTC" (Figs. 4-5): the same law without the -B^+E fhat term
#   (observer.compensate: false in the follower type).
name: jcse2022_design_delay_dependent
description: >-
  Leader and four followers with a state delay d = 2 (Eq. (44)), Case 1
  faults on followers 1 and 4, distributed fault estimation and dynamic-compensation FTC
  (signfixed gains).
duration: 100.0
rate: 500.0
seed: 1

agents:
  types:
    leader:
      model:
        type: linear_state_delay
        A: [[-0.0227, 1.0, -0.0002], [-1.71, -0.178, -12.2], [0.0, 0.0, -6.67]]
        A_d: [[-0.5, 0.0, 0.0], [0.5, -0.5, 0.5], [0.0, 0.0, -3.35]]
        B: [[0.0], [0.0], [6.67]]
        E: [[0.0], [0.0], [6.67]]
        C: [[0.2], [0.2], [0.2]]
        Cy: [[0, 1, 0], [0, 0, 1]]
        delay: 2.0
        substeps: 1
      components: [x1, x2, x3]
      outputs: [y1, y2]
      observer:
        type: relative_error_fault_observer
        compensate: false
        A_f: [[-98.4895, -0.0112, -0.0977], [-0.0109, -98.0100, 0.2348], [-0.0976, 0.2383, -98.2363]]
        B_f: [[-2.3121, 2.2697], [28.5611, -25.7432], [-69.8578, 97.7782]]
        C_f: [[53.0, -74.5, 154.7]]
        D_f: [[86.8803, 114.7595]]
      controller:
        type: open_loop
        input: [0.2]
        payload: output
    follower:
      model:
        type: linear_state_delay
        A: [[-0.0227, 1.0, -0.0002], [-1.71, -0.178, -12.2], [0.0, 0.0, -6.67]]
        A_d: [[-0.5, 0.0, 0.0], [0.5, -0.5, 0.5], [0.0, 0.0, -3.35]]
        B: [[0.0], [0.0], [6.67]]
        E: [[0.0], [0.0], [6.67]]
        C: [[0.2], [0.2], [0.2]]
        Cy: [[0, 1, 0], [0, 0, 1]]
        delay: 2.0
        substeps: 1
      components: [x1, x2, x3]
      outputs: [y1, y2]
      observer:
        type: relative_error_fault_observer
        compensate: true
        A_f: [[-98.4895, -0.0112, -0.0977], [-0.0109, -98.0100, 0.2348], [-0.0976, 0.2383, -98.2363]]
        B_f: [[-2.3121, 2.2697], [28.5611, -25.7432], [-69.8578, 97.7782]]
        C_f: [[53.0, -74.5, 154.7]]
        D_f: [[86.8803, 114.7595]]
      controller:
        type: dynamic_compensation_ftc
        input: [0.2]
        gains:
          A_k: [[-0.3139, 0.0294, 0.0008], [0.0297, -0.5474, -0.0015], [0.0027, 0.0, -0.5770]]
          B_k: [[0.0032, -0.0054], [-0.0440, 0.0707], [0.2329, 0.3992]]
          C_k: [[-0.2882, 0.2756, 2.5922]]
          D_k: [[33.2715, -56.1697]]
  members: [leader, follower, follower, follower, follower]
  initial_states:
    - [-0.9957121473325232, -0.520432112664203, 0.13313373253493016]
    - [-0.7957121473325232, -0.520432112664203, 0.13313373253493016]
    - [-0.9957121473325232, -0.220432112664203, 0.13313373253493016]
    - [-1.1957121473325232, -0.520432112664203, 0.23313373253493016]
    - [-0.9957121473325232, -0.820432112664203, 0.13313373253493016]
  disturbance: [[0], ['0.05*sin(0.8*t + 1)'], ['0.05*sin(0.8*t + 2)'],
                ['0.05*sin(0.8*t + 3)'], ['0.05*sin(0.8*t + 4)']]

formation:
  leader: 1
  components: [x1, x2, x3]
  position: [x2, x3]
  offsets: [0, 0, 0]

graphs:
  modes:
    - name: ring_pinned
      edges: [[2, 1, 1.0], [2, 5], [3, 2], [4, 3], [4, 1, 1.0], [5, 4]]

faults:
  - {agent: 2, channel: 1, type: bias, value: 1.0, start: 10.0}
  - {agent: 5, channel: 1, type: bias, value: 2.0, start: 10.0}

# ft-formation design: the delay-dependent descriptor/Jensen design at d = 2
# (design/delay_dependent_lmi.py), started from the sign-fixed gains above (certified at
# d = 2 by the same functional); writes the gains the case*_designed scenarios read.
# From scratch (the plant alone, no printed gains: a static start of least spectral
# abscissa, design/delay_static_start.py), as the study's report compares it:
#   ft-formation design design_delay_dependent.yaml --start spectral_search \
#     --out ../gains/from_scratch.yaml
design:
  method: delay_dependent_fe_ftc
  delta1: 2.5
  gamma1: 2.0
  iterations: 2
  step: 0.2
  start: type_gains
  out: ../gains/delay_dependent.yaml
