# The real A1: applied over config/pd_node.yaml by the `hardware` graph (a1_jump_bringup/graphs.py).
# The robot's low-level UDP endpoint and the SDK's local port (unitree_legged_sdk v3.2 - v3.3.4:
# the PC binds 0.0.0.0:8080 and sends to 192.168.123.10:8007). Sim and robot differ only here.
# Never used by a test: tests run the simulator on 127.0.0.1 with free ports.
pd_node:
  ros__parameters:
    robot_host: 192.168.123.10  # the A1's motion controller
    robot_port: 8007            # its low-level UDP port
    local_port: 8080            # the port the SDK binds on the PC
