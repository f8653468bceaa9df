# mpc-ceres without latency compensation: it plans from the box as it is, however old
# (controller.latency_compensation, robot/README.md; the MPC's default is compensated).
controller: mpc-ceres
label: mpc-ceres-uncomp
set:
  controller.latency_compensation: "off"
