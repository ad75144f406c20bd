# Asymmetric grasp of a free object: reproduces the paper's Fig. 8. The cylinder stands free on
# the plate at (12.5, 150) mm, so F2 must bend further to reach it. Gentle contact (mu = 0) does
# not move it; modulating both fingers to mu = 4 moves it by about a centimetre.
name: asymmetric_grasp
description: >
  Free cylinder (r = 20 mm) on the plate at (12.5, 150) mm. F1 then F2 close with mu = 0
  (the object must stay put), then both fingers modulate to mu = 4 (the object moves).
parameters:
  mu_gentle: 0
  mu_modulated: 4
  slope_deg_s: 4.0
object:
  radius_mm: 20
  x_mm: 12.5
  y_mm: 150
  mount: plate
  fixed: false
steps:
  - kind: prompt
    message: Stand the cylinder free on the plate at (12.5, 150) mm.
  - kind: ramp
    finger: F1
    slope_deg_s: ${slope_deg_s}
  - kind: wait_for_contact
    finger: F1
    timeout_s: 60
    then_mu: ${mu_gentle}
  - kind: wait
    duration_s: 10
  - kind: ramp
    finger: F2
    slope_deg_s: ${slope_deg_s}
  - kind: wait_for_contact
    finger: F2
    timeout_s: 60
    then_mu: ${mu_gentle}
  - kind: wait
    id: gentle
    duration_s: 5
  - kind: hold
    id: modulated
    finger: both
    mu: ${mu_modulated}
    duration_s: 15
  - kind: release
    finger: both
measures:
  # The object's displacement in the rig frame (+X toward F1, +Y toward the fingertips), from
  # where it stood at the start of the trial; the paper's Fig. 8 reads about (+0.5, -10) mm here.
  displacement_gentle_mm:
    signal: obj_disp_mm
    reduce: last
    to: {step: gentle, edge: end}
  displacement_x_mm:
    signal: obj_x_mm
    reduce: delta
    to: {step: modulated, edge: end}
  displacement_y_mm:
    signal: obj_y_mm
    reduce: delta
    to: {step: modulated, edge: end}
  # Still moving at the end of the hold? The object's travel over its last 2 s (mm, per axis).
  drift_x_mm:
    signal: obj_x_mm
    reduce: delta
    from: {step: modulated, edge: end, offset_s: -2}
    to: {step: modulated, edge: end}
  drift_y_mm:
    signal: obj_y_mm
    reduce: delta
    from: {step: modulated, edge: end, offset_s: -2}
    to: {step: modulated, edge: end}
  # F2 settles at mu = 4: the spread of its force error over the last 5 s of the hold.
  F2_error_std_deg:
    signal: F2_error_deg
    reduce: std
    from: {step: modulated, edge: end, offset_s: -5}
    to: {step: modulated, edge: end}
