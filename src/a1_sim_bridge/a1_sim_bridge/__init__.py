"""MuJoCo A1 on stepping stones that serves the A1 low-level UDP protocol in lockstep."""
