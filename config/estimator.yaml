# State estimator of the PD node (joint_pd_bridge.estimator_settings.load_estimator_settings;
# the filter: joint_pd_bridge.state_estimator). Not a ROS parameter file: the node passes its loop
# period to the estimator. SI units; foot forces in the robot's footForce counts.

# Kalman filter process noise (continuous-time densities, discretized per update).
process_noise:
  # White acceleration noise driving the trunk velocity between leg updates: accelerometer noise,
  # vibration and the error of rotating the specific force with the IMU orientation. Lower trusts
  # the accelerometer longer against the legs: with the leg velocity noise below, 0.01 makes the
  # stance velocity follow the legs with a ~0.3 s time constant (sqrt(R dt / Q); 0.03: ~0.1 s),
  # so a 1 deg IMU tilt error (0.17 m/s^2 of false horizontal acceleration) costs ~0.05 m/s
  # (0.03: ~0.02): retune on the real robot. Measured with the simulator's accelerometer reading
  # the motion actually integrated and foot_rolling true (0.6 m open-loop jump,
  # test/test_state_estimator.py: x RMS 0.5 cm, vx 1.2 cm/s, landing x -0.6 cm; closed loop,
  # a1-jump harness --course case1 --state estimator, PD + MPC: 0.01, 0.02 and 0.03 each land
  # the first 6 jumps, the landing x drifting ~+1 cm per jump, and fall on the 7th; 0.005: 5).
  acceleration_m_s2_per_sqrt_hz: 0.01
  # Random walk of a latched foothold while its leg is in stance (slip, soft ground).
  foothold_drift_m_per_sqrt_s: 0.01

# An external pose (motion capture, /mocap/pose): the trunk position it measured at its capture
# time is compared with the estimate of that time (kept over the last max_age_s) and the
# correction applied now. Leg odometry alone drifts ~1 cm per jump in x and z; this pulls it back.
external_pose:
  # Std of the measured trunk position (x, z): the system's noise plus the frame calibration's.
  position_noise_m: 0.003
  # A pose older than this (capture to fusion) is dropped, counted.
  max_age_s: 0.1

# Leg-kinematics measurement noise of a stance leg pair (standard deviations per update).
measurement_noise:
  # Trunk-to-foot vector from the joint encoders through the planar leg model (left and right
  # legs averaged): encoder noise, link length errors, the foot rolling on its sphere.
  leg_position_m: 0.003
  # Trunk velocity = -(foot velocity relative to the trunk): joint-rate noise, the foot sinking
  # and sliding in the first milliseconds of a touchdown.
  leg_velocity_m_s: 0.1
  # A contact the sensors report while the controller expects the leg in swing is used with its
  # noise multiplied by this (>= 1): a false touchdown moves the estimate little.
  unexpected_contact_noise_scale: 10.0

# Leg model.
kinematics:
  # true: the feet roll without slipping, so the point that stays put in stance is the foot
  # sphere centre shifted back by radius x the calf's absolute angle (pitch + thigh + calf), as a
  # rubber ball foot does. false: the centre stays put. MuJoCo's spheres roll too (a stance
  # foot's centre moves ~0.1 m/s in a push-off while its contact point barely slides): false
  # reads that as a slower trunk (0.6 m jump: x RMS 1.2 cm instead of 0.5; case1 on the
  # estimator lands 3 jumps instead of 6).
  foot_rolling: true

# Standard deviations of the estimate at initialization (the robot standing still on stone 0).
initial_std:
  position_m: 0.002
  velocity_m_s: 0.02

# Contact detection from footForce, per foot, with hysteresis: a foot touches down when its force
# rises above touchdown_counts and lifts off when it falls below liftoff_counts. The simulator's
# scale is 1 count = 1 N (a1_sim_bridge.sim_core.FOOT_FORCE_COUNTS_PER_NEWTON; the 12 kg robot
# stands on ~20 N per front foot, ~40 N per rear foot). The real A1's sensors are uncalibrated and
# drift: recalibrate these on hardware.
contact:
  touchdown_counts: 10.0
  liftoff_counts: 3.0

# Slip and lift-off detection: a sensed stance pair whose kinematic trunk velocity (-r_dot)
# disagrees with the predicted trunk velocity by more than this squared Mahalanobis distance
# (chi-square, 2 dof: 13.8 = 0.1 % false alarms for a still foot) is sliding, lifting off or still
# sinking into the ground: it is not used in this update, and its foothold is latched anew once
# it agrees again. MuJoCo's feet slide at up to ~0.7 m/s (p50 0.2) in the first 20 ms after a
# touchdown (up to 1.5 on its default contact, config/robot.yaml) and rise for ~5 ms with force
# still above the lift-off threshold.
slip_detection:
  velocity_gate_chi2: 13.8
  # ... or whose foot moves faster than this relative to the predicted trunk velocity, whatever
  # the covariance says (after a flight the covariance is wide, and a velocity corrupted by the
  # impact would otherwise pass and, through the flight's position-velocity correlation, move
  # the position by centimetres).
  max_foot_speed_m_s: 0.1
  # If every sensed pair has been gated this long, the prediction is the suspect: use them anyway.
  max_gated_s: 0.05

# A LowState failing any of these is rejected (counted, the estimate only predicted).
plausibility:
  # | |q| - 1 | of the IMU quaternion.
  quaternion_norm_tolerance: 0.05
  # Largest believable |dq| of a joint, and the joint-angle change allowed between accepted
  # states: max_joint_speed_rad_s * elapsed + joint_step_margin_rad.
  max_joint_speed_rad_s: 100.0
  joint_step_margin_rad: 0.05
  # Largest believable |gyroscope| (the A1's IMU range is about 2000 deg/s = 35 rad/s), and the
  # orientation change allowed between accepted states: max * elapsed + margin.
  max_angular_speed_rad_s: 35.0
  orientation_step_margin_rad: 0.05
  # Largest believable |accelerometer| (a 16 g sensor; MuJoCo's touchdown peaks are ~5 g).
  max_specific_force_m_s2: 157.0
  # A tick advancing by more than this (or going backwards) is a corrupted or restarted clock.
  max_tick_gap_s: 0.1

# The estimate is flagged not valid when any of these is exceeded.
validity:
  # Std of the trunk position relative to the best-known latched foothold (the larger of x, z).
  # Not the absolute position std: leg odometry has no absolute measurement, so that grows
  # without bound (~2 cm after 2 min standing, 5 cm after ~9 min) while the trunk relative to the
  # stone under it, what the controllers use, stays at the leg noise in stance. It grows in a
  # flight or with the legs gated (0.3 s flights: ~1 cm); 5 cm = the stones' margin.
  max_foothold_relative_std_m: 0.05
  max_velocity_std_m_s: 0.5
  # Time since the last accepted LowState.
  max_age_s: 0.02
