# Case I of the paper (Fig. 5a): ten jumps between randomly placed stones, 0.6-0.9 m apart.
# Schema and geometry: a1_robot/course.py.
name: case1
description: "Case I: random distance"
distances_m: [0.67, 0.78, 0.71, 0.79, 0.63, 0.77, 0.70, 0.86, 0.67, 0.80]
