# Pull-out at hand-picked points: sweep.zip and sweep.points instead of a full grid.
# The paper's power grasp (cylinder r = 20 mm at (0, 62.5) mm on the arm). The closing speed and
# the contact timeout go together (a slower ramp needs longer to reach the cylinder): they are
# zipped, so the sweep takes (4 deg/s, 60 s) and (2 deg/s, 120 s), never 4 deg/s with 120 s. The
# grip and the pull speed are three chosen points, not the 3 x 2 grid of their values.
# Points run grid outermost, then the zip, then the listed points: 2 x 3 = 6 trials, in the
# order (4, 60) with each point, then (2, 120) with each point.
name: pullout_zip_points
description: >
  Power grasp of a cylinder (r = 20 mm) at (0, 62.5) mm on the arm; F1 then F2 ramp until
  contact and hold with e_des = mu * e_tr, then the arm pulls the cylinder out along -Y over
  120 mm. The ramp slope and the contact timeout are zipped; mu and the pull speed are listed
  points. Records the peak pull-out force.
parameters:
  mu: 1
  slope_deg_s: 4.0
  timeout_s: 60
  speed_mm_s: 50
sweep:
  zip:
    slope_deg_s: [4.0, 2.0]
    timeout_s: [60, 120]
  points:
    - {mu: 1, speed_mm_s: 50}
    - {mu: 3, speed_mm_s: 20}
    - {mu: 5, speed_mm_s: 50}
object:
  radius_mm: 20
  height_mm: 84
  x_mm: 0
  y_mm: 62.5
  mount: arm
steps:
  - kind: ramp
    finger: F1
    slope_deg_s: ${slope_deg_s}
  - kind: wait_for_contact
    finger: F1
    timeout_s: ${timeout_s}
    then_mu: ${mu}
  - kind: ramp
    finger: F2
    slope_deg_s: ${slope_deg_s}
  - kind: wait_for_contact
    finger: F2
    timeout_s: ${timeout_s}
    then_mu: ${mu}
  - kind: wait
    id: settle
    duration_s: 5
  - kind: pull
    id: pull
    axis: -Y
    speed_mm_s: ${speed_mm_s}
    distance_mm: 120
  - kind: release
    finger: both
measures:
  peak_pullout_N:
    signal: F_N
    reduce: max
    from: {step: pull}
    to: {step: pull, edge: end}
