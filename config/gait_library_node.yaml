# Defaults of jump_planner's gait_library_node (ROS 2 parameter file). Descriptions and ranges:
# jump_planner/gait_library_node.py. Policy and timing: jump_planner/jump_sequencer.py.
gait_library_node:
  ros__parameters:
    gait_directory: ""     # the gait library; "" = the repository's gaits/ (or share/jump_planner/gaits)
    course_file: ""        # hardware: a course YAML giving the stones' x; "" = /terrain/stones (simulation)
    start_delay_s: 1.0     # the start reference begins this long after pd_node is active and standing (robot clock)
    lead_time_s: 0.15      # release each next reference this long before its planned touchdown (in flight)
    stance_anchor: "none"  # plan from the measured front feet: none (the footholds), start (the standing feet: hardware.yaml), touchdowns (also each landing: measured worse, README)
    max_reanchor_delay_s: 0.005  # touchdowns: re-plan only from a tracker state this soon after the touchdown (pd_node swaps the copy in within touchdown.reanchor_window_s)
    max_anchor_shift_m: 0.05  # front feet measured further than this from their foothold: at a landing planned from the foothold, at the start no jump
