# Identification: the paper's Sec. III design process, step 1. A pseudo-random duty sequence on
# each free finger in open loop; `sglab identify RUN_DIR` then fits the 2nd-order ARX model
# A(z) y = B(z) d from duty (dead zone removed) to bending and writes calibration.yaml. The dead
# zone removed is the rig's d_bias (20 %) unless `--dead-zone` gives the valve's own: the twin's
# valves sit at 20.5 % (F1) and 20.8 % (F2), and with them identify gives back the twin's plants
# within 5 % (with 20 %, the small a2 of F1 comes out 6.7 % high).
name: identify
description: >
  Free fingers (no object). Each finger in turn is driven open loop with a pseudo-random
  three-level duty sequence (25, 50, 75 %) above the valve dead zone, for ARX identification.
parameters:
  duration_s: 300
steps:
  - kind: prompt
    message: Remove every object from between the fingers.
  - kind: prbs
    id: prbs_f1
    finger: F1
    levels_pct: [25, 50, 75]
    bit_s: 0.1
    duration_s: ${duration_s}
    seed: 1
  - kind: wait
    duration_s: 3
  - kind: prbs
    id: prbs_f2
    finger: F2
    levels_pct: [25, 50, 75]
    bit_s: 0.1
    duration_s: ${duration_s}
    seed: 2
  - kind: wait
    duration_s: 3
measures:
  # how far each sequence bent its finger: a quick check of the excitation's range
  F1_max_y_deg:
    signal: F1_y_deg
    reduce: max
    from: {step: prbs_f1}
    to: {step: prbs_f1, edge: end}
  F2_max_y_deg:
    signal: F2_y_deg
    reduce: max
    from: {step: prbs_f2}
    to: {step: prbs_f2, edge: end}
  # the identified model itself, per finger (sglab identify RUN_DIR writes it to calibration.yaml)
  F1_a1: {identify: arx, finger: F1, output: a1, from: {step: prbs_f1}, to: {step: prbs_f1, edge: end}}
  F1_a2: {identify: arx, finger: F1, output: a2, from: {step: prbs_f1}, to: {step: prbs_f1, edge: end}}
  F1_b1: {identify: arx, finger: F1, output: b1, from: {step: prbs_f1}, to: {step: prbs_f1, edge: end}}
  F1_b2: {identify: arx, finger: F1, output: b2, from: {step: prbs_f1}, to: {step: prbs_f1, edge: end}}
  F1_fit_pct: {identify: arx, finger: F1, output: fit_pct, from: {step: prbs_f1}, to: {step: prbs_f1, edge: end}}
  F2_a1: {identify: arx, finger: F2, output: a1, from: {step: prbs_f2}, to: {step: prbs_f2, edge: end}}
  F2_a2: {identify: arx, finger: F2, output: a2, from: {step: prbs_f2}, to: {step: prbs_f2, edge: end}}
  F2_b1: {identify: arx, finger: F2, output: b1, from: {step: prbs_f2}, to: {step: prbs_f2, edge: end}}
  F2_b2: {identify: arx, finger: F2, output: b2, from: {step: prbs_f2}, to: {step: prbs_f2, edge: end}}
  F2_fit_pct: {identify: arx, finger: F2, output: fit_pct, from: {step: prbs_f2}, to: {step: prbs_f2, edge: end}}
