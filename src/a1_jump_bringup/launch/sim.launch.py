"""ros2 launch a1_jump_bringup sim.launch.py [params_file:=FILE]: the simulated run.

sim_node (MuJoCo on loopback UDP) + pd_node + mpc_node + gait_library_node. The node list and
parameter files are in a1_jump_bringup/graphs.py, shared with `a1-jump launch sim`.
"""

from a1_jump_bringup.launch_graph import launch_description


def generate_launch_description():
    return launch_description("sim")
