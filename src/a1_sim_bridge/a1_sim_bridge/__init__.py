"""MuJoCo A1 on stepping stones serving the A1 low-level UDP protocol."""
