format: ft_formation/gains
version: 2
kind: output_coupled_adaptive
scenario: liu2018_case2_verified
method: output_coupled_verified
gains:
  Kx:
  - - 5.784290643883804
    - 1.9169758408893585
    - 7.418688198005621
    - 1.1506441711760598
  Ld:
  - - 0.26371264566886893
    - 0.055240800405251714
  Xi:
  - - 0.15952614262369655
    - 0.033416493098933825
  - - 0.03627965908711929
    - 0.007599625726399961
  H:
  - - 0.9970135688716835
    - -0.004497258616472993
  - - 11.778227092845757
    - -1.5522560198230864
  - - 1.0274514867617428
    - -0.4670635131222351
  - - -0.016976188374996603
    - 0.7374983475869438
  - - 0.5885091753175133
    - 1.2725751729423092
  J1:
  - - 12.31345568641597
    - 0.01646140419441119
  - - 0.9261028930838241
    - 0.6800375977598379
  - - 0.0775163296649476
    - 3.02013233221604
  - - 0.027310560580619227
    - 9.324190449749192
  - - 0.0650175215527211
    - 11.198738293225363
meta:
  law: node
  gamma_certified: 1.2359972761372753
  gamma_baseline: 0.8279221205380918
  d_box:
  - 0.0
  - 2.0
  cancellation_residual: 0.7656563772193201
  steps:
  - name: observer
    status: optimal
    solver: CLARABEL
    time_s: 0.029
    value: 3.4495783660192503
    min_margin: 0.020259286937208937
  - name: state feedback
    status: optimal
    solver: CLARABEL
    time_s: 0.018
    value: 11.53743110680838
    min_margin: 7.448250683578897e-08
  - name: coupling
    status: optimal
    solver: scipy Nelder-Mead
    time_s: 0.012
    value: 4.738901697898304
    min_margin: 0.5005181826476699
  - name: certificate
    status: optimal
    solver: CLARABEL
    time_s: 16.522
    value: 1.2359972761372753
    min_margin: 3.9580618137662014e-07
  - name: baseline (K_g = 0)
    status: optimal
    solver: CLARABEL
    time_s: 0.785
    value: 0.8279221205380918
    min_margin: 1.0499794954228087e-07
