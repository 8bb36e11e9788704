# The simulated graph's clock: every node but sim_node (which publishes /clock from simulated
# time) runs on it, so the graph's time is the robot's. Applied by a1_jump_bringup/graphs.py.
/**:
  ros__parameters:
    use_sim_time: true
