# Jumping MPC (jump_mpc.mpc_settings.load_mpc_settings). Not a ROS parameter file: the MPC node's
# rate and horizon are its ROS parameters (config/mpc_node.yaml). Robot facts (mass, inertia,
# geometry) come from the planar model. SI units.

# Cost of eq. (MPC_jumping): sum_k ||x_k+1 - x_d,k+1||^2_S + alpha ||f_k - f_d,k||^2, with S the
# diagonal of these weights (per unit of error: m, rad, m/s, rad/s). The gravity state is constant
# and has no weight.
state_weights:
  com_x: 2.0e+5
  com_z: 2.0e+5
  pitch: 2.0e+4
  com_vx: 2.0e+3
  com_vz: 2.0e+3
  pitch_rate: 5.0e+1
# alpha, per force component (per N^2): small, so the MPC departs from f_d to fix state errors.
force_weight: 1.0e-3
# The last horizon step's state weights are this times the above ("dominant weights at the last
# horizon": once the horizon reaches the take-off, that step IS the take-off state).
terminal_weight_multiplier: 10.0
# Predict with the reference's own residual under the SRB model added (d_k = x_d,k+1 - A_k x_d,k -
# B_k f_d,k), so the reference is an exact solution of the MPC's model and the MPC corrects only
# deviations from it (jump_mpc.condensed_qp). false: the paper's plain SRB prediction, which on the
# 0.70 m gait mispredicts the trunk pitch by ~0.2 rad over a horizon and so fights phantom errors.
reference_residual_correction: true

# Ground reaction force of one leg PAIR (two feet), world frame. The same values as
# config/trajopt.yaml `grf` (the reference forces were optimized inside these limits and touch
# them: the touchdown impact at normal_max_n, the friction cone at lift-off), so the reference is
# feasible for the MPC and the MPC never asks for more than the optimizer allowed itself; a test
# checks that these are never looser than trajopt.yaml's.
grf:
  friction_coefficient: 0.6
  normal_min_n: 0.0
  normal_max_n: 500.0

# OSQP: a solve must finish well within the 33 ms period of the 30 Hz loop (benchmark:
# benchmarks/bench_mpc.py). A solve that hits a cap is reported as failed (the caller falls back to
# the reference forces).
osqp:
  eps_abs: 1.0e-5
  eps_rel: 1.0e-5
  max_iter: 2000
  time_limit_s: 0.010
