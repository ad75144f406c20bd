name: sim
description: Simulated rig (digital twin) of the paper's gripper.
Ts_s: 0.1
clock: simulated
devices:
  bending: {driver: sim}
  valves: {driver: sim}
  loadcell: {driver: sim}
  arm: {driver: stub}
fingers:
  F1: {e_tr_deg: 3.88}
  F2: {e_tr_deg: 4.71}
# The model the checks use (validate, plan, design, every run): on this rig, whose bending comes
# from the twin, each finger's own plant below (sim.fingers.F*: a1, a2, b1, b2, dead_zone_pct)
# at Ts_s. F2's is slower than F1's (pole 0.85), so its loops have their own stable ranges
# (`sglab design`). A `model:` entry or a `calibration:` file would replace it for the checks.
# Digital-twin parameters (softgrip_lab.sim.params.SimParams); docs/simulated-rig.md has every
# equation, which paper figure fixes each number, and the calibration results. Rig frame: mm,
# origin on the symmetry axis, +Y from the finger bases toward the tips, +X toward F1; the load
# cell and the arm report and move in the paper's frame, the rig frame turned 180 deg about Z.
# "paper" = the paper's value; "chosen" = a physical choice; "calibrated" = fitted so the six
# shipped protocols reproduce the paper's results (the figure named).
sim:
  fingers:
    F1:
      a1: -0.7655              # ARX A(z) = z^2 + a1 z + a2 (1); paper eq. (2)
      a2: 0.03624              # ARX A(z) coefficient (1); paper eq. (2)
      b1: 0.04074              # ARX B(z) = b1 z + b2 (deg/%); paper eq. (2)
      b2: 0.3601               # ARX B(z) coefficient (deg/%); paper eq. (2)
      dead_zone_pct: 20.5      # valve dead zone (%); paper 'about 20 %' (Sec. III); calibrated: Fig. 3, e_tr 3.88 (the controller's d_bias stays 20)
      base_x_mm: 75.0          # finger base X (mm); paper: bases 150 mm apart
      base_y_mm: 65.0          # finger base Y (mm); chosen: pinch (0,150) and power (0,62.5) physical, F2 reaches (12.5,150) with margin, Fig. 8 squeeze toward the bases
      length_mm: 107.0         # finger length (mm); paper
      marker_s0_mm: 45.0       # arc length base -> first marker (mm); chosen (no effect on a single arc)
      marker_spacing_mm: 27.3  # marker spacing along the arc (mm); paper
      half_thickness_mm: 10.0  # centre line to contact surface (mm); chosen (20 mm thick finger)
      bending_stiffness_Nmm_per_deg: 0.88  # PRB moment about the base per deg of free excess (N mm/deg); calibrated: Fig. 7, 0.25 N at mu = 5
      onset_gain: 0.2          # seen fraction of the free excess while conforming (1); calibrated: contact detectable at 4 deg/s (Figs. 4, 5)
      wrap_onset_deg: 10.0     # free excess over which the finger conforms (deg); calibrated with onset_gain
      onset_force_fraction: 0.3  # fraction of the excess that loads the spring while conforming (1); calibrated: Figs. 4, 7 (gentle mu = 0), Fig. 8 (no motion at mu = 0)
      wrap_gain: 0.7           # seen fraction of the free excess once wrapping (1); calibrated: duty headroom at the power grasp (Fig. 9)
      bending_noise_deg: 0.4   # camera noise std (deg); chosen (webcam marker tracking)
    F2:
      a1: -0.9007              # slow pole 0.85 instead of 0.7148, second pole 0.0507 kept (1); calibrated: Fig. 3, e_tr 4.71 > 3.88
      a2: 0.043095             # 0.85 * 0.0507 (1)
      b1: 0.021427             # same DC gain 1.4805 deg/% and zero -8.839 as F1 (deg/%)
      b2: 0.189394             # (deg/%)
      dead_zone_pct: 20.8      # F2's own valve (%); calibrated: Fig. 3, e_tr 4.71
      base_x_mm: -75.0         # mirrored base (mm); paper
      base_y_mm: 65.0          # as F1 (mm)
      length_mm: 107.0         # as F1 (mm); paper
      marker_s0_mm: 45.0       # as F1 (mm)
      marker_spacing_mm: 27.3  # as F1 (mm); paper
      half_thickness_mm: 10.0  # as F1 (mm)
      bending_stiffness_Nmm_per_deg: 0.84  # a little softer than F1 (N mm/deg); chosen
      onset_gain: 0.2          # as F1 (1)
      wrap_onset_deg: 10.0     # as F1 (deg)
      onset_force_fraction: 0.3  # as F1 (1)
      wrap_gain: 0.7           # as F1 (1)
      bending_noise_deg: 0.5   # noisier than F1 (deg); chosen: second camera view, no false contact at ramp starts
  force_noise_N: 0.002           # load-cell noise std per axis (N); chosen (ATI Gamma class)
  stiffness_jitter_sigma: 0.08   # per-trial lognormal sigma on the bending stiffness (1); chosen: Fig. 7, spread grows with mu
  plate_friction: 0.09           # object-plate friction coefficient (1); paper
  object_mass_kg: 0.08           # cylinder mass (kg); chosen (PLA print r 20 mm, h 84 mm, 105 cm^3, partly filled)
  slide_damping_N_s_per_mm: 0.05 # quasi-static slide: speed = excess force / damping (N s/mm); calibrated: Fig. 8, ~1 cm at mu = 4
  finger_object_mu_static: 0.25  # effective static wrap friction (capstan law) (1); calibrated: Fig. 9 slope
  finger_object_mu_kinetic: 0.2  # effective kinetic wrap friction (1); chosen: 0.8 of static
  tangential_stiffness_N_per_mm: 0.05  # stick stiffness of a finger contact along the pull (N/mm); chosen
  sensor_yaw_deg: 180.0          # rig frame -> load-cell and arm frame about Z (deg); paper: its frame is the rig turned 180 deg (Fig. 8 writes (1.25, 15) cm as (-1.25, -15) cm)
