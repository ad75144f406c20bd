# Step response of F1's force hold, with windows that start and end at events (issue 15).
name: step_response_events
description: >
  Fixed cylinder (r = 20 mm) on the load cell at (0, 150) mm. F1 ramps to contact and holds
  with mu = 2, then steps to mu = 4 (a hold step: the mu_set event); F2 then ramps to contact,
  and both fingers are released. The measures read the step response of F1's bending from the
  mu step to F2's switch to force mode, the time and impulse of the grasp force, and F1's
  bending at the force's peak.
parameters:
  slope_deg_s: 4.0
object: {radius_mm: 20, x_mm: 0, y_mm: 150, mount: loadcell}
steps:
  - {kind: ramp, finger: F1, slope_deg_s: '${slope_deg_s}'}
  - {kind: wait_for_contact, finger: F1, timeout_s: 60, then_mu: 2}
  - {kind: wait, duration_s: 3}
  - {kind: hold, finger: F1, mu: 4, duration_s: 6}
  - {kind: ramp, finger: F2, slope_deg_s: '${slope_deg_s}'}
  - {kind: wait_for_contact, finger: F2, timeout_s: 60, then_mu: 2}
  - {kind: wait, duration_s: 3}
  - {kind: release, finger: both}
  - {kind: wait, duration_s: 2}
measures:
  F1_reach_20deg_s:          # when F1's bending first crosses 20 deg (trial time, s)
    signal: F1_y_deg
    reduce: crossing_t
    level: 20
  F1_rise_s:                 # the step from mu = 2 to mu = 4, until F2 takes force control
    signal: F1_y_deg
    reduce: rise_time
    from: {event: mu_set}
    to: {event: mode, finger: F2, to: force}
  F1_settling_s:
    signal: F1_y_deg
    reduce: settling_time
    band_pct: 5
    from: {event: mu_set}
    to: {event: mode, finger: F2, to: force}
  F1_overshoot_pct:
    signal: F1_y_deg
    reduce: overshoot_pct
    from: {event: mu_set}
    to: {event: mode, finger: F2, to: force}
  F1_error_crossings:        # sign changes of e_f while F1 holds alone
    signal: F1_error_deg
    reduce: count_crossings
    level: 0
    from: {event: mu_set}
    to: {event: contact, finger: F2}
  Fy_peak_t_s:               # when the grasp force peaks (over forces.csv)
    signal: Fy_N
    reduce: argmax_t
  F1_y_at_Fy_peak_deg:       # F1's bending at that instant (interpolated between two ticks)
    signal: F1_y_deg
    at_max_of: Fy_N
  Fy_impulse_Ns:             # the grasp force's integral from F1's contact to the release
    signal: Fy_N
    reduce: integral
    from: {event: contact, finger: F1}
    to: {event: release, nth: 1}
  F1_retouch_t_s:            # a second contact of F1 never happens: empty, with the reason
    signal: t_s
    reduce: first
    from: {event: contact, finger: F1, nth: 2}
