# The 1 kHz jumping controller (joint_pd_bridge.controller_config.load_controller_config).
# Not a ROS parameter file: the PD node's own parameters are in config/pd_node.yaml (its
# dtau_timeout_s is the MPC correction timeout used here too). SI units, URDF angles.
# Laws and their meaning: joint_pd_bridge/control_laws.py and jump_controller.py.

# Legs the reference has in contact (eq. 8-9): tau_d + delta_tau_MPC sent as the motor's
# feed-forward, the joint PD toward q_d, dq_d closed by the motor itself with these gains.
# Per joint of a leg (thigh, calf).
contact_joint_pd:
  kp_nm_per_rad: [100.0, 100.0]
  # Kd 4.5 (was 2) in the stances, with the MPC's pitch-rate weight x10 (config/mpc_node.yaml):
  # heights and payload about twice as often, flat courses as before (README, *The robust
  # loop*: 5 lost flat courses, 4 and 4.5 did not). In the run's start jump, from standing, more
  # damping adds angular momentum instead (the box experiment's rear legs then fold onto the
  # ground at its landing): 2 there.
  kd_nm_s_per_rad: [4.5, 4.5]
  start_kd_nm_s_per_rad: [2.0, 2.0]
  # A pair's Kd at the tick it goes onto this law (its touchdown), blended linearly into the
  # above over touchdown_ramp_s (0 = at once): the joints land with the impact's velocity, and
  # Kd 5 on it asked the motors for up to 175 N m (Case II).
  touchdown_kd_nm_s_per_rad: [2.0, 2.0]
  touchdown_ramp_s: 0.03

# Legs the reference has in the air (eq. 10): tau = J^T [Kp (p_d - p) + Kd (v_d - v)], world x, z,
# per foot, toward the reference foot trajectory (its last sample is the pre-landing foothold on
# the next stone). joint_kd_nm_s_per_rad adds motor damping on the swing joints (0 = the
# paper's law alone); joint_kp_nm_per_rad a motor joint PD toward q_d under the Cartesian law
# (0 = none).
swing_cartesian_pd:
  kp_n_per_m: [200.0, 200.0]
  kd_n_s_per_m: [6.0, 6.0]
  joint_kp_nm_per_rad: [0.0, 0.0]
  joint_kd_nm_s_per_rad: [1.0, 1.0]
  # Also send the reference's own swing torque tau_d as feed-forward (the TO's leg dynamics).
  reference_feedforward: true
  # Not in eq. (10): a swing foot follows the reference in the trunk's frame (the reference joint
  # angles on the measured trunk) until this long before its pair's planned touchdown, then
  # blends linearly into the world-frame foothold target (0: world frame throughout, as the
  # paper). In the world frame a trunk pitch error feeds itself in flight: holding the feet where
  # the reference has them swings the legs against the error, and their reaction on the trunk
  # grows it (a start jump onto a stone 4 cm lower: +0.09 rad/s of pitch rate at lift-off became
  # +0.7 rad/s by touchdown, 14 deg more nose-down). Off: on unknown heights it measured within
  # the noise (a1-jump eval --random 40 --seed 3 --height-range -0.06 0.05: 10 to 13 of 40 for
  # 0.1 s in three variants, 12 of 40 without; 0.2 s worse on case2/case3), and with 0.1 s Case
  # III's early landings (the payload shortens the flight) come before the blend and the front
  # feet land 4-9 cm short.
  world_frame_s: 0.0
  # Not in eq. (10): a landing later than its reference's end (the swing targets held at its
  # last sample) meets a stone lower than the one planned for; the feet's world-frame targets
  # can then move down at late_reach_m_s, at most late_reach_max_m, from late_reach_after_s past
  # the end on (0: held, as the paper). Off: measured (README, *The robust loop*) at 0.5 m/s,
  # 5 cm: heights + payload 181 -> 191 of 200 (seed 1) but 179 -> 180 (seed 2), flat 99 -> 98
  # and 100 -> 93 of 100 (after 20 ms); from the end itself 186, 185 and flat 96 (seed 1).
  late_reach_m_s: 0.0
  late_reach_max_m: 0.05
  late_reach_after_s: 0.02

# Hips (not in the planar model): the motor PD toward 0, or toward hip_lateral's targets (below).
hip_pd:
  kp_nm_per_rad: 100.0
  kd_nm_s_per_rad: 2.0

