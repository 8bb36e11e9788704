# Trajectory optimization of the gait library (jump_planner.trajopt_settings.load_trajopt_settings).
# Not a ROS parameter file: read by `a1-jump trajopt`, copied verbatim into every gait's meta.
# Robot facts (masses, link lengths, joint ranges, 33.5 N m, 21 rad/s, foot radius, d) come from the
# URDF / config/robot.yaml through a1_robot and are NOT repeated here. SI units.

# Direct transcription: one knot every knot_step_s (semi-implicit Euler, see trajopt.py).
knot_step_s: 0.005

# Phase durations, FIXED and shared by every gait of the library (not optimized; see the
# module docstring of jump_planner.trajopt for why). Each must be a multiple of knot_step_s.
periodic_phases_s:
  front_contact: 0.08
  double_contact: 0.10
  rear_contact: 0.10
  flight: 0.30

# Start: standing still on the first stone -> push-off (double, rear contact) -> flight ->
# the periodic cycle's touchdown state on the next stone.
start_phases_s:
  double_contact: 0.30
  rear_contact: 0.10
  flight: 0.30

# Stop: the periodic cycle's touchdown state -> front contact -> double contact -> standing still.
stop_phases_s:
  front_contact: 0.08
  double_contact: 0.42
# Knots at the end of a stop held at rest (zero velocity; the last is the standing state).
# A start is at rest at its first knot only (its initial state), then pushes off.
rest_knots: 5

# Pre-landing configuration: joint velocities are zero over the last prelanding_knots knots of a
# flight (eq. 2, paper: last 10 knots).
prelanding_knots: 10

# Cost of eq. (2): w_q ||q_J - q_J,ref||^2 + w_tau ||tau||^2 (tau per motor), q_J,ref = stance.
cost:
  joint_position_weight: 1.0
  torque_weight: 0.005

# Ground reaction force of one leg PAIR (two feet), world frame. normal_max_n is ~4.2 body
# weights: it bounds the touchdown impacts (absorbed over one knot) and the push; mu is the
# paper's friction cone (the simulator's stones have 1.0). liftoff_ramp_s: over this long before
# each lift-off the normal-force bound falls linearly (to 1/4 of normal_max_n on the last knot
# with 0.015 s and 5 ms knots; 0: off). Without it the optimizer pushes at the 500 N bound up to
# the last knot and then drops to 0, which a real contact (and MuJoCo's soft one) cannot
# follow: the contact lingers 1-6 ms and the trunk leaves with up to +35 % of the planned pitch
# angular momentum. Measured against the library planned without it (`a1-jump eval --random 40
# --height-range -0.06 0.05`, README "The robust loop"): seed 3 11 -> 17 of 40, seed 4 3 -> 14.
grf:
  normal_min_n: 0.0
  normal_max_n: 500.0
  friction_coefficient: 0.6
  liftoff_ramp_s: 0.015

# Geometric constraints (eq. 2). Heights are above the stone top (all stones of a periodic gait
# have their top at z = 0); foot centres stay >= the foot sphere radius above it.
geometry:
  trunk_clearance_m: 0.03      # trunk box corners above the stone top
  knee_clearance_m: 0.03       # knee joints above the stone top
  leg_separation_m: 0.10       # trunk-frame x gap, front foot/knee ahead of rear foot/knee
  foot_below_trunk_m: 0.08     # foot centres at least this far below the trunk frame origin

# Plan every motor torque within this fraction of the URDF's limit (33.5 N m): the rest is
# headroom for the feedback (MPC corrections, the joint PD), which a gait planned at the limit
# leaves none of (the robust-loop issue's torque figures). It binds in the rear push only (the
# other phases plan below 18 N m). 0.70 (23.5 N m): random courses with heights and payload
# (a1-jump eval --random 200 --seed 1 --height-range -0.06 0.05 --payload-range 0 2) 36 -> 48
# of 200 against 0.85 (5 -> 16 of the 89 with 1-2 kg); flat (100, seed 1) 95 -> 90, heights
# alone (seed 3) 18 -> 10 of 40: README, *The robust loop*.
torque_limit_fraction: 0.70

# Library distances (committed) and extra distances to probe for the feasible range.
library_distances_m: [0.6, 0.7, 0.8, 0.9]
probe_distances_m: [0.5, 1.0]

# Output sampling of the gait files (the 1 kHz controller reads them sample by sample).
sample_step_s: 0.001

ipopt:
  max_iter: 3000
  tol: 1.0e-6
  constr_viol_tol: 1.0e-6
  acceptable_tol: 1.0e-4
  linear_solver: mumps
  print_level: 5
