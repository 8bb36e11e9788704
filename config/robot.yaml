# Robot facts that are choices, not URDF facts (the URDF states links, masses, limits).
# Loaded and validated by a1_robot.robot_config.load_robot_config(). SI units, URDF angles.

# Mass properties of the robot everything is built for: paper_12kg (the paper's Table I robot,
# 12 kg) or urdf_13_74kg (the URDF's own 6 kg trunk; an unknown 1.74 kg payload to controllers).
variant: paper_12kg

# d: x distance between the front and rear footholds on a stone (the trajectory optimizer's
# eq. 2 and the stone sizing). Equal to the URDF's hip spacing, 2 x 0.1805 m, so the legs
# are vertical in the standing stance.
foot_span_m: 0.361

# Standing stance, the same for all four legs, hips at 0. Feet must be under the thigh joints:
# with the A1's equal 0.2 m links that means calf_rad = -2 * thigh_rad (checked on load).
# This gives a trunk height of 0.299 m above the stone (leg 0.279 m + foot radius 0.02 m).
stance:
  thigh_rad: 0.8
  calf_rad: -1.6

# Default sliding friction coefficient of feet (and the rest of the robot) on stones, floor
# and box in the simulator. The controllers' friction cone uses a smaller mu (0.6 in the paper).
foot_stone_friction: 1.0
# Time constant [s] of the simulator's contact spring-damper between the robot and the terrain
# (MuJoCo's solref, critically damped; at least 2 timesteps, 2 ms, or MuJoCo clamps it): how far a
# landing foot sinks into the stone. Dropped 0.2 m standing (2 m/s at touchdown), the feet sink
# 19 mm at MuJoCo's default 0.02, 9 mm at 0.01, 6.5 mm at 0.0075, 4 mm at 0.005, 1.6 mm at
# 0.0025; a rubber foot on stone is a few mm (measure the robot's). Soft, the sunk foot rises
# again under load at up to 0.8 m/s and leg odometry reads that as the trunk's. 0.0075 measured
# best with the controller's gains (tuned on 0.02): stiffer drifts further sideways (README,
# *The robust loop*).
foot_stone_contact_time_constant_s: 0.0075

# Joint PD that holds the stance (settling the simulator, the stance-hold check), per leg
# (hip, thigh, calf). tau = kp (q_des - q) - kd dq, clipped to the URDF effort limit.
standing_pd:
  kp_nm_per_rad: [100.0, 100.0, 100.0]
  kd_nm_s_per_rad: [2.0, 2.0, 2.0]