# Not in the paper (its controller is planar): the 3D robot yaws (trunk CoM 4 mm off its centre
# line) and drifts off the stones sideways. Contact pairs get +delta on the right thighs and
# -delta on the left, delta = yaw_kp (yaw_d - yaw) - yaw_kd yaw_rate, yaw_d = -lateral_to_yaw y
# (clipped to max_yaw_target_rad), |delta| <= max_differential_nm. All gains 0 = off.
lateral_stabilizer:
  yaw_kp_nm_per_rad: 10.0
  yaw_kd_nm_s_per_rad: 8.0
  lateral_to_yaw_rad_per_m: 0.5
  max_yaw_target_rad: 0.15
  max_differential_nm: 6.0

# Not in the paper either: the hips (ab/ad), which the planar laws hold at 0, control what the
# sagittal legs cannot (joint_pd_bridge/lateral_control.py). Stance pairs: a lateral ground force
# F_y = -y_kp y - y_kd v_y (whole robot, |F_y| <= max_force_n) and, both pairs down, a yaw
# moment M_z = -yaw_kp yaw - yaw_kd yaw_rate as opposite front/rear forces, each foot's share
# from its hip torque (-depth f_y); a roll moment M_x = -roll_kp roll - roll_kd roll_rate (less
# the lateral force's own) as opposite left/right vertical forces (roll feedback off: measured
# with roll_kp 60 / roll_kd 4, `a1-jump eval --random 16 --seed 101` landed 12 of 16 courses, 16
# of 16 without; the legs' own stiffness holds roll, the lateral force's roll is still
# cancelled). Swing pairs: each foot placed back on its line on the stone
# (placement_gain of the trunk's offset, heading and roll corrected), |hip| <= max_hip_angle_rad.
# All gains 0 = the hips at 0 as before. y_kp/y_kd were 600/120 until the library was re-planned
# with grf.liftoff_ramp_s (config/trajopt.yaml): with it, 900/180 hold Case III and
# random-s101-012 within 3 cm sideways (4.4 and 6.5 cm at 600/120) and measured flat, seed 5,
# 38 of 40 (35 at 600/120); heights, seeds 3 and 4, 18 + 12 of 80 (17 + 14).
hip_lateral:
  y_kp_n_per_m: 900.0
  y_kd_n_s_per_m: 180.0
  yaw_kp_nm_per_rad: 60.0
  yaw_kd_nm_s_per_rad: 6.0
  roll_kp_nm_per_rad: 0.0
  roll_kd_nm_s_per_rad: 0.0
  max_force_n: 60.0
  placement_gain: 1.0
  max_hip_angle_rad: 0.2

# Touchdown: the next reference starts at the measured front touchdown, once the front feet
# have been off the ground this long after the reference's take-off (a foot skimming the stone
# at lift-off is no landing).
touchdown:
  min_airborne_s: 0.05
  # The planner re-plans each jump from where its front feet landed and sends it again
  # (release_policy.py); the copy replaces the followed reference only this soon after its
  # touchdown (later, the first one goes on: a joint-target step mid-stance would be worse).
  reanchor_window_s: 0.02

# |delta_tau_MPC| per motor is clipped to this before it is added (bounds what a bad solve can
# do). The whole feed-forward is then clipped to the URDF's 33.5 N m per motor: neither the A1's
# motors nor the SDK limit tau (A1_LOWLEVEL.md), the simulator's motors clamp their output.
max_delta_tau_nm: 15.0

# The standing robot weighed from its motors' torques (joint_pd_bridge/payload_estimate.py): the
# mean over the last window_s in which it stood still on every foot (every planar rate within
# max_rate, m/s and rad/s), given every publish_period_s on /jump/payload_estimate once the
# window is full. The start reference begins 1 s after the stand (gait_library_node.yaml
# start_delay_s): the first estimate comes well before it. bare_offset_kg is subtracted from
# every weighing: what the bare robot reads beyond the model, 0 in the simulator (its motors
# report the torque they apply); on the A1, whose tauEst comes from the motor currents, weigh the
# robot once without a load and set it to that reading.
payload_weighing:
  window_s: 0.3
  max_rate: 0.05
  publish_period_s: 0.1
  bare_offset_kg: 0.0
