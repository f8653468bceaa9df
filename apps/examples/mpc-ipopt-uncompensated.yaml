# mpc-ipopt without latency compensation: it plans from the box as it is, however old
# (controller.latency_compensation, robot/README.md; the MPC's default is compensated).
controller: mpc-ipopt
label: mpc-ipopt-uncomp
set:
  controller.latency_compensation: "off"
