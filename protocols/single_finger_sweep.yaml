# Single-finger force modulation: reproduces the paper's Fig. 7 (normal force of F1 vs. mu on
# the fixed cylinder at (0, 150) mm). Paper: roughly linear, < ~0.1 N at mu = 0, ~0.25 N at
# mu = 5, with a spread that grows with mu. Twin (default sim rig, seeds 0-4, means of the 5
# repeats): 0.010 to 0.015 N at mu = 0, 0.247 to 0.276 N at mu = 5, R^2 0.96 to 0.98.
name: single_finger_sweep
description: >
  F1 alone ramps to contact with the fixed cylinder (r = 20 mm) on the load cell at (0, 150) mm
  and holds with e_des = mu e_tr. Sweeps mu over 0..5 with 5 repeats; records the settled
  contact force.
parameters:
  mu: 0
  slope_deg_s: 4.0
sweep:
  grid:
    mu: {start: 0, stop: 5, step: 1}
  repeats: 5
object:
  radius_mm: 20
  x_mm: 0
  y_mm: 150
  mount: loadcell
steps:
  - kind: prompt
    message: Place the cylinder on the load cell at (0, 150) mm.
  - kind: ramp
    finger: F1
    slope_deg_s: ${slope_deg_s}
  - kind: wait_for_contact
    finger: F1
    timeout_s: 60
    then_mu: ${mu}
  - kind: wait
    id: settle
    duration_s: 10
  - kind: release
    finger: F1
measures:
  contact_force_N:
    signal: F_N
    reduce: mean
    from: {step: settle, offset_s: 5}
    to: {step: settle, edge: end}
