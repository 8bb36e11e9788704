# The paper's hardware experiment: one 0.6 m jump from flat ground with a 5 cm box under the
# front feet (unknown to the controllers). "Flat ground" (flat_ground: true): the floor is at
# the start stone's top, no stone columns; the start and landing stones are the regions on it
# where the feet start and must land. The box sits on the floor under the front footholds,
# one foot diameter plus the margin at each end long. Schema and geometry: a1_robot/course.py.
name: experiment_box
description: "Experiment: 0.6 m jump from flat ground, 5 cm box under the front feet"
distances_m: [0.6]
front_box_height_m: 0.05
flat_ground: true
# The experiment's target (the robust-loop issue's): every foot within 3 cm of its foothold.
landing_tolerance_m: 0.03
