"""Offline trajectory optimization of periodic jumps, the gait library and its interpolation, and the gait-library node."""
