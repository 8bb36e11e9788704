# Defaults of jump_mpc's mpc_node (ROS 2 parameter file; the node reads it at startup, and
# `--params-file` / `-p name:=value` override it). Descriptions and ranges: jump_mpc/mpc_node.py.
mpc_node:
  ros__parameters:
    rate_hz: 30.0        # MPC solve rate on the latest state (paper: 30 Hz)
    horizon_steps: 10    # prediction horizon N, one step per MPC period (fixes the QP's sparsity)
