# Light touch: reproduces the paper's Fig. 4 (gentle two-finger contact, mu = 0).
# Fixed cylinder r = 20 mm on the load cell at (0, 150) mm; F1 ramps to contact and holds
# with e_des = 0, then F2 does the same. Forces stay small. Paper (Fig. 4): 0.006 N with F1
# alone, 0.03 N with both. Twin (default sim rig, seeds 0-4): F1_contact_force_N 0.0025 to
# 0.015 N, grasp_force_N 0.006 to 0.012 N (seed 0: 0.0025 / 0.012).
name: light_touch
description: >
  Fixed cylinder (r = 20 mm) on the load cell at (0, 150) mm. F1 ramps until contact and holds
  gently (mu = 0); 10 s later F2 does the same. Records the settled force with F1 alone and
  with both fingers in contact.
parameters:
  mu: 0
  slope_deg_s: 4.0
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
    id: f1_alone
    duration_s: 10
  - kind: ramp
    finger: F2
    slope_deg_s: ${slope_deg_s}
  - kind: wait_for_contact
    finger: F2
    timeout_s: 60
    then_mu: ${mu}
  - kind: wait
    id: both_settle
    duration_s: 10
  - kind: release
    finger: both
measures:
  F1_contact_force_N:
    signal: F_N
    reduce: mean
    from: {step: f1_alone, offset_s: 5}
    to: {step: f1_alone, edge: end}
  grasp_force_N:
    signal: F_N
    reduce: mean
    from: {step: both_settle, offset_s: 5}
    to: {step: both_settle, edge: end}
