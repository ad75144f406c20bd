# Regrasp cycles: three grasp/release cycles on a fixed cylinder, written once with repeat:.
# With preshape_deg > 0 both fingers first close quickly to that bending (the steps with
# when: run only then); each hold lasts a little longer than the one before (${cycle}).
name: regrasp_cycles
description: >
  Fixed cylinder (r = 20 mm) on the load cell at (0, 150) mm. Three times: optionally preshape
  both fingers, ramp both to contact, hold with e_des = mu * e_tr, release and let them open.
  Compares the settled grasp force of the first and the last cycle, without and with a preshape.
parameters:
  mu: 1
  slope_deg_s: 4.0
  preshape_deg: 0         # > 0: close quickly to this bending first
  hold_s: 6
sweep:
  grid:
    preshape_deg: [0, 10]
object:
  radius_mm: 20
  x_mm: 0
  y_mm: 150
  mount: loadcell
steps:
  - kind: prompt
    message: Place the cylinder on the load cell at (0, 150) mm.
  - repeat:
      times: 3
      steps:
        - kind: ramp                  # ids in a block become preshape.0, preshape.1, ...
          id: preshape
          when: "${preshape_deg} > 0"
          finger: both
          slope_deg_s: ${2 * slope_deg_s}
          to_deg: ${preshape_deg}
          detect_contact: false
        - kind: wait
          when: "${preshape_deg} > 0"
          duration_s: ${preshape_deg / (2 * slope_deg_s) + 0.5}
        - kind: ramp
          finger: both
          slope_deg_s: ${slope_deg_s}
        - kind: wait_for_contact
          finger: both
          timeout_s: 60
          then_mu: ${mu}
        - kind: wait
          id: grasp
          duration_s: ${hold_s + cycle}   # 6 s, 7 s, 8 s
        - kind: release
          finger: both
        - kind: wait
          id: open
          duration_s: ${hold_s / 2}
measures:
  first_grasp_force_N:
    signal: F_N
    reduce: mean
    from: {step: grasp, cycle: 0, offset_s: 3}
    to: {step: grasp, cycle: 0, edge: end}
  last_grasp_force_N:
    signal: F_N
    reduce: mean
    from: {step: grasp, cycle: 2, offset_s: 3}
    to: {step: grasp, cycle: 2, edge: end}
  open_force_N:
    signal: F_N
    reduce: max
    from: {step: open, cycle: 2, offset_s: 2}
    to: {step: open, cycle: 2, edge: end}
