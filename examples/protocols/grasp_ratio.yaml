# Force sharing between two fingers: how much of the final grasp force does the second finger
# add? F1 closes on a cylinder fixed on the load cell and holds with e_des = mu * e_tr; 10 s
# later F2 does the same. `ratio` is a derived measure (docs: "Derived measures"): the mean Fy
# with both fingers holding over the mean with F1 alone. `expect:` checks every trial: F1's
# bending at contact (the cylinder sits where the paper's rig puts it) and the ratio, which
# comes out between 2 and 3 on the twin. `sglab check` runs one trial per sweep point.
name: grasp_ratio
description: >
  Fixed cylinder (r = 20 mm) on the load cell at (0, 150) mm. F1 ramps to contact and holds
  with e_des = mu * e_tr; 10 s later F2 does the same. Records Fy with F1 alone and with both
  fingers, their ratio (derived), the force per unit of mu, and checks them with expect:.
parameters:
  mu: 4
  slope_deg_s: 4.0
sweep:
  grid:
    mu: [2, 3, 4]
  repeats: 2
object:
  radius_mm: 20
  x_mm: 0
  y_mm: 150
  mount: loadcell
steps:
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
    id: both_hold
    duration_s: 10
  - kind: release
    finger: both
measures:
  Fy_F1_N:
    signal: Fy_N
    reduce: mean
    from: {step: f1_alone, offset_s: 5}
    to: {step: f1_alone, edge: end}
  Fy_both_N:
    signal: Fy_N
    reduce: mean
    from: {step: both_hold, offset_s: 5}
    to: {step: both_hold, edge: end}
  F1_contact_bending_deg:
    signal: F1_y_deg
    reduce: first
    from: {event: contact, finger: F1}
  ratio:
    expr: "Fy_both_N / Fy_F1_N"
  Fy_per_mu_N:
    expr: "Fy_both_N / mu"
expect:
  F1_contact_bending_deg: {min: 20, max: 40}
  ratio: {approx: 2.3, rel: 0.25}
  Fy_per_mu_N: {approx: 0.03, abs: 0.01}
check:
  trials: one_per_point
