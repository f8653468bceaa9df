# A TurtleBot3 Burger-style base with an XL430-W250 pan-tilt head on a short mast.
#
# Everything on one Protocol 2.0 bus through a U2D2 at 1 Mbps: the two XL430-W250 wheel servos
# at TurtleBot3's factory ids 1 and 2, the head's XL430s at 11 (pan) and 12 (tilt). Factory-fresh
# X-series servos answer at 57600 baud and id 1: give each its id and 1 Mbps first (dxl_tool).
# Use the robot with `follow_robot --robot turtlebot3-xl430`, or in a simulation with
# `robot_file: turtlebot3-xl430` in a scenario (or `--set robot_file=turtlebot3-xl430`).
#
# Keys not given here keep the built-in defaults (robot/README.md).
description: TurtleBot3 Burger-style base (33 mm wheels, 160 mm track), XL430-W250 pan-tilt
rates:
  control_hz: 40
camera:
  # A Raspberry Pi Camera v2 at 640x480 (62 x 49 deg). The distortion is an example of what a
  # calibration of that lens gives; calibrate your own (cv::calibrateCamera) and put it here.
  width_px: 640
  height_px: 480
  fx_px: 530
  fy_px: 530
  cx_px: 320
  cy_px: 240
  distortion: [0.15, -0.30, 0, 0, 0.10]
target:
  H_px: 250                      # about 1.9 m to a 1.8 m person with this lens
robot:
  mount_height_m: 0.35           # optical centre above the ground at tilt 0
  mount_offsets:
    # The head stands where the Burger carries its LDS, on the top plate's centre, 32 mm behind
    # the wheel axle (turtlebot3_burger.urdf: scan_joint at x = -0.032 m, y = 0).
    pan_axis_forward_m: -0.032
    pan_axis_left_m: 0
    # The Pi Camera's lens from the tilt servo's axis depends on the bracket: measure it at tilt
    # 0 (along the optical axis, and up) and put it here; 0 until then.
    optical_forward_m: 0
    optical_up_m: 0
  base_speed: {max_rate: 0.22, max_accel: 0.5}   # TurtleBot3 Burger: 0.22 m/s
  base_yaw: {max_rate: 2.84, max_accel: 3.0}     # and 2.84 rad/s
  pan:
    id: 11
    mode: velocity
    min_rad: -2.6
    max_rad: 2.6
    max_rate: 2.0                # below the XL430-W250's 57 rpm (6 rad/s): a steady picture
    max_accel: 8.0
  tilt:
    id: 12
    mode: velocity
    min_rad: -0.4
    max_rad: 0.9
    max_rate: 2.0
    max_accel: 8.0
  base:
    wheel_radius_m: 0.033
    track_m: 0.160
    left_id: 1
    right_id: 2
    left_direction: 1
    right_direction: -1
bus:
  port: /dev/ttyUSB0             # the U2D2; follow_robot --port overrides it
  baud_bps: 1000000
  latency_s: 0.02                # set the FTDI latency timer to 1 ms (echo 1 > .../latency_timer)
controller:
  # follow_robot's perception runs slower than control on a small computer: every box comes with
  # its age, predicted to now through the encoders and odometry (robot/README.md)
  latency_compensation: true
