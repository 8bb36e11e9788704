"""Shared A1 facts: robot model from the URDF (Pinocchio, planar), joint orders, courses, the low-level wire codec and the ROS message layouts."""
