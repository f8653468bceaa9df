# mpc-ceres with latency compensation: each box predicted from its capture to now through the
# encoder and odometry history (controller.latency_compensation, robot/README.md).
controller: mpc-ceres
label: mpc-ceres+comp
set:
  controller.latency_compensation: true
