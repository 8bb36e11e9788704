# Defaults of a1_sim_bridge's sim_node (ROS 2 parameter file; the node reads it at startup, and
# `--params-file` / `-p name:=value` override it). Descriptions and ranges: a1_sim_bridge/sim_node.py.
sim_node:
  ros__parameters:
    course_file: case1          # course file path, or a name in config/courses/ (case1 = case1.yaml)
    robot_variant: ""           # trunk mass variant (paper_12kg, urdf_13_74kg); "" = config/robot.yaml's
    udp_host: 127.0.0.1         # IPv4 address the A1 low-level UDP endpoint binds (loopback: sim only)
    udp_port: 8007              # its UDP port (the real A1's)
    client_timeout_s: 1.0       # a client silent this long is released; another sender may take over
    busy_poll_s: 0.0003         # spin this long for the next command while the client keeps up (0: never)
    odom_rate_hz: 200.0         # /a1/ground_truth/odom rate in simulated time; must divide 1000 Hz
    diagnostics_rate_hz: 1.0    # /diagnostics rate, wall clock
    viewer: false               # open MuJoCo's passive viewer (needs a display)
    mocap_rate_hz: 100.0        # simulated motion capture on /mocap/pose (0: none); must divide 1000 Hz
    mocap_latency_s: 0.015      # its latency, capture to delivery (labs' systems: 10-20 ms)
    mocap_position_noise_m: 0.001   # std of its position noise
    mocap_orientation_noise_rad: 0.003  # std of its orientation noise
    mocap_dropout: 0.02         # probability that a sample is lost
    mocap_seed: 0               # seed of its noise and dropouts
