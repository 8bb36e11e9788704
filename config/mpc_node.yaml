# mpc_node and the jumping MPC it runs: ROS 2 parameter file, the one home of the MPC's settings.
# mpc_node declares every key as a read-only parameter (`--params-file` / `-p name:=value` override
# them at start; nested keys are dotted names, e.g. grf.normal_max_n); the harness, the replay and
# the tests read this same file (jump_mpc.mpc_settings.load_mpc_node_settings: the keys, types and
# ranges are the fields of MpcNodeSettings). Robot facts (mass, inertia, geometry) come from the
# planar model. SI units.
mpc_node:
  ros__parameters:
    rate_hz: 30.0        # MPC solve rate on the robot clock of /jump/tracker_state (paper: 30 Hz)
    horizon_steps: 10    # prediction horizon N, one step per MPC period (fixes the QP's sparsity)

    # Cost of eq. (MPC_jumping): sum_k ||x_k+1 - x_d,k+1||^2_S + alpha ||f_k - f_d,k||^2, with S the
    # diagonal of these weights (per unit of error: m, rad, m/s, rad/s). The gravity state is
    # constant and has no weight.
    state_weights:
      com_x: 2.0e+5
      com_z: 2.0e+5
      pitch: 2.0e+4
      com_vx: 2.0e+3
      com_vz: 2.0e+3
      # x10 (was 50) with the stances' Kd 4.5 (jump_controller.yaml), against the angular momentum
      # that Kd adds to their take-offs (README, *The robust loop*)
      pitch_rate: 5.0e+2
    # alpha, per force component (per N^2): small, so the MPC departs from f_d to fix state errors.
    force_weight: 1.0e-3
    # The last horizon step's state weights are this times the above ("dominant weights at the last
    # horizon": once the horizon reaches the take-off, that step IS the take-off state).
    terminal_weight_multiplier: 10.0
    # Predict with the reference's own residual under the SRB model added (d_k = x_d,k+1 - A_k x_d,k
    # - B_k f_d,k), so the reference is an exact solution of the MPC's model and the MPC corrects
    # only deviations from it (jump_mpc.condensed_qp). false: the paper's plain SRB prediction,
    # which on the 0.70 m gait mispredicts the trunk pitch by ~0.2 rad over a horizon and so fights
    # phantom errors.
    reference_residual_correction: true

    # Ground reaction force of one leg PAIR (two feet), world frame. The same values as
    # config/trajopt.yaml `grf` (the reference forces were optimized inside these limits and touch
    # them: the touchdown impact at normal_max_n, the friction cone at lift-off), so the reference
    # is feasible for the MPC and the MPC never asks for more than the optimizer allowed itself; a
    # test checks that these are never looser than trajopt.yaml's.
    grf:
      friction_coefficient: 0.6
      normal_min_n: 0.0
      normal_max_n: 500.0

    # Integral action against what the model does not know (Case III's unknown payload, a heavier or
    # lighter robot, motors weaker than planned): a constant acceleration d on the velocity states
    # (com_vx, com_vz, pitch_rate) while a leg is in contact, estimated from each solve's prediction
    # error (the measured state's deviation from the reference minus the one the previous solve
    # predicted for now, over its step), low-pass filtered with this time constant, bounded, kept
    # from jump to jump and reset per run (jump_mpc.disturbance). It enters the QP's affine term
    # only. A 2 kg payload on the 12 kg robot is ~-3 m/s^2 in z under the stance's mean force. Each
    # max_* bounds |d| of its component (>= 0); 0 switches the component off, and all three 0 switch
    # the estimate off. Off by default: on the whole robot the prediction error is mostly what the
    # model lacks besides the payload (the stance PD's own push, corrections clipped by the loop,
    # touchdown impacts), so the estimate follows those instead (measured on case3: with 3 / 6 / 30
    # it saturates its pitch bound within a jump and the run falls on jump 2 instead of 4; z alone,
    # 6 m/s^2 or 3 m/s^2 with 0.3 s, no better than without).
    disturbance:
      time_constant_s: 0.15
      max_com_ax_m_s2: 0.0
      max_com_az_m_s2: 0.0
      max_pitch_acc_rad_s2: 0.0

    # Motor torque limits on the MPC's forces, linear QP rows: each motor's feed-forward
    # tau_d + J(q)^T (f - f_d) (tau_d the reference's torque over the step, J at the measured q)
    # within the URDF's limit (from the planar model) minus margin_nm, left for the PD, on the first
    # `steps` horizon steps of each leg in contact. A row never excludes the reference itself (a
    # reference torque beyond the limit widens that row to it), so the QP stays feasible. steps: 0
    # drops the rows. Off by default for now: measured with margin 5 N m on 2 steps (headless,
    # estimator / ground truth), Case III lands 10 of 10 (3 / 4 without) and the saturated fraction
    # with a >= 1 kg payload halves (eval --random 16 --seed 101 --payload-range 0 2: 1.22 -> 0.61 %
    # on the estimator), but the trunk drifts sideways more often without payload (eval failures by
    # lateral drift > 20 cm: 4 -> 8 of 16 on the estimator, 6 -> 9 on ground truth; Case I on ground
    # truth falls on jump 9 at 37 cm of drift, which test_harness's Case I outcome test catches).
    # Switch on (steps: 2) once the lateral control holds the trunk.
    torque_limit:
      margin_nm: 5.0
      steps: 0

    # A run that carries a payload (pd_node's weighing of the standing robot on
    # /jump/payload_estimate, at or above threshold_kg when the run starts, and at most max_age_s
    # old) is solved with the CoM velocity weights com_vx, com_vz times com_velocity_multiplier:
    # the MPC then holds the take-off velocity that a loaded push falls short of. Measured
    # (README, *The robust loop*): x10 on every run lands 81 of the 89 courses with 1-2 kg (63
    # without) but 83 of the 111 below 1 kg (101 without), and the box's rear pair lands 5.3 cm
    # short; chosen by the weighing, each run gets the better of the two. multiplier 1: off. A
    # weighing beyond +-max_abs_kg is a broken one (the A1 carries a few kg at most): nominal.
    payload_weights:
      threshold_kg: 1.0
      com_velocity_multiplier: 10.0
      max_age_s: 2.0
      max_abs_kg: 5.0

    # OSQP: a solve must finish well within the 33 ms period of the 30 Hz loop (benchmark:
    # benchmarks/bench_mpc.py). A solve that hits a cap is reported as failed (the caller falls back
    # to the reference forces).
    osqp:
      eps_abs: 1.0e-5
      eps_rel: 1.0e-5
      max_iter: 2000
      time_limit_s: 0.010
