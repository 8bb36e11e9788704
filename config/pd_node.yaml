# Defaults of joint_pd_bridge's pd_node (ROS 2 parameter file; the node reads it at startup, and
# `--params-file` / `-p name:=value` override it). Descriptions and ranges: joint_pd_bridge/pd_node.py.
# These are the simulator's defaults (sim_node on loopback); config/hardware.yaml overrides the
# address for the real A1 (192.168.123.10:8007, local port 8080).
pd_node:
  ros__parameters:
    loop_rate_hz: 1000.0       # joint PD loop rate, wall clock; only 1000.0 accepted (sim: 1 ms per command)
    robot_host: 127.0.0.1      # IPv4 address of the A1 low-level UDP endpoint (sim or robot)
    robot_port: 8007           # its UDP port
    local_port: 0              # UDP port this node binds; 0 = any free port
    dtau_timeout_s: 0.1        # drop an MPC torque older than this and run PD + feed-forward alone
    publish_decimation: 10     # publish /a1/odom, /a1/contacts, /joint_states every N-th loop tick (100 Hz at 1 kHz)
    state_timeout_s: 0.02      # no valid LowState this long (wall clock) while torque is commanded -> damping, latched
    damping_kd_nm_s_per_rad: 2.0   # the damping command's velocity gain (inactive, estop, tripped)
    position_protect_margin_rad: -0.3  # PositionProtect margin inside the ranges; < 0: beyond (MuJoCo's soft stops let a push take the calves 0.15 rad past)
    power_limit_w: 3000.0      # PowerProtect limit on sum |tauEst dq| (the SDK's formula caps at 1 kW; a jump needs ~1.8 kW)
    power_protect_ticks: 5     # net ticks over the power limit that trip it (the SDK's)
    stand_up_speed_rad_s: 0.5  # stand-up ramp speed of the joint that moves most
    tracker_state_decimation: 5  # publish /jump/tracker_state every N-th tick (200 Hz; 3 nodes decode it) and at each reference start
    lockstep: true             # wait for each command's LowState before the next tick (the simulator); hardware.yaml: false
    lockstep_timeout_s: 1.0    # with lockstep, the watchdog's timeout instead: simulated time waits for a late answer
    arm_on_start: false        # configure and activate at startup (a1-jump run activates through the lifecycle instead)
    state_source: estimator    # estimator (the robot's own) or ground_truth (/a1/ground_truth/odom; simulation, comparison only)
    record_path: ""            # write the run's rosbag2 MCAP bag into this new directory; empty: no recording (a1-jump run sets it)
