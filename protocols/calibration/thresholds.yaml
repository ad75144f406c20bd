# Contact thresholds: the paper's Sec. III design process, step 3 (Fig. 3). Free fingers track
# triangular references; `sglab identify RUN_DIR` takes e_tr per finger as the 80th percentile
# of |e_t| and writes it to calibration.yaml (the report draws the CDF). Paper: 3.88 deg (F1),
# 4.71 deg (F2). Twin (default sim rig, seeds 0-4): 3.80 to 3.96 and 4.64 to 4.90 deg, the rig's
# e_tr within 5 % (tests/report/test_report_identify_thresholds.py).
name: thresholds
description: >
  Free fingers (no object) track triangular bending references, F2 shifted 2 s after F1; the
  chosen percentile of |e_t| per finger becomes its contact threshold e_tr.
parameters:
  amplitude_deg: 40
  period_s: 20
  cycles: 3
steps:
  - kind: prompt
    message: Remove every object from between the fingers.
  - kind: triangle
    id: tri_f1
    finger: F1
    amplitude_deg: ${amplitude_deg}
    period_s: ${period_s}
    cycles: ${cycles}
    wait: false
  - kind: triangle
    id: tri_f2
    finger: F2
    amplitude_deg: ${amplitude_deg}
    period_s: ${period_s}
    cycles: ${cycles}
    delay_s: 2
  - kind: release
    finger: both
measures:
  F1_error_p80_deg:
    signal: F1_error_deg
    reduce: percentile
    q: 80
    abs: true
    from: {step: tri_f1}
    to: {step: tri_f2, edge: end}
  F2_error_p80_deg:
    signal: F2_error_deg
    reduce: percentile
    q: 80
    abs: true
    from: {step: tri_f2, offset_s: 2}
    to: {step: tri_f2, edge: end}
