# Case III of the paper (Fig. 5c): Case I's distances, the robot carrying a 2 kg load on its
# trunk, unknown to the controllers. Schema and geometry: a1_robot/course.py.
name: case3
description: "Case III: random distance and unknown 2 kg payload"
distances_m: [0.67, 0.78, 0.71, 0.79, 0.63, 0.77, 0.70, 0.86, 0.67, 0.80]
payload_kg: 2.0
