# An example rig file for the paper's real rig. Copy it to lab.yaml, set the ports and
# addresses, then `sglab devices check --rig lab.yaml` before the first run.
name: lab
description: >
  Two pneumatic fingers on the Soft Robotics Toolkit valve board, a Logitech C210 camera looking
  at three markers per finger, an ATI Gamma on a Net F/T box, a Franka Research 3 for pull-outs.
Ts_s: 0.1                 # control period (s): the camera's measurement rate in the paper
clock: realtime
# calibration: calibration.yaml   # from `sglab identify` (models and thresholds per finger)
devices:
  bending:
    driver: camera
    camera:
      source: 0           # /dev/video0; a video file or frames/frame_%04d.png also work
      width: 640
      height: 480
      fps: 30
      max_age_s: 0.2      # an older frame counts as a missing measurement
  valves:
    driver: board         # docs/valve-board-protocol.md; firmware in examples/firmware/
    port: /dev/ttyACM0
    baud: 115200
    timeout_ms: 50
    retries: 3
    heartbeat_ms: 100
    watchdog_ms: 300      # the board vents every valve after 300 ms without a valid command
  loadcell:
    driver: netft_udp     # or netft_can / netcanoem over CAN (docs/load-cell.md)
    host: 192.168.1.1
    port: 49152
    counts_per_force: 1000000
    counts_per_torque: 1000000
    max_age_s: 0.05
  arm:
    driver: franky        # pip install 'softgrip-lab[franka]'; not run on a real arm yet
    host: 172.16.0.2
    dynamics_factor: 0.1
    stop_force_N: 20
fingers:
  F1: {e_tr_deg: 3.88}    # paper, Fig. 3 (80th percentile of free tracking errors)
  F2: {e_tr_deg: 4.71}
# Each finger's plant, G(z) = B(z)/A(z) from duty beyond the dead zone (%) to bending (deg), per
# sample: what `sglab validate`, `sglab plan`, `sglab design` and every run check the gains with.
# Until `sglab identify` has measured this rig's fingers (its calibration.yaml then replaces these),
# the paper's model: eq. (2), used by the paper at the controller's 0.1 s. A model identified at
# another Ts_s than the rig's is refused.
model:
  F1:
    a: [1.0, -0.7655, 0.03624]   # A(z) = z^2 - 0.7655 z + 0.03624: poles 0.7148, 0.0507
    b: [0.04074, 0.3601]         # B(z) = 0.04074 z + 0.3601: zero -8.839 (deg/%)
    dead_zone_pct: 20            # valve dead zone (%), removed from the duty before B(z)
    Ts_s: 0.1                    # the sample time it was identified at (s)
    source: the paper's model (eq. 2)
  F2:
    a: [1.0, -0.7655, 0.03624]
    b: [0.04074, 0.3601]
    dead_zone_pct: 20
    Ts_s: 0.1
    source: the paper's model (eq. 2)
controller:
  K_t: 0.066
  z_t: 0.97
  K_f: 0.21
  z_f: 0.44
  d_bias_pct: 20
  contact_duty_min_pct: 30
limits:
  max_bending_deg: 110
  max_force_N: 3.0
  max_trial_s: 900
  max_dropout_ticks: 5
