"""ros2 launch a1_jump_bringup hardware.launch.py [params_file:=FILE]: the real A1.

pd_node (with config/hardware.yaml) + mpc_node + gait_library_node, no simulator. The node list
and parameter files are in a1_jump_bringup/graphs.py, shared with `a1-jump launch hardware`.
"""

from a1_jump_bringup.launch_graph import launch_description


def generate_launch_description():
    return launch_description("hardware")
