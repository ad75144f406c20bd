# Preshape, grip until the force holds, then open to a bending: the motion and waiting steps.
# move_to drives a finger to a bending in either direction and blocks until the measured
# bending is there; wait_until blocks until a sample column has met a condition for a while;
# a ramp falls as well as rises. Fixed cylinder r = 20 mm on the load cell at (0, 150) mm,
# which F1 reaches (F2 only preshapes and opens).
name: preshape_grip_open
description: >
  Both fingers preshape to 15 deg. F1 ramps onto the cylinder and holds with mu; once the
  plate force has stayed above 0.08 N for 1 s, F1 is released and, once it has fallen below
  20 deg, moved to 10 deg (open). F2 ramps down to 0 deg. Records the grip force while it
  held and how long the opening move took.
parameters:
  mu: 2
  preshape_deg: 15
sweep:
  grid: {mu: [2, 4]}
object:
  radius_mm: 20
  x_mm: 0
  y_mm: 150
  mount: loadcell
steps:
  - kind: move_to          # up from 0 deg; blocks until both are within 1 deg of 15 deg
    id: preshape
    finger: both
    bending_deg: ${preshape_deg}
    slope_deg_s: 5
    tolerance_deg: 1
    timeout_s: 10
  - kind: ramp
    finger: F1
    slope_deg_s: 4
  - kind: wait_for_contact
    finger: F1
    timeout_s: 30
    then_mu: ${mu}
  - kind: wait_until       # the force must stay above 0.08 N for 1 s without a break
    id: grip
    signal: F_N
    above: 0.08
    for_s: 1
    timeout_s: 10
  - kind: release
    finger: F1
  - kind: wait_until       # the vented finger falls back off the cylinder
    signal: F1_y_deg
    below: 20
    timeout_s: 10
  - kind: move_to          # down from where the finger is; fails the trial if not there in 10 s
    id: open
    finger: F1
    bending_deg: 10
    slope_deg_s: 5
    timeout_s: 10
  - kind: ramp             # a falling ramp: to_deg below the live reference
    finger: F2
    slope_deg_s: 5
    to_deg: 0
  - kind: wait
    duration_s: 4
measures:
  grip_force_N:
    signal: F_N
    reduce: mean
    from: {step: grip}
    to: {step: grip, edge: end}
  open_move_s:
    signal: t_s
    reduce: delta
    from: {step: open}
    to: {step: open, edge: end}
  F1_open_deg:
    signal: F1_y_deg
    reduce: last
  F2_final_deg:
    signal: F2_y_deg
    reduce: last
