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
    publish_decimation: 10     # publish ROS state topics every N-th loop tick (100 Hz at 1 kHz)
