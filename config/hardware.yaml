# The real A1: applied over each node's defaults by the `hardware` graph (a1_jump_bringup/graphs.py)
# to pd_node and gait_library_node; ROS gives each node only its own section. Sim and robot differ
# only here (addresses, lockstep, the safety limits). Never used by a test: tests run the
# simulator on 127.0.0.1 with free ports.
#
# pd_node: the robot's low-level UDP endpoint and the SDK's local port (unitree_legged_sdk v3.2 -
# v3.3.4: the PC binds 0.0.0.0:8080 and sends to 192.168.123.10:8007).
pd_node:
  ros__parameters:
    robot_host: 192.168.123.10  # the A1's motion controller
    robot_port: 8007            # its low-level UDP port
    local_port: 8080            # the port the SDK binds on the PC
    lockstep: false             # the robot does not wait: 1 kHz deadlines whatever arrives
    # The robot's own safety limits (pd_node.yaml's are the simulator's: MuJoCo's soft joint stops
    # let a push take the calves 0.15 rad past their range, a real stop does not). The SDK's
    # PositionProtect margin (0.087 rad inside the range) would trip at every push-off, where the
    # front calves press on their stop: trip 0.05 rad beyond the range (a slipped stop or a bad
    # encoder). The SDK's PowerProtect caps at 1 kW; a jump's planned power peaks at 1.9 kW.
    position_protect_margin_rad: -0.05
    power_limit_w: 2500.0
# gait_library_node: without the simulator nothing publishes /terrain/stones, so the stones' x
# come from a course file: the paper's hardware experiment (config/courses/experiment_box.yaml).
# The robot is put down by hand, not on its foothold: the start jump is planned from where its
# front feet stand (in the simulator they stand on the foothold to 0.02 mm).
gait_library_node:
  ros__parameters:
    course_file: experiment_box
    stance_anchor: start
