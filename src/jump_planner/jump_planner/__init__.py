"""Periodic-jump trajectory optimization, gait library and gait-library node."""
