# Tracking validation: reproduces the paper's Fig. 3 (free fingers tracking triangular
# references shifted in time) and its contact thresholds. Paper: 80 % of |e_t| below 3.88 deg
# (F1) and 4.71 deg (F2). Twin (default sim rig, seeds 0-4): F1_error_p80_deg 3.80 to 3.96,
# F2_error_p80_deg 4.64 to 4.90 (seed 0: 3.91 / 4.64). Then a rising ramp on free fingers must
# not report a contact (twin: none at any of those seeds).
name: tracking_validation
description: >
  Free fingers (no object) track triangular bending references, F2 shifted 2 s after F1;
  the 80th percentile of |e_t| per finger is the contact threshold e_tr. A final rising ramp
  with the contact detector armed checks that free motion never looks like a contact.
parameters:
  amplitude_deg: 40
  period_s: 20
  cycles: 3
steps:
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
  - kind: wait
    duration_s: 3
  - kind: ramp
    id: free_ramp
    finger: both
    slope_deg_s: 4
    to_deg: 60
  - kind: wait
    id: free_hold
    duration_s: 20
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
  F1_false_contact:
    signal: F1_contact
    reduce: max
    from: {step: free_ramp}
    to: {step: free_hold, edge: end}
  F2_false_contact:
    signal: F2_contact
    reduce: max
    from: {step: free_ramp}
    to: {step: free_hold, edge: end}
