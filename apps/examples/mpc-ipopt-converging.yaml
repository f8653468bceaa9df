# Ipopt MPC whose warm-started solves converge under box noise (issue 15 item 3): the plan's
# speed increments inside the horizon priced by s_V (30 per (m/s)^2) instead of hard rows, the
# exact Lagrangian Hessian, the warm start re-simulated from the new x0, and latency
# compensation, which this needs (without it the converged plans swing at stale boxes).
# Measured in control/include/pantilt/control/mpc/README.md.
controller: mpc-ipopt
label: mpc-ipopt+converging
set:
  controller.latency_compensation: true
  mpc.speed_increments: priced
  mpc.weights.s_V_per_mps2: 30
  mpc.hessian: exact
  mpc.resimulate_warm_start: true
