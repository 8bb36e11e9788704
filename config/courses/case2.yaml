# Case II of the paper (Fig. 5b): Case I's distances with landing-stone heights relative to the
# first stone, unknown to the controllers. Schema and geometry: a1_robot/course.py.
name: case2
description: "Case II: random distance and unknown height perturbations"
distances_m: [0.67, 0.78, 0.71, 0.79, 0.63, 0.77, 0.70, 0.86, 0.67, 0.80]
heights_m: [-0.04, 0.0, 0.05, 0.03, 0.0, -0.06, 0.04, 0.0, -0.05, 0.0]
