# The real A1: applied over each node's defaults by the `hardware` graph (a1_jump_bringup/graphs.py)
# to pd_node and gait_library_node; ROS gives each node only its own section. Sim and robot differ
# only here. Never used by a test: tests run the simulator on 127.0.0.1 with free ports.
#
# pd_node: the robot's low-level UDP endpoint and the SDK's local port (unitree_legged_sdk v3.2 -
# v3.3.4: the PC binds 0.0.0.0:8080 and sends to 192.168.123.10:8007).
pd_node:
  ros__parameters:
    robot_host: 192.168.123.10  # the A1's motion controller
    robot_port: 8007            # its low-level UDP port
    local_port: 8080            # the port the SDK binds on the PC
    lockstep: false             # the robot does not wait: 1 kHz deadlines whatever arrives
# gait_library_node: without the simulator nothing publishes /terrain/stones, so the stones' x
# come from a course file: the paper's hardware experiment (config/courses/experiment_box.yaml).
gait_library_node:
  ros__parameters:
    course_file: experiment_box
