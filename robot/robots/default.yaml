# The default rig: the robot every shipped scenario runs unless it names another robot_file.
# Loading this file gives exactly the built-in defaults (robot/README.md lists each key's default
# and where it is defined; tests/robot checks that this file and the defaults agree).
#
# A 0.7 m camera mast on a differential base with 0.1 m wheels 0.4 m apart (XM430-W350 wheel
# servos, 0.8 m/s at about 80 rpm) and an X-series pan-tilt head in velocity mode. Every servo on
# one Protocol 2.0 bus at 1 Mbps.
description: default rig - 0.7 m mast, 0.1 m wheels 0.4 m apart, X-series pan-tilt, 40 Hz
rates:
  control_hz: 40                 # the paper's tracker rate; the MPC deadline and the bus
                                 # timeouts below follow it unless set
camera:
  width_px: 640
  height_px: 480
  fx_px: 200                     # 116 x 100 deg lens
  fy_px: 200
  cx_px: 320
  cy_px: 240
  distortion: [0, 0, 0, 0, 0]    # k1, k2, p1, p2, k3 (OpenCV): an ideal pinhole
target:
  H_px: 100                      # desired half box height (eq6): about 1.7 m to a 1.8 m person
robot:
  mount_height_m: 0.7            # optical centre above the ground at tilt 0
  # The paper's rig: the optical centre on both joint axes, straight above the wheel midpoint.
  # On a real head measure these (robot/README.md, "The camera mount"): the pan axis from the
  # wheel midpoint (forward, left) and the optical centre from the tilt axis at tilt 0 (along
  # the optical axis, up), in metres.
  mount_offsets: {pan_axis_forward_m: 0, pan_axis_left_m: 0, optical_forward_m: 0,
                  optical_up_m: 0}
  initial: {x_m: 0, y_m: 0, theta_rad: 0, pan_rad: 0, tilt_rad: 0}
  base_speed: {max_rate: 0.8, max_accel: 1.0, time_constant_s: 0.05, latency_s: 0.02,
               command_resolution: 0}
  base_yaw: {max_rate: 1.5, max_accel: 3.0, time_constant_s: 0.05, latency_s: 0.02,
             command_resolution: 0}
  pan:
    id: 1
    mode: velocity               # Operating Mode 1 (Goal Velocity); position: Operating Mode 3
    min_rad: -2.6
    max_rad: 2.6
    max_rate: 2.0                # rad/s
    max_accel: 8.0               # rad/s^2
    time_constant_s: 0.02
    latency_s: 0.01
    command_resolution: 0.023980823922402087   # 0.229 rpm, the X-series velocity unit
    encoder_ticks_per_rev: 4096
  tilt:
    id: 2
    mode: velocity
    min_rad: -0.5
    max_rad: 1.0
    max_rate: 2.0
    max_accel: 8.0
    time_constant_s: 0.02
    latency_s: 0.01
    command_resolution: 0.023980823922402087
    encoder_ticks_per_rev: 4096
  base:
    wheel_radius_m: 0.1
    track_m: 0.4
    left_id: 3
    right_id: 4
    left_direction: 1            # servo 3's positive rotation drives the left wheel forward
    right_direction: -1          # servo 4 is mounted mirrored
    wheel_speed_headroom: 1.05   # wheel limit = 1.05 x what full speed or full yaw rate needs
bus:
  port: ""                       # follow_robot --port, or --dry-run
  baud_bps: 1000000
  latency_s: 0.02                # reply margin: USB latency timer, return delay, scheduling
  # watchdog_s and command_timeout_s follow the control rate unless set (robot/README.md):
  # at 40 Hz, 0.1 s each.
controller:
  assumed_person_height_m: 1.8
  servo: {K1: 1, K2: 1, K3: 1, pan_deadband_rad: 0.5235987755982988, pan_to_yaw_gain_per_s: 0.1,
          drift_through_base_yaw: true}
  saturation: uniform
  # off | mpc | on: which controllers get a box older than the control step predicted to now
  # through the encoder and odometry history (the threaded follow_robot delivers every box with
  # its age). mpc: the MPC plans from its initial state and needs it; the reference law stays
  # the paper's (robot/README.md)
  latency_compensation: mpc
  lost_target: {policy: predict, sweep_rate_radps: 0.3, image_margin_px: 0, search_timeout_s: 3,
                reacquire_gate_chi2: 13.8, reacquire_min_score: 1}
  estimation: {drift_feedforward: false, height: false, smooth_path: true, pixel_std_px: 2,
               height_prior_m: 1.7, height_prior_std_m: 0.3, tilt_zero_std_rad: 0.01,
               drift_date_boxes_by_age: true}
mpc:
  horizon: 20
  dt_s: 0.05
  fov_margin_u_px: 20
  fov_margin_v_px: 10
  # hard: the plan's speed increments inside the horizon are hard rows (accel * dt_s); priced:
  # only s_V prices them (with a larger s_V, e.g. 30), so the warm-started Ipopt solves converge
  # under noise (control/include/pantilt/control/mpc/README.md). The first input is hard in both.
  speed_increments: hard
  solver: ipopt
  # deadline_s follows the control rate unless set: 0.8 of the period, 20 ms at 40 Hz.
  max_iterations: 5
  ceres_max_iterations: 8
  tolerance: 1.0e-4
  hessian: gauss_newton
  warm_start: true
  # Ipopt: re-simulate the shifted warm start from the new x0 (on in the converging settings).
  resimulate_warm_start: false
  weights: {q_e_u_per_px2: 0.01, q_e_v_per_px2: 0.01, q_e_v2_per_px2: 0.01, q_alpha_per_rad2: 0.5,
            q_beta_per_rad2: 0, terminal_scale: 5, r_V_per_mps2: 0.1, r_omega_r_per_radps2: 0.05,
            r_omega_alpha_per_radps2: 0.05, r_omega_beta_per_radps2: 0.05, s_V_per_mps2: 1,
            s_omega_r_per_radps2: 0.5, s_omega_alpha_per_radps2: 0.5,
            s_omega_beta_per_radps2: 0.5, fov_slack_l1_per_px: 1, fov_slack_l2_per_px2: 0.1,
            joint_slack_l1_per_rad: 1000, joint_slack_l2_per_rad2: 10000}
